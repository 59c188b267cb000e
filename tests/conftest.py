"""Shared fixtures: every robot the tests run on is loaded once per session."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pvfc
import pvfc.robots

PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]

ROBOT_NAMES = ["scara", "panda", "ur5", "rrpc_arm"]

_cache: dict[str, pvfc.Robot] = {}


def load_robot(name: str) -> pvfc.Robot:
    if name not in _cache:
        if name == "scara":
            _cache[name] = pvfc.robots.scara()
        elif name == "rrpc_arm":
            _cache[name] = pvfc.robots.rrpc_arm()
        elif name == "panda":
            _cache[name] = pvfc.Robot.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
        else:
            _cache[name] = pvfc.Robot.from_example_robot_data(name)
    return _cache[name]


@pytest.fixture(params=ROBOT_NAMES)
def robot(request) -> pvfc.Robot:
    return load_robot(request.param)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def pvfc_command(*args: str, cwd=None, timeout: float = 600, **options) -> subprocess.CompletedProcess:
    """The installed ``pvfc`` console script, run as a user would."""
    exe = shutil.which("pvfc") or str(Path(sys.executable).with_name("pvfc"))
    return subprocess.run([exe, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout, **options)
