"""A sweep's configuration file and the cases it expands to.

```toml
scenario = "contour-speed"          # any `pvfc run` scenario; "custom" with config = "file.toml"

[settings]                          # the same for every case (dotted names)
desired_speed = 2.0

[grid]                              # the Cartesian product of these values
"plant.inertia_scale" = [0.6, 1.0, 1.4]
"plant.coulomb" = [0.0, 1.5, 3.0]

[random]                            # n draws, uniform over [low, high), from seed
n = 8
seed = 1
"controller.gamma" = [0.5, 2.0]

[plot]
metric = "rms_contour_error"
axes = ["plant.inertia_scale", "plant.coulomb"]   # default: the first two [grid] settings

[sweep]                             # how the sweep runs (all optional)
max_cases = 20000                   # the case cap (default MAX_CASES)
retry_failed = false                # rerun the cases the table holds as failed
worker_timeout = 30.0               # seconds with no live Dask worker before the sweep stops
case_time_limit = 600.0             # seconds of wall time a case's simulations may take (default: none)
```

Nested tables (``[grid.plant] coulomb = [...]``) are the same as dotted names. Every value is
checked against the type of the setting's default (`Sweepable.defaults`) before any case
runs: a number where the default is a number, ``true``/``false`` where it is a bool, a string where
it is a string, a list of the default's length where it is a list (a per-joint setting, whose
default is a tuple, also takes one number for every joint).

**Case key.** A case is keyed by [`case_key`][pvfc.sweep.case_key]: the first 16 hex digits of the SHA-256 of
the canonical JSON (sorted keys, ``separators=(",", ":")``, ASCII) of
``{"scenario": NAME, "scenario_file": SHA-256 hex of the custom scenario file's bytes or null,
"settings": the complete settings}``, where the complete settings are the scenario's defaults
overridden by the case's, each value made canonical by [`canonical`][pvfc.sweep.canonical] (every number a
float, ``-0.0`` as ``0.0``, tuples as lists). So ``1`` and ``1.0`` are one case, and editing a custom
scenario's file gives new keys (its old rows are kept, not reused).

**Seeds.** A case's seed is ``int(key[:8], 16)``. The random draws come from
``numpy.random.default_rng(seed)`` of ``[random] seed``: for each of the ``n`` draws in turn, one
``uniform(low, high)`` per ranged setting, in sorted order of their names.
"""

from __future__ import annotations

import datetime
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..arguments import whole_number
from ..errors import InvalidParameterError, ResourceNotFoundError
from ..experiments.scenario_file import nearest
from ..experiments.sweepable import Sweepable, sweepable

__all__ = ["MAX_CASES", "Case", "SweepConfig", "canonical", "case_key", "read_sweep_config"]

#: the most cases a sweep may expand to without an explicit ``max_cases``
MAX_CASES = 10_000
#: the default of ``[sweep] worker_timeout`` [s]
WORKER_TIMEOUT = 30.0
_TOP_LEVEL = ("scenario", "config", "settings", "grid", "random", "plot", "sweep")
_TABLES = ("settings", "grid", "random", "plot", "sweep")
_SWEEP_KEYS = ("max_cases", "retry_failed", "worker_timeout", "case_time_limit")


@dataclass(frozen=True)
class Case:
    """One run of a sweep: the settings it changes, the key they hash to, and its seed."""

    key: str
    settings: dict[str, Any]
    seed: int


def canonical(value: Any) -> Any:
    """The form of a setting's value that its key hashes: numbers as floats, -0.0 as 0.0, lists."""
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | float | np.integer | np.floating):
        return float(value) + 0.0  # + 0.0 turns -0.0 into 0.0
    if isinstance(value, list | tuple | np.ndarray):
        return [canonical(item) for item in value]
    return value


def case_key(scenario: str, scenario_file: str | None, settings: Mapping[str, Any]) -> str:
    """A case's key (module docstring): the scenario, its file's hash and the complete settings."""
    text = json.dumps(
        {
            "scenario": scenario,
            "scenario_file": scenario_file,
            "settings": {name: canonical(value) for name, value in settings.items()},
        },
        sort_keys=True,
        separators=(",", ":"),
        ensure_ascii=True,
        allow_nan=False,
    )
    return hashlib.sha256(text.encode("ascii")).hexdigest()[:16]


