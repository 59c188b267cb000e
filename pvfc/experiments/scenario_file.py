"""The TOML scenario file of ``pvfc run custom --config``: its keys, read and checked before anything runs.

Every table and key is known: a typo (``gama``, ``[controler]``) is refused with the nearest valid
name, so a run never goes ahead on defaults the user did not ask for.
"""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..errors import InvalidParameterError, ResourceNotFoundError

__all__ = ["ARRAY_TABLES", "REQUIRED", "TABLES", "nearest", "read_scenario_file", "check_scenario"]

#: table → the keys it may hold
TABLES: dict[str, tuple[str, ...]] = {
    "robot": ("urdf", "example_robot_data", "locked_joints"),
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
#: tables written as ``[[name]]``, one entry per window
ARRAY_TABLES = ("force", "outage")
#: keys every entry of an array table needs
REQUIRED = {"force": ("start", "end", "torque"), "outage": ("start", "end")}


def nearest(name: str, valid: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest valid name, or the list of valid names."""
    valid = sorted(valid)
    close = difflib.get_close_matches(name, valid, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else f" (expected one of {', '.join(valid)})"


def read_scenario_file(path: str | Path) -> dict[str, Any]:
    """The scenario file at ``path``, parsed and checked (:func:`check_scenario`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ResourceNotFoundError(f"scenario file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise InvalidParameterError(
            f"scenario file {str(path)!r} is a folder; expected a .toml file"
        ) from None
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidParameterError(f"scenario file {str(path)!r} cannot be read: {err}") from None
    try:
        spec = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InvalidParameterError(f"scenario file {str(path)!r} is not valid TOML: {err}") from None
    check_scenario(spec, str(path))
    return spec


def check_scenario(spec: dict[str, Any], source: str) -> None:
    """Refuse unknown tables and keys (naming the nearest valid one) and array entries missing a key."""
    for table, content in spec.items():
        if table not in TABLES:
            raise InvalidParameterError(f"{source}: unknown table [{table}]{nearest(table, TABLES)}")
        if table in ARRAY_TABLES:
            if not isinstance(content, list):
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
            for key in entry:
                if key not in TABLES[table]:
                    raise InvalidParameterError(
                        f"{source}: {where}: unknown key {key!r}{nearest(key, TABLES[table])}"
                    )
            missing = [key for key in REQUIRED.get(table, ()) if key not in entry]
            if missing:
                raise InvalidParameterError(
                    f"{source}: {where} lacks {', '.join(repr(k) for k in missing)}; "
                    f"each needs {', '.join(REQUIRED[table])}"
                )
