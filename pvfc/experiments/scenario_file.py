"""The TOML scenario file of ``pvfc run custom --config``: its keys, read and checked before anything runs.

Every table and key is known: a typo (``gama``, ``[controler]``) is refused with the nearest valid
name, so a run never goes ahead on defaults the user did not ask for. Every value is checked for its
type and range (`EXPECTED` says what each key takes): a string where a number belongs, a NaN,
a negative duration or a boolean (an ``int`` to Python) is refused naming ``[table] key``, the value
and what was expected. Lengths that depend on the robot (``[initial] q``) are checked once it is
loaded ([`pvfc.experiments.custom`][pvfc.experiments.custom]).
"""

from __future__ import annotations

import difflib
import math
import os
import stat
import tomllib
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from ..errors import InvalidParameterError, ResourceNotFoundError

__all__ = [
    "ARRAY_TABLES",
    "EXPECTED",
    "MAX_CONTROL_RATE",
    "MAX_DURATION",
    "MAX_FILE_BYTES",
    "ROBOT_SOURCES",
    "MAX_STEPS",
    "REQUIRED",
    "SIMULATION_DEFAULTS",
    "TABLES",
    "check_scenario",
    "check_value",
    "choice",
    "flag",
    "nearest",
    "number",
    "numbers",
    "per_joint",
    "read_scenario_file",
    "text",
]

#: table → the keys it may hold
TABLES: dict[str, tuple[str, ...]] = {
    "robot": ("urdf", "xacro", "mjcf", "example_robot_data", "locked_joints", "package_dirs", "fixed_base"),
    "field": (
        "kind",
        "joints",
        "center",
        "centre",
        "radius",
        "speed",
        "normal_gain",
        "rest",
        "target",
        "gain",
        "max_speed",
    ),
    "controller": (
        "energy",
        "gamma",
        "convergence_rate",
        "speed_gain",
        "desired_speed",
        "flywheel_inertia",
        "gravity_compensation",
    ),
    "initial": ("q", "v", "flywheel_velocity"),
    "simulation": ("duration", "mode", "control_rate"),
    "force": ("start", "end", "torque"),
    "outage": ("start", "end"),
}
#: the keys of ``[robot]`` that say where the robot comes from: one of them
ROBOT_SOURCES = ("urdf", "xacro", "mjcf", "example_robot_data")
#: tables written as ``[[name]]``, one entry per window
ARRAY_TABLES = ("force", "outage")
#: keys every entry of an array table needs
REQUIRED = {"force": ("start", "end", "torque"), "outage": ("start", "end")}
#: the field keys that belong to one kind only
FIELD_KINDS = {
    "circle": ("joints", "center", "centre", "radius", "speed", "normal_gain", "rest"),
    "regulation": ("target", "gain", "max_speed"),
}
#: the longest run a scenario file may ask for [s] (an hour: 360 000 recorded samples at 100 Hz),
#: the fastest controller rate [Hz] and the most controller steps (an hour at 10 kHz): beyond
#: them a run would not end in any useful time, and is refused rather than left to hang
MAX_DURATION = 3600.0
MAX_CONTROL_RATE = 1e5
MAX_STEPS = 3.6e7
#: the largest scenario file read [bytes]: a scenario is a few dozen lines
MAX_FILE_BYTES = 1 << 20
#: ``[simulation]``'s keys when the file leaves them out
SIMULATION_DEFAULTS: dict[str, Any] = {"duration": 10.0, "mode": "adaptive", "control_rate": 1000.0}


class _Bad(Exception):
    """A value that is not what its key takes; the argument says what is expected."""


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)  # bool is an int in Python


def number(
    low: float | None = None, *, above: bool = False, high: float | None = None, unit: str = ""
) -> Callable[[Any], None]:
    """A finite number (an int or a float, not a boolean), ≥ low (> low with ``above``), ≤ high."""
    unit_text = f" [{unit}]" if unit else ""
    bound = "" if low is None else (f" > {low:g}" if above else f" ≥ {low:g}")
    bound += "" if high is None else f" and ≤ {high:g}"
    expected = f"a finite number{bound}{unit_text}"

    def check(value: Any) -> None:
        if not _is_number(value) or not math.isfinite(value):
            raise _Bad(expected)
        if low is not None and (value <= low if above else value < low):
            raise _Bad(expected)
        if high is not None and value > high:
            raise _Bad(expected)

    return check