@dataclass(frozen=True)
class SweepConfig:
    """A parsed sweep (module docstring). ``source`` names where it came from, for messages."""

    scenario: str
    config: Path | None = None
    settings: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list[Any]] = field(default_factory=dict)
    random: dict[str, tuple[float, float]] = field(default_factory=dict)
    draws: int = 0
    seed: int = 0
    plot_metric: str | None = None
    plot_axes: tuple[str, ...] = ()
    source: str = "sweep"
    max_cases: int = MAX_CASES
    retry_failed: bool = False
    worker_timeout: float = WORKER_TIMEOUT
    case_time_limit: float | None = None

    @property
    def study(self) -> Sweepable:
        """The scenario's settings and runner."""
        return sweepable(self.scenario, self.config)

    def scenario_file_hash(self) -> str | None:
        """SHA-256 of the custom scenario file's bytes (None for a built-in scenario)."""
        if self.config is None:
            return None
        try:
            return hashlib.sha256(self.config.read_bytes()).hexdigest()
        except OSError as err:
            raise ResourceNotFoundError(
                f"{self.source}: config = {str(self.config)!r} cannot be read: {err.strerror or err}"
            ) from None

    def count(self) -> int:
        """How many cases the sweep expands to, computed without expanding it."""
        return math.prod(len(values) for values in self.grid.values()) * max(self.draws, 1)

    def cases(self, max_cases: int | None = None) -> list[Case]:
        """Every case, in a fixed order: the grid's product, each with the random draws (if any).

        Refused, before anything is expanded, when there are more than ``max_cases`` (default: the
        file's ``[sweep] max_cases``, else `MAX_CASES`); every value is checked first.
        """
        cap = self.max_cases if max_cases is None else _check_cap(max_cases, "max_cases")
        total = self.count()
        if total > cap:
            raise InvalidParameterError(
                f"{self.source}: the sweep expands to {total} cases, more than the cap of {cap}; "
                "shrink the grid or [random] n, or raise the cap (--max-cases, [sweep] max_cases or max_cases=)"
            )
        study = self.study
        defaults = study.defaults
        values = {
            name: _check_value(self.source, "settings", name, v, defaults)
            for name, v in self.settings.items()
        }
        grid = {name: _check_axis(self.source, name, axis, defaults) for name, axis in self.grid.items()}
        for name in self.random:
            _check_range(self.source, name, defaults)
        points = [dict(zip(grid, point, strict=True)) for point in itertools.product(*grid.values())]
        rng = np.random.default_rng(self.seed)
        draws = [
            {name: float(rng.uniform(*self.random[name])) for name in sorted(self.random)}
            for _ in range(self.draws)
        ] or [{}]
        file_hash = self.scenario_file_hash()
        cases: list[Case] = []
        seen: dict[str, dict[str, Any]] = {}
        for point in points:
            for draw in draws:
                settings = {**values, **point, **draw}
                try:
                    complete = study.complete(settings, self.scenario)
                except InvalidParameterError as err:
                    if str(err).startswith(self.source):
                        raise
                    raise InvalidParameterError(
                        f"{self.source}: {err}"
                    ) from None  # the file first: where to fix it
                key = case_key(self.scenario, file_hash, complete)
                if key in seen:
                    raise InvalidParameterError(
                        f"{self.source}: the cases {seen[key]} and {settings} are the same case; "
                        "remove the duplicate value"
                    )
                seen[key] = settings
                cases.append(Case(key, settings, int(key[:8], 16)))
        return cases


# ---------------------------------------------------------------------------- value checks
def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list | tuple):
        return "list"
    return type(value).__name__


def _expected(default: Any) -> str:
    kind = _kind(default)
    if kind == "bool":
        return "true or false"
    if kind == "number":
        return "a finite number"
    if kind == "string":
        return "a string"
    if kind == "list":
        each = f", each {_expected(default[0])}" if len(default) else ""
        items = f"a list of {len(default)} values{each}"
        return f"one number (for every joint) or {items}" if isinstance(default, tuple) else items
    return "a finite number, a string, true or false, or a list of them"


