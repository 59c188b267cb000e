"""Robot descriptions shipped with pvfc.

``scara()`` is the two-link SCARA of the paper's Sections V–VI (parameters documented in
``scara.urdf``); ``rrpc_arm()`` is a small test robot with revolute, prismatic and continuous
joints and gravity that does work.
"""

from __future__ import annotations

from pathlib import Path

from pvfc.errors import ResourceNotFoundError
from pvfc.model import Robot

__all__ = ["ROBOTS_DIR", "rrpc_arm", "scara", "urdf_path"]

ROBOTS_DIR = Path(__file__).resolve().parent


def urdf_path(name: str) -> Path:
    """Path of a shipped URDF by stem, e.g. ``urdf_path("scara")``."""
    path = ROBOTS_DIR / f"{name}.urdf"
    if not path.is_file():
        shipped = sorted(p.stem for p in ROBOTS_DIR.glob("*.urdf"))
        raise ResourceNotFoundError(f"no shipped robot {name!r}; shipped: {shipped}")
    return path


def scara() -> Robot:
    """The paper's two-link SCARA: continuous joints about z, moving in the horizontal plane."""
    return Robot.from_urdf(urdf_path("scara"))


def rrpc_arm() -> Robot:
    """Four-joint test arm (revolute, revolute, prismatic, continuous) with gravity."""
    return Robot.from_urdf(urdf_path("rrpc_arm"))