def numbers(length: int | None = None, unit: str = "") -> Callable[[Any], None]:
    """An array of finite numbers (``length`` of them where the file alone fixes it)."""
    count = f"{length} " if length is not None else ""
    expected = f"an array of {count}finite numbers{f' [{unit}]' if unit else ''}"

    def check(value: Any) -> None:
        if not isinstance(value, list | tuple) or not all(_is_number(x) and math.isfinite(x) for x in value):
            raise _Bad(expected)
        if length is not None and len(value) != length:
            raise _Bad(expected)

    return check


def choice(*options: str) -> Callable[[Any], None]:
    """One of ``options``, spelt exactly (TOML strings are case-sensitive, and so are these)."""

    def check(value: Any) -> None:
        if not isinstance(value, str) or value not in options:
            raise _Bad(f"one of {', '.join(repr(o) for o in options)}{_hint(value, options)}")

    return check


def _hint(value: Any, options: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for a string close to an option, ignoring case; else nothing."""
    if not isinstance(value, str):
        return ""
    folded = {option.lower(): option for option in options}
    if value.lower() in folded:
        return f" (did you mean {folded[value.lower()]!r}?)"
    close = difflib.get_close_matches(value, list(options), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def text(value: Any) -> None:
    """A string with something in it."""
    if not isinstance(value, str) or not value.strip():
        raise _Bad("a non-empty string")


def flag(value: Any) -> None:
    """``true`` or ``false`` (not 0 or 1, not a string)."""
    if not isinstance(value, bool):
        raise _Bad("true or false")


def per_joint(n: int, low: float, *, above: bool = False) -> Callable[[Any], None]:
    """One finite number ≥ low (> low with ``above``) for every joint, or ``n`` of them."""
    one, each = number(low, above=above), numbers(n)
    bound = f"> {low:g}" if above else f"≥ {low:g}"

    def check(value: Any) -> None:
        try:
            (each if isinstance(value, list | tuple) else one)(value)
            if isinstance(value, list | tuple) and not all(x > low if above else x >= low for x in value):
                raise _Bad("")
        except _Bad:
            raise _Bad(f"a finite number {bound} for every joint, or {n} of them") from None

    return check


def check_value(name: str, value: Any, check: Callable[[Any], None], source: str) -> None:
    """Run ``check`` on ``value``; refuse it as ``{source}: {name} = value; expected ...``."""
    try:
        check(value)
    except _Bad as bad:
        raise InvalidParameterError(f"{source}: {name} = {_shown(value)}; expected {bad}") from None


def _energy(value: Any) -> None:
    if value == "auto" and isinstance(value, str):
        return
    if not _is_number(value) or not math.isfinite(value) or value <= 0:
        raise _Bad('"auto" or a finite number > 0 [J]' + _hint(value, ("auto",)))


def _joint_pair(value: Any) -> None:
    expected = "two different joint indices, whole numbers ≥ 0, e.g. [0, 1]"
    if not isinstance(value, list) or len(value) != 2:
        raise _Bad(expected)
    if (
        not all(isinstance(j, int) and not isinstance(j, bool) and j >= 0 for j in value)
        or value[0] == value[1]
    ):
        raise _Bad(expected)


def _locked(value: Any) -> None:
    expected = "an array of joint names, or a table of joint name = position"
    if isinstance(value, list):
        if not all(isinstance(name, str) and name for name in value) or len(set(value)) != len(value):
            raise _Bad(expected + " (each named once)")
        return
    if isinstance(value, dict):
        if not all(_is_number(x) and math.isfinite(x) for x in value.values()):
            raise _Bad(expected + " (finite positions)")
        return
    raise _Bad(expected)


def _folders(value: Any) -> None:
    if not isinstance(value, list) or not all(isinstance(folder, str) and folder.strip() for folder in value):
        raise _Bad("an array of folder paths (strings)")


def _time(value: Any) -> None:
    number(0.0, high=MAX_DURATION, unit="s")(value)


#: (table, key) → its check; each raises with what the key takes
EXPECTED: dict[tuple[str, str], Callable[[Any], None]] = {
    ("robot", "urdf"): text,
    ("robot", "xacro"): text,
    ("robot", "mjcf"): text,
    ("robot", "example_robot_data"): text,
    ("robot", "package_dirs"): _folders,
    ("robot", "fixed_base"): flag,
    ("robot", "locked_joints"): _locked,
    ("field", "kind"): choice("circle", "regulation"),
    ("field", "joints"): _joint_pair,
    ("field", "center"): numbers(2, "rad"),
    ("field", "centre"): numbers(2, "rad"),
    ("field", "radius"): number(0.0, above=True, unit="rad"),
    ("field", "speed"): number(unit="rad/s"),
    ("field", "normal_gain"): number(0.0),
    ("field", "rest"): numbers(unit="rad"),
    ("field", "target"): numbers(unit="rad"),
    ("field", "gain"): number(0.0, above=True, unit="1/s"),
    ("field", "max_speed"): number(0.0, above=True, unit="rad/s"),
    ("controller", "energy"): _energy,
    ("controller", "gamma"): number(),
    ("controller", "convergence_rate"): number(0.0, above=True, unit="1/s"),
    ("controller", "speed_gain"): number(0.0),
    ("controller", "desired_speed"): number(),
    ("controller", "flywheel_inertia"): number(0.0, above=True, unit="kg·m²"),
    ("controller", "gravity_compensation"): flag,
    ("initial", "q"): numbers(unit="rad"),
    ("initial", "v"): numbers(unit="rad/s"),
    ("initial", "flywheel_velocity"): number(unit="rad/s"),
    ("simulation", "duration"): number(0.0, above=True, high=MAX_DURATION, unit="s"),
    ("simulation", "mode"): choice("adaptive", "sampled"),
    ("simulation", "control_rate"): number(0.0, above=True, high=MAX_CONTROL_RATE, unit="Hz"),
    ("force", "start"): _time,
    ("force", "end"): _time,
    ("force", "torque"): numbers(unit="N·m"),
    ("outage", "start"): _time,
    ("outage", "end"): _time,
}


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def nearest(name: str, valid: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest valid name, or the list of valid names."""
    valid = sorted(valid)
    close = difflib.get_close_matches(name, valid, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else f" (expected one of {', '.join(valid)})"


def read_scenario_file(path: str | Path) -> dict[str, Any]:
    """The scenario file at ``path``, parsed and checked (`check_scenario`).

    Only a regular file of at most `MAX_FILE_BYTES` is read: a device (``/dev/zero``), a
    FIFO or a folder is refused before it is opened, so a read never hangs or fills memory.
    """
    if not isinstance(path, str | os.PathLike) or isinstance(path, bytes):
        raise InvalidParameterError(f"scenario file = {path!r}; expected a path to a .toml file")
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise ResourceNotFoundError(f"scenario file {str(path)!r} does not exist") from None
    except OSError as err:
        raise InvalidParameterError(f"scenario file {str(path)!r} cannot be read: {err}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InvalidParameterError(f"scenario file {str(path)!r} is a folder; expected a .toml file")
    if not stat.S_ISREG(info.st_mode):
        raise InvalidParameterError(
            f"scenario file {str(path)!r} is not a regular file (a device, FIFO or socket); expected a .toml file"
        )
    if info.st_size > MAX_FILE_BYTES:
        raise InvalidParameterError(
            f"scenario file {str(path)!r} has {info.st_size} bytes; expected at most {MAX_FILE_BYTES} "
            "(a scenario is a few dozen lines)"
        )
    try:
        with path.open("rb") as stream:
            data = stream.read(MAX_FILE_BYTES + 1)  # the file may have grown since stat
        text = data.decode("utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidParameterError(f"scenario file {str(path)!r} cannot be read: {err}") from None
    if len(data) > MAX_FILE_BYTES:
        raise InvalidParameterError(f"scenario file {str(path)!r} has more than {MAX_FILE_BYTES} bytes")
    try:
        spec = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InvalidParameterError(f"scenario file {str(path)!r} is not valid TOML: {err}") from None
    check_scenario(spec, str(path))
    return spec


def check_scenario(spec: Mapping[str, Any], source: str) -> None:
    """Refuse what the file cannot mean, naming ``[table] key``, the value and what was expected.

    Unknown tables and keys (with the nearest valid name), array entries missing a key, values of
    the wrong type or range (`EXPECTED`), keys of the other field kind, two keys that say one
    thing (``center`` and ``centre``, ``urdf`` and ``example_robot_data``), a window that ends
    before it starts, a ``control_rate`` outside the sampled mode, and a run of more than
    `MAX_STEPS` controller steps.
    """
    for table, content in spec.items():
        if table not in TABLES:
            raise InvalidParameterError(f"{source}: unknown table [{table}]{nearest(table, TABLES)}")
        if table in ARRAY_TABLES:
            if not isinstance(content, list) or not all(isinstance(entry, dict) for entry in content):
                raise InvalidParameterError(
                    f"{source}: [{table}] must be written [[{table}]], one per window"
                )
            entries = content
        else:
            if not isinstance(content, dict):
                raise InvalidParameterError(f"{source}: {table} must be a table, [{table}]")
            entries = [content]
        for index, entry in enumerate(entries):
            where = f"[[{table}]] #{index + 1}" if table in ARRAY_TABLES else f"[{table}]"
            for key, value in entry.items():
                if key not in TABLES[table]:
                    raise InvalidParameterError(
                        f"{source}: {where}: unknown key {key!r}{nearest(key, TABLES[table])}"
                    )
                try:
                    EXPECTED[table, key](value)
                except _Bad as bad:
                    raise InvalidParameterError(
                        f"{source}: {where} {key} = {_shown(value)}; expected {bad}"
                    ) from None
            missing = [key for key in REQUIRED.get(table, ()) if key not in entry]
            if missing:
                raise InvalidParameterError(
                    f"{source}: {where} lacks {', '.join(repr(k) for k in missing)}; "
                    f"each needs {', '.join(REQUIRED[table])}"
                )
            if table in ARRAY_TABLES and not entry["end"] > entry["start"]:
                raise InvalidParameterError(
                    f"{source}: {where} end = {entry['end']!r} s; expected a time after start = {entry['start']!r} s"
                )
    _check_together(spec, source)


def _check_together(spec: Mapping[str, Any], source: str) -> None:
    """The checks that need two keys of a table."""
    robot = spec.get("robot", {})
    given = [key for key in ROBOT_SOURCES if key in robot]
    if len(given) > 1:
        raise InvalidParameterError(
            f"{source}: [robot] has both {given[0]} and {given[1]}; expected one of {', '.join(ROBOT_SOURCES)}"
        )
    controller = spec.get("controller", {})
    if "gamma" in controller and "convergence_rate" in controller:
        raise InvalidParameterError(
            f"{source}: [controller] has both gamma and convergence_rate (2γĒ); expected one of them"
        )
    field_ = spec.get("field", {})
    if "center" in field_ and "centre" in field_:
        raise InvalidParameterError(f"{source}: [field] has both center and centre; expected one of them")
    kind = field_.get("kind", "circle")
    for key in field_:
        for other, keys in FIELD_KINDS.items():
            if key in keys and other != kind:
                raise InvalidParameterError(
                    f"{source}: [field] {key} applies to kind = {other!r} only; this field is kind = {kind!r}"
                )
    simulation = {**SIMULATION_DEFAULTS, **spec.get("simulation", {})}
    mode = simulation["mode"]
    if "control_rate" in spec.get("simulation", {}) and mode != "sampled":
        raise InvalidParameterError(
            f"{source}: [simulation] control_rate = {simulation['control_rate']!r} is the sampled mode's "
            f'controller rate; this run is in mode {mode!r} (set mode = "sampled")'
        )
    if mode == "sampled":
        steps = simulation["duration"] * simulation["control_rate"]
        if steps > MAX_STEPS:
            raise InvalidParameterError(
                f"{source}: [simulation] duration = {simulation['duration']!r} s at control_rate = "
                f"{simulation['control_rate']!r} Hz is {steps:.3g} controller steps; expected at most "
                f"{MAX_STEPS:.3g}"
            )