def _check_value(source: str, where: str, name: str, value: Any, defaults: Mapping[str, Any]) -> Any:
    """``value`` of setting ``name``, checked against its default's type; numbers as the default's."""
    if name not in defaults:
        raise InvalidParameterError(f"{source}: [{where}] has no setting {name!r}{nearest(name, defaults)}")
    default = defaults[name]
    bad = InvalidParameterError(
        f"{source}: [{where}] {name} = {value!r}; expected {_expected(default)} (the default is {default!r})"
    )
    kind = _kind(value)
    if kind == "number" and not math.isfinite(value):
        raise bad
    if default is None:  # no default to go by: any scalar or list of them; the run checks the rest
        if kind in ("bool", "number", "string"):
            return value
        if kind == "list" and all(_kind(v) in ("bool", "number", "string") for v in value):
            if any(_kind(v) == "number" and not math.isfinite(v) for v in value):
                raise bad
            return list(value)
        raise bad
    want = _kind(default)
    if want == "number":
        if kind != "number":
            raise bad
        return float(value) if isinstance(default, float) else value
    if want == "list":
        if kind == "number" and isinstance(default, tuple) and all(_kind(d) == "number" for d in default):
            return float(value)  # a per-joint setting: one number for every joint
        if kind != "list" or len(value) != len(default):
            raise bad
        return [_check_value(source, where, name, v, {name: d}) for v, d in zip(value, default, strict=True)]
    if kind != want:
        raise bad
    return value


def _check_axis(source: str, name: str, axis: list[Any], defaults: Mapping[str, Any]) -> list[Any]:
    values = [_check_value(source, "grid", name, value, defaults) for value in axis]
    kinds = {_kind(value) for value in values}
    if len(kinds) > 1:
        raise InvalidParameterError(
            f"{source}: [grid] {name} = {axis!r} mixes {' and '.join(sorted(kinds))} values; expected one type"
        )
    seen: dict[str, Any] = {}
    for given, value in zip(axis, values, strict=True):
        text = json.dumps(canonical(value))
        if text in seen:
            raise InvalidParameterError(
                f"{source}: [grid] {name} = {axis!r} holds {seen[text]!r} and {given!r}, the same value; "
                "each case would run twice: remove the duplicate"
            )
        seen[text] = given
    return values


def _check_range(source: str, name: str, defaults: Mapping[str, Any]) -> None:
    if name not in defaults:
        raise InvalidParameterError(f"{source}: [random] has no setting {name!r}{nearest(name, defaults)}")
    default = defaults[name]
    numeric = default is None or _kind(default) == "number"
    per_joint = isinstance(default, tuple) and all(_kind(d) == "number" for d in default)
    if not (numeric or per_joint):
        raise InvalidParameterError(
            f"{source}: [random] {name}: its default is {default!r}, not a number; only numeric settings "
            "can be drawn (put its values in [grid])"
        )


def _check_cap(value: Any, name: str) -> int:
    if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < 1:
        raise InvalidParameterError(f"{name} = {value!r}; expected a whole number of cases >= 1")
    return int(value)


