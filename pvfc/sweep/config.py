"""A sweep's configuration file and the cases it expands to.

```toml
scenario = "contour-speed"          # any `pvfc run` scenario; "custom" with config = "file.toml"

[settings]                          # the same for every case (dotted names)
desired_speed = 2.0

[grid]                              # the Cartesian product of these values
"plant.inertia_scale" = [0.6, 1.0, 1.4]
"plant.coulomb" = [0.0, 1.5, 3.0]

[random]                            # n draws, uniform over [low, high], from seed
n = 8
seed = 1
"controller.gamma" = [0.5, 2.0]

[plot]
metric = "rms_contour_error"
axes = ["plant.inertia_scale", "plant.coulomb"]   # default: the first two [grid] settings
```

Nested tables (``[grid.plant] coulomb = [...]``) are the same as dotted names. Each case is keyed
by a hash of its scenario and settings, so a rerun recognises the cases it already has.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidParameterError, ResourceNotFoundError
from ..experiments.scenario_file import nearest
from ..experiments.sweepable import Sweepable, sweepable

__all__ = ["Case", "SweepConfig", "read_sweep_config"]

_TOP_LEVEL = ("scenario", "config", "settings", "grid", "random", "plot")


@dataclass(frozen=True)
class Case:
    """One run of a sweep: the settings it changes, the key they hash to, and its seed."""

    key: str
    settings: dict[str, Any]
    seed: int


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

    @property
    def study(self) -> Sweepable:
        """The scenario's settings and runner."""
        return sweepable(self.scenario, self.config)

    def cases(self) -> list[Case]:
        """Every case, in a fixed order: the grid's product, each with the random draws (if any)."""
        study = self.study
        for name in [*self.settings, *self.grid, *self.random]:
            study.complete({name: None}, self.scenario)  # an unknown name is refused here, with the nearest
        names = list(self.grid)
        points = [dict(zip(names, values, strict=True)) for values in itertools.product(*self.grid.values())]
        rng = np.random.default_rng(self.seed)
        draws = [
            {name: float(rng.uniform(low, high)) for name, (low, high) in self.random.items()}
            for _ in range(self.draws)
        ] or [{}]
        cases = []
        for point in points:
            for draw in draws:
                settings = {**self.settings, **point, **draw}
                key = _key(self.scenario, self.config, settings)
                cases.append(Case(key, settings, int(key[:8], 16)))
        return cases


def _key(scenario: str, config: Path | None, settings: dict[str, Any]) -> str:
    content = config.read_text(encoding="utf-8") if config is not None else None
    text = json.dumps({"scenario": scenario, "config": content, "settings": settings}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def read_sweep_config(path_or_table: str | Path | dict[str, Any]) -> SweepConfig:
    """A :class:`SweepConfig` from a TOML file (or its already-parsed table), checked."""
    if isinstance(path_or_table, dict):
        table, source, folder = path_or_table, "sweep", Path.cwd()
    else:
        path = Path(path_or_table)
        source, folder = str(path), path.parent
        try:
            table = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ResourceNotFoundError(f"sweep file {source!r} does not exist") from None
        except (OSError, UnicodeDecodeError) as err:
            raise InvalidParameterError(f"sweep file {source!r} cannot be read: {err}") from None
        except tomllib.TOMLDecodeError as err:
            raise InvalidParameterError(f"sweep file {source!r} is not valid TOML: {err}") from None
    for key in table:
        if key not in _TOP_LEVEL:
            raise InvalidParameterError(f"{source}: unknown key {key!r}{nearest(key, _TOP_LEVEL)}")
    if "scenario" not in table:
        raise InvalidParameterError(
            f"{source}: no scenario; expected scenario = NAME (a `pvfc run` scenario)"
        )
    config = table.get("config")
    config_path = (
        None if config is None else (folder / config if not Path(config).is_absolute() else Path(config))
    )
    grid = _flatten(table.get("grid", {}))
    for name, values in grid.items():
        if not isinstance(values, list) or not values:
            raise InvalidParameterError(
                f"{source}: [grid] {name} = {values!r}; expected a non-empty list of values"
            )
    random = _flatten(table.get("random", {}))
    draws, seed = random.pop("n", 0), random.pop("seed", 0)
    if random and not (isinstance(draws, int) and draws >= 1):
        raise InvalidParameterError(f"{source}: [random] n = {draws!r}; expected the number of draws, >= 1")
    ranges: dict[str, tuple[float, float]] = {}
    for name, bounds in random.items():
        if not (
            isinstance(bounds, list)
            and len(bounds) == 2
            and all(isinstance(b, int | float) for b in bounds)
            and bounds[0] <= bounds[1]
        ):
            raise InvalidParameterError(f"{source}: [random] {name} = {bounds!r}; expected [low, high]")
        ranges[name] = (float(bounds[0]), float(bounds[1]))
    unknown_plot = set(table.get("plot", {})) - {"metric", "axes"}
    if unknown_plot:
        name = sorted(unknown_plot)[0]
        raise InvalidParameterError(
            f"{source}: [plot] unknown key {name!r}{nearest(name, ['metric', 'axes'])}"
        )
    axes = tuple(table.get("plot", {}).get("axes", ()))
    for name in axes:
        if name not in grid:
            raise InvalidParameterError(
                f"{source}: [plot] axes: {name!r} is not a [grid] setting{nearest(name, grid)}"
            )
    return SweepConfig(
        scenario=str(table["scenario"]),
        config=config_path,
        settings=_flatten(table.get("settings", {})),
        grid=grid,
        random=ranges,
        draws=int(draws),
        seed=int(seed),
        plot_metric=table.get("plot", {}).get("metric"),
        plot_axes=axes,
        source=source,
    )
