"""Loose ends of the edges issue: gain schedules, run lengths, and URDF numbers as urdfdom reads them."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import pvfc
from pvfc.errors import InvalidParameterError, NonFiniteError, URDFError
from pvfc.fields import TwoTaskField
from pvfc.simulation import simulate
from pvfc.simulation.loop import MAX_CONTROL_STEPS

# ----------------------------------------------------------------------------- gain schedules


@pytest.mark.parametrize(
    ("options", "error", "match"),
    [
        ({"values": 1.0}, InvalidParameterError, r"PiecewiseConstant values = 1.0; expected a sequence"),
        (
            {"values": (1.0, 2.0), "switch_times": 5},
            InvalidParameterError,
            r"switch_times = 5; expected a sequence",
        ),
        ({"values": "ab"}, InvalidParameterError, r"values = 'ab'; expected a sequence"),
        ({"values": (1.0, 2.0), "switch_times": "5"}, InvalidParameterError, r"switch_times = '5'"),
        ({"values": (1.0, 2.0), "switch_times": b"5"}, InvalidParameterError, r"switch_times = b'5'"),
        ({"values": None}, InvalidParameterError, r"values = None"),
        ({"values": True}, InvalidParameterError, r"values = True; expected a sequence"),
        ({"values": {1.0}}, InvalidParameterError, r"values = \{1.0\}"),
        ({"values": {"a": 1.0}}, InvalidParameterError, r"values = \{'a': 1.0\}"),
        ({"values": np.ones((1, 1))}, InvalidParameterError, r"values is an array of shape \(1, 1\)"),
        ({"values": np.float64(1.0)}, InvalidParameterError, r"values is an array of shape \(\)|values = "),
        ({"values": (1.0, [2.0]), "switch_times": (1.0,)}, InvalidParameterError, r"values\[1\]"),
        ({"values": (True,)}, InvalidParameterError, r"schedule value = True.*values\[0\]"),
        ({"values": (1.0, 2.0), "switch_times": (math.nan,)}, NonFiniteError, r"switch_times\[0\]"),
        ({"values": (1.0, 2.0), "switch_times": (True,)}, InvalidParameterError, r"switch time = True"),
        (
            {"values": (1.0, 2.0, 3.0), "switch_times": (1.0, 1.0)},
            InvalidParameterError,
            r"strictly increasing",
        ),
        (
            {"values": (1.0, 2.0, 3.0), "switch_times": (2.0, 1.0)},
            InvalidParameterError,
            r"strictly increasing",
        ),
        ({"values": ()}, InvalidParameterError, r"one more value than switch times; got 0"),
        ({"values": (1.0, 2.0)}, InvalidParameterError, r"one more value"),
    ],
)
def test_a_schedule_that_is_not_sequences_of_numbers_is_refused_by_name(options, error, match):
    with pytest.raises(error, match=match):
        pvfc.PiecewiseConstant(**options)


def test_a_schedule_takes_lists_arrays_and_numpy_numbers():
    schedule = pvfc.PiecewiseConstant(values=np.array([1.0, -1.0]), switch_times=[np.float32(2.0)])
    assert schedule.values == (1.0, -1.0) and schedule.switch_times == (2.0,)
    assert schedule(2.0) == 1.0 and schedule(np.int64(3)) == -1.0 and schedule(-1e300) == 1.0
    assert schedule(np.array(3.0)) == -1.0 and schedule(np.float32(1.0)) == 1.0


@pytest.mark.parametrize("t", [math.nan, math.inf, "1", None, np.array([1.0]), np.array(math.nan)])
def test_a_schedule_refuses_a_time_that_is_not_finite(t):
    """bisect puts a NaN t in the first interval: refused, naming t."""
    schedule = pvfc.PiecewiseConstant(values=(1.0, -1.0), switch_times=(2.0,))
    with pytest.raises(InvalidParameterError, match=r"^t = "):
        schedule(t)


# ----------------------------------------------------------------------------- run lengths


@pytest.fixture
def controller():
    return pvfc.PVFC(pvfc.robots.scara(), TwoTaskField(), energy=20.0)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"duration": 1e9}, r"duration = 1e\+09 s at output_rate = 100 Hz is 1e\+11 recorded samples.*GiB"),
        ({"duration": 1.7e308, "output_rate": 1e300}, r"inf recorded samples"),
        ({"duration": 1e9, "output_rate": 1e-6}, r"1e\+09 integration segments"),
        ({"duration": 1e9, "mode": "sampled"}, r"1e\+12 controller steps; expected at most 1e\+09"),
        ({"duration": 1e300, "mode": "sampled", "control_rate": 1e300}, r"inf controller steps"),
        ({"duration": 1e7, "mode": "sampled", "output_rate": 1e-3}, r"controller steps"),
        (
            {"duration": 1e6, "mode": "sampled", "control_rate": 1e3, "output_rate": 1e3},
            r"duration = 1e\+06 s at output_rate = 1000 Hz \(control_rate = 1000 Hz.*recorded samples",
        ),
    ],
)
def test_a_run_whose_record_would_not_fit_is_refused_before_it_starts(controller, options, match):
    """Refused by name, at once: no allocation of the record (a raw _ArrayMemoryError before)."""
    assert MAX_CONTROL_STEPS == 10**9
    duration = options.pop("duration")
    with pytest.raises(InvalidParameterError, match=match):
        simulate(controller, [3.0, 0.0], [1.0, 0.0], duration, progress=False, **options)


def test_a_sampled_run_records_its_last_sample_off_the_output_grid(controller):
    """A duration that is not a whole number of output periods: its end was run but not recorded."""
    result = simulate(controller, [3.0, 0.0], [1.0, 0.0], 0.105, mode="sampled", progress=False)
    assert result.t[-1] == pytest.approx(0.105) and result.t[-2] == pytest.approx(0.1)
    tiny = simulate(controller, [3.0, 0.0], [1.0, 0.0], 0.05, mode="sampled", output_rate=5e-324)
    np.testing.assert_allclose(tiny.t, [0.0, 0.05])


def test_a_long_force_window_costs_no_memory_per_step(controller):
    """The sampled loop once listed every step a force window touched: a window to 1e300 s could not fit."""
    window = pvfc.simulation.ForceWindow(0.02, 1e300, (1.0, 0.0))
    result = simulate(
        controller, [3.0, 0.0], [1.0, 0.0], 0.1, mode="sampled", forces=[window], progress=False
    )
    inside = result.t > 0.021
    np.testing.assert_allclose(result.tau_e[inside, 0], 1.0)
    assert np.all(result.tau_e[result.t < 0.019, 0] == 0.0)


SCENARIOS = ("two-task", "panda-circle", "ur5-circle", "figure-eight", "panda-figure-eight")


def _pvfc(*arguments: str, cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    command = [sys.executable, "-m", "pvfc.cli", *arguments]
    return subprocess.run(command, capture_output=True, text=True, cwd=cwd, env=env, timeout=300)


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize(
    ("duration", "words"),
    [
        ("1e9", ["duration = 1e+09 s", "at most 3600 s"]),
        ("-1", ["duration = -1", "> 0"]),
        ("nan", ["duration = nan", "finite"]),
        ("inf", ["duration = inf", "finite"]),
        ("0", ["duration = 0", "> 0"]),
    ],
)
def test_a_scenario_refuses_a_bad_duration_in_one_line(tmp_path, scenario, duration, words):
    result = _pvfc("run", scenario, "--duration", duration, "--no-plot", "--no-progress", cwd=tmp_path)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"pvfc: error: {scenario}: "), result.stderr
    for word in words:
        assert word in lines[0], lines[0]
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda: pvfc.experiments.two_task.two_task(mode="sampled", control_rate=1e6),
            r"control_rate = 1e\+06",
        ),
        (
            lambda: pvfc.experiments.two_task.two_task(mode="sampled", duration=3600, control_rate=1e5),
            r"steps",
        ),
        (lambda: pvfc.experiments.two_task.two_task(mode="fast"), r"two-task: mode = 'fast'"),
        (lambda: pvfc.experiments.two_task.two_task(duration="10"), r"duration = '10'"),
        (lambda: pvfc.experiments.two_task.two_task(setting=None), r"setting = None"),
        (lambda: pvfc.experiments.task_circle.task_circle("kuka"), r"arm = 'kuka'"),
        (lambda: pvfc.experiments.task_circle.task_circle(energy="abc"), r"panda-circle: energy = 'abc'"),
        (lambda: pvfc.experiments.task_circle.task_circle(desired_speed=math.nan), r"desired_speed = nan"),
        (lambda: pvfc.experiments.figure_eight.figure_eight(energy=-1.0), r"figure-eight: energy = -1"),
        (lambda: pvfc.experiments.figure_eight.panda_figure_eight(duration=1e-5), r"one control period"),
    ],
)
def test_scenario_arguments_are_checked_before_anything_is_built(call, match):
    import pvfc.experiments.figure_eight
    import pvfc.experiments.task_circle
    import pvfc.experiments.two_task  # noqa: F401

    with pytest.raises(InvalidParameterError, match=match):
        call()


# ----------------------------------------------------------------------------- URDF numbers

REFERENCE = {
    "mass": "2",
    "xyz": "0 0 0.5",
    "rpy": "0 0 0.3",
    "ixx": "0.1",
    "axis": "0 1 0",
    "upper": "1",
    "velocity": "2",
    "joint_xyz": "0 0 1",
}


def urdf(**values: str) -> str:
    v = {**REFERENCE, **values}
    return (
        '<robot name="r"><link name="base"/>'
        f'<link name="l"><inertial><origin xyz="{v["xyz"]}" rpy="{v["rpy"]}"/><mass value="{v["mass"]}"/>'
        f'<inertia ixx="{v["ixx"]}" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
        '<joint name="j" type="revolute"><parent link="base"/><child link="l"/>'
        f'<origin xyz="{v["joint_xyz"]}"/><axis xyz="{v["axis"]}"/>'
        f'<limit lower="-1" upper="{v["upper"]}" effort="10" velocity="{v["velocity"]}"/></joint></robot>'
    )


def pinocchio_reads(xml: str) -> tuple | None:
    """What Pinocchio's URDF parser (urdfdom) builds from the text, or None where it refuses it."""
    try:
        model = pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError):
        return None
    inertia = model.inertias[1]
    return (
        inertia.mass,
        tuple(inertia.lever),
        tuple(inertia.inertia.ravel()),
        model.joints[1].shortname(),
        tuple(model.upperPositionLimit),
        tuple(model.velocityLimit),
        tuple(model.jointPlacements[1].translation),
    )