# ---------------------------------------------------------------------------- the file
def _flatten(source: str, where: str, table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        inner = _flatten(source, where, value, f"{name}.") if isinstance(value, dict) else {name: value}
        for dotted, item in inner.items():
            if dotted in flat:
                raise InvalidParameterError(
                    f"{source}: [{where}] sets {dotted!r} twice (as a dotted name and as a nested table)"
                )
            if isinstance(item, datetime.date | datetime.time):
                raise InvalidParameterError(
                    f"{source}: [{where}] {dotted} = {item!r}; a date is no setting's value"
                )
            flat[dotted] = item
    return flat


def _table(source: str, table: dict[str, Any], name: str) -> dict[str, Any]:
    value = table.get(name, {})
    if not isinstance(value, dict):
        raise InvalidParameterError(f"{source}: {name} = {value!r}; expected a table, [{name}]")
    return value


def read_sweep_config(path_or_table: str | Path | Mapping[str, Any]) -> SweepConfig:
    """A [`SweepConfig`][pvfc.sweep.SweepConfig] from a TOML file (or its already-parsed table), checked.

    The layout and the types are checked here; the values against the scenario's settings in
    [`SweepConfig.cases`][pvfc.sweep.config.SweepConfig.cases], before any case runs.
    """
    table, source, folder = _read_table(path_or_table)
    for key in table:
        if key not in _TOP_LEVEL:
            raise InvalidParameterError(f"{source}: unknown key {key!r}{nearest(str(key), _TOP_LEVEL)}")
    scenario, config = _scenario(source, table, folder)
    for name in _TABLES:
        _table(source, table, name)
    settings = _flatten(source, "settings", _table(source, table, "settings"))
    grid = _grid(source, table)
    draws, seed, ranges = _random(source, table)
    for first, second in (("settings", "grid"), ("settings", "random"), ("grid", "random")):
        names = {"settings": settings, "grid": grid, "random": ranges}
        both = sorted(set(names[first]) & set(names[second]))
        if both:
            raise InvalidParameterError(
                f"{source}: {both[0]!r} is in both [{first}] and [{second}]; give each setting in one place"
            )
    metric, axes = _plot(source, table, grid)
    max_cases, retry_failed, worker_timeout, case_time_limit = _how_it_runs(source, table)
    return SweepConfig(
        scenario=scenario,
        config=config,
        settings=settings,
        grid=grid,
        random=ranges,
        draws=draws,
        seed=seed,
        plot_metric=metric,
        plot_axes=axes,
        source=source,
        max_cases=max_cases,
        retry_failed=retry_failed,
        worker_timeout=worker_timeout,
        case_time_limit=case_time_limit,
    )


def _read_table(path_or_table: str | Path | Mapping[str, Any]) -> tuple[dict[str, Any], str, Path]:
    """The sweep's table, the name its messages give it, and the folder its ``config`` is relative to."""
    if isinstance(path_or_table, Mapping):
        return dict(path_or_table), "sweep", Path.cwd()
    if not isinstance(path_or_table, str | Path):
        raise InvalidParameterError(
            f"sweep config = {path_or_table!r}; expected a TOML file's path or its parsed table"
        )
    path = Path(path_or_table)
    source = str(path)
    if path.is_dir():
        raise InvalidParameterError(f"sweep file {source!r} is a folder; expected a TOML file")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8")), source, path.parent
    except FileNotFoundError:
        raise ResourceNotFoundError(f"sweep file {source!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidParameterError(f"sweep file {source!r} cannot be read: {err}") from None
    except tomllib.TOMLDecodeError as err:
        raise InvalidParameterError(f"sweep file {source!r} is not valid TOML: {err}") from None


def _scenario(source: str, table: dict[str, Any], folder: Path) -> tuple[str, Path | None]:
    """``scenario`` and ``config`` (the custom scenario's file, relative to the sweep file's folder).

    The name is checked against the registry, with the scenario's settings, in
    [`SweepConfig.cases`][pvfc.sweep.config.SweepConfig.cases].
    """
    if "scenario" not in table:
        raise InvalidParameterError(
            f"{source}: no scenario; expected scenario = NAME (a `pvfc run` scenario)"
        )
    scenario = table["scenario"]
    if not isinstance(scenario, str):
        raise InvalidParameterError(f"{source}: scenario = {scenario!r}; expected a scenario's name")
    config = table.get("config")
    if config is not None and not (isinstance(config, str) and config):
        raise InvalidParameterError(f"{source}: config = {config!r}; expected a scenario file's path")
    if config is not None and scenario != "custom":
        raise InvalidParameterError(
            f'{source}: config = {config!r} is for scenario = "custom"; scenario {scenario!r} takes no file'
        )
    if config is None:
        return scenario, None
    return scenario, Path(config) if Path(config).is_absolute() else folder / config


def _grid(source: str, table: dict[str, Any]) -> dict[str, Any]:
    grid = _flatten(source, "grid", _table(source, table, "grid"))
    for name, values in grid.items():
        if not isinstance(values, list) or not values:
            raise InvalidParameterError(
                f"{source}: [grid] {name} = {values!r}; expected a non-empty list of values"
            )
    return grid


def _random(source: str, table: dict[str, Any]) -> tuple[int, int, dict[str, tuple[float, float]]]:
    """``[random]``: the number of draws, the seed, and each drawn setting's [low, high)."""
    random = _flatten(source, "random", _table(source, table, "random"))
    draws, seed = random.pop("n", None), random.pop("seed", None)
    if random:
        if draws is None:
            raise InvalidParameterError(
                f"{source}: [random] n = None; expected the number of draws, a whole number >= 1"
            )
        draws = whole_number(f"{source}: [random] n", draws, minimum=1)
    elif draws is not None or seed is not None:
        raise InvalidParameterError(
            f"{source}: [random] has n or seed but no setting to draw; add NAME = [low, high], or remove [random]"
        )
    if seed is not None:
        seed = whole_number(f"{source}: [random] seed", seed, maximum=2**63 - 1)
    ranges: dict[str, tuple[float, float]] = {}
    for name, bounds in random.items():
        if not (
            isinstance(bounds, list)
            and len(bounds) == 2
            and all(_kind(b) == "number" and math.isfinite(b) for b in bounds)
            and bounds[0] < bounds[1]
        ):
            raise InvalidParameterError(
                f"{source}: [random] {name} = {bounds!r}; expected [low, high], finite numbers with low < high"
            )
        ranges[name] = (float(bounds[0]), float(bounds[1]))
    return 0 if draws is None else draws, 0 if seed is None else seed, ranges


def _plot(source: str, table: dict[str, Any], grid: Mapping[str, Any]) -> tuple[str | None, tuple[str, ...]]:
    """``[plot]``: the metric and the one or two [grid] settings it is plotted against."""
    plot = _table(source, table, "plot")
    unknown_plot = sorted(set(plot) - {"metric", "axes"})
    if unknown_plot:
        raise InvalidParameterError(
            f"{source}: [plot] unknown key {unknown_plot[0]!r}{nearest(unknown_plot[0], ['metric', 'axes'])}"
        )
    metric = plot.get("metric")
    if metric is not None and not (isinstance(metric, str) and metric):
        raise InvalidParameterError(f"{source}: [plot] metric = {metric!r}; expected a metric's name")
    axes = plot.get("axes", [])
    if not isinstance(axes, list) or not all(isinstance(a, str) for a in axes) or len(axes) > 2:
        raise InvalidParameterError(
            f"{source}: [plot] axes = {axes!r}; expected a list of one or two [grid] settings"
        )
    if len(set(axes)) < len(axes):
        raise InvalidParameterError(f"{source}: [plot] axes = {axes!r} names one setting twice")
    for name in axes:
        if not grid:
            raise InvalidParameterError(
                f"{source}: [plot] axes = {axes!r}, but the sweep has no [grid] to plot against"
            )
        if name not in grid:
            raise InvalidParameterError(
                f"{source}: [plot] axes: {name!r} is not a [grid] setting{nearest(name, grid)}"
            )
    return metric, tuple(axes)


def _how_it_runs(source: str, table: dict[str, Any]) -> tuple[int, bool, float, float | None]:
    """``[sweep]``: the case cap, whether failed cases rerun, the worker timeout and the case time limit [s]."""
    run = _table(source, table, "sweep")
    unknown_run = sorted(set(run) - set(_SWEEP_KEYS))
    if unknown_run:
        raise InvalidParameterError(
            f"{source}: [sweep] unknown key {unknown_run[0]!r}{nearest(unknown_run[0], _SWEEP_KEYS)}"
        )
    try:
        max_cases = _check_cap(run.get("max_cases", MAX_CASES), "[sweep] max_cases")
    except InvalidParameterError as err:
        raise InvalidParameterError(f"{source}: {err}") from None
    retry_failed = run.get("retry_failed", False)
    if not isinstance(retry_failed, bool):
        raise InvalidParameterError(
            f"{source}: [sweep] retry_failed = {retry_failed!r}; expected true or false"
        )
    worker_timeout = check_worker_timeout(run.get("worker_timeout", WORKER_TIMEOUT), source)
    limit = run.get("case_time_limit")
    return (
        max_cases,
        retry_failed,
        worker_timeout,
        None if limit is None else check_case_time_limit(limit, source),
    )


def check_case_time_limit(value: Any, source: str = "sweep") -> float:
    """``case_time_limit``: seconds > 0 of wall time a case's simulations may take."""
    if _kind(value) != "number" or not math.isfinite(value) or value <= 0:
        raise InvalidParameterError(
            f"{source}: [sweep] case_time_limit = {value!r}; expected a finite number of seconds > 0"
        )
    return float(value)


def check_worker_timeout(value: Any, source: str = "sweep") -> float:
    """``worker_timeout``: seconds > 0 with no live Dask worker before the sweep stops."""
    if _kind(value) != "number" or not math.isfinite(value) or value <= 0:
        raise InvalidParameterError(
            f"{source}: [sweep] worker_timeout = {value!r}; expected a finite number of seconds > 0"
        )
    return float(value)