READ_RIGHT = [  # spaces, any number, around and between a vector's components: urdfdom reads them
    {"xyz": "0  0   0.5"},
    {"xyz": " 0 0 0.5 "},
    {"rpy": "0  0  0.3"},
    {"axis": "  0 1 0  "},
    {"joint_xyz": "0    0 1"},
]


@pytest.mark.parametrize("values", READ_RIGHT)
def test_vectors_with_extra_spaces_load_as_pinocchio_reads_them(values):
    reference = pinocchio_reads(urdf())
    assert pinocchio_reads(urdf(**values)) == reference
    robot = pvfc.Robot.from_urdf(urdf(**values))
    assert robot.model.inertias[1].mass == 2.0
    np.testing.assert_array_equal(robot.model.inertias[1].lever, [0.0, 0.0, 0.5])


#: (values, attribute named): urdfdom reads 0, drops the inertial, or refuses the file; a lone number
#: padded only in front urdfdom reads right (LEADING), refused by one rule all the same: no padding
LEADING = ({"mass": " 2"}, {"mass": "&#9;2"})
READ_WRONG = [
    ({"mass": " 2 "}, "value"),
    ({"mass": "2 "}, "value"),
    ({"mass": " 2"}, "value"),
    ({"mass": "2&#10;"}, "value"),
    ({"mass": "&#9;2"}, "value"),
    ({"mass": "2&#160;"}, "value"),
    ({"ixx": "0.2 "}, "ixx"),
    ({"upper": "0.5 "}, "upper"),
    ({"velocity": "3&#13;"}, "velocity"),
    ({"xyz": "0&#9;0&#9;0.5"}, "xyz"),
    ({"xyz": "0&#10;0&#10;0.5"}, "xyz"),
    ({"xyz": "0 0 0.5&#9;"}, "xyz"),
    ({"rpy": "0&#9;0 0.3"}, "rpy"),
    ({"axis": "0&#9;1&#9;0"}, "xyz"),
    ({"joint_xyz": "0&#13;0 1"}, "xyz"),
    ({"joint_xyz": "0&#160;0 1"}, "xyz"),
    ({"xyz": "0\t0\t0.5"}, "xyz"),  # written as such: lxml reads spaces, urdfdom the tabs
    ({"xyz": "0\n0\n0.5"}, "xyz"),
    ({"mass": "2\n"}, "value"),
    ({"axis": "0\r1 0"}, "xyz"),
]


@pytest.mark.parametrize(("values", "attribute"), READ_WRONG)
def test_numbers_urdfdom_would_misread_are_refused_naming_the_attribute(values, attribute):
    text = urdf(**values)
    if values not in LEADING:  # the reason: Pinocchio builds something else, or nothing
        assert pinocchio_reads(text) != pinocchio_reads(urdf())
    with pytest.raises(URDFError, match=rf"{attribute}="):
        pvfc.Robot.from_urdf(text)


def test_a_tab_in_a_comment_or_between_attributes_is_no_number():
    text = urdf().replace(
        '<link name="base"/>', '<!-- a\ttab <mass value="1\t2"/> -->\n<link\tname="base"\n/>'
    )
    assert pinocchio_reads(text) == pinocchio_reads(urdf())
    assert pvfc.Robot.from_urdf(text).model.inertias[1].mass == 2.0


def test_a_line_break_written_in_a_link_name_is_refused():
    """lxml reads 'a b' (checked fine); urdfdom keeps the line break in the name."""
    text = urdf().replace('name="l"', 'name="a\nb"').replace('link="l"', 'link="a\nb"')
    with pytest.raises(URDFError, match=r"name='a"):
        pvfc.Robot.from_urdf(text)
