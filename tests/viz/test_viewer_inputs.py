"""What the viewer takes: results typed as SimulationResult, contours by protocol, errors that name the fault."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest
from conftest import load_robot
from test_viewer import line_points, scene_commands

from pvfc.errors import InvalidParameterError
from pvfc.fields import CircleContour, ClosedCurveContour, JointCircleField, LissajousCurve
from pvfc.simulation import SimulationResult
from pvfc.viz import Viewer, animate_run, compare_runs
from pvfc.viz.markers import DrawnCurve, JointCircle, as_contour, contour_joint_path
from pvfc.viz.scene import open_viewers


def still_run(nv: int = 2, samples: int = 11, flywheel: float | None = None) -> SimulationResult:
    """A run of ``samples`` over 1 s at q = 0, without simulating; a flywheel turning at ``flywheel`` rad/s."""
    t = np.linspace(0.0, 1.0, samples)
    zeros = np.zeros((samples, nv))
    scalar = np.zeros(samples)
    state = {} if flywheel is None else {"flywheel": np.full(samples, flywheel)}
    return SimulationResult(
        t=t,
        q=zeros,
        v=zeros,
        tau=zeros,
        tau_e=zeros,
        energy=scalar,
        external_work=scalar,
        friction_work=scalar,
        control_work=scalar,
        beta=scalar,
        state_velocity=state,
        state_torque={name: scalar for name in state},
    )


def test_the_shipped_contours_meet_the_protocols():
    circle = JointCircleField(dimension=7, joints=(1, 3), centre=(0.0, -1.5), radius=0.3)
    assert isinstance(circle, JointCircle) and as_contour(circle) is circle
    square = [[0.3, 0.0, 0.4], [0.4, 0.0, 0.4], [0.4, 0.1, 0.4], [0.3, 0.1, 0.4]]
    drawn = [
        CircleContour((0.4, 0.0, 0.3), 0.1),
        ClosedCurveContour(square),
        LissajousCurve((0.4, 0.0, 0.3), (0.1, 0.05)),  # a 3-D curve gives world points
    ]
    for curve in drawn:
        assert isinstance(curve, DrawnCurve) and not isinstance(curve, JointCircle)
        assert as_contour(curve) is curve and curve.points(50).shape == (50, 3)


def test_a_joint_circle_goes_round_its_two_joints_and_leaves_the_others_at_zero():
    circle = JointCircleField(dimension=4, joints=(3, 1), center=(0.5, -0.25), radius=0.2)
    q = contour_joint_path(circle, 4, count=9)
    angle = np.linspace(0.0, 2.0 * math.pi, 9)
    np.testing.assert_allclose(q[:, 3], 0.5 + 0.2 * np.cos(angle), atol=1e-15)
    np.testing.assert_allclose(q[:, 1], -0.25 + 0.2 * np.sin(angle), atol=1e-15)
    np.testing.assert_array_equal(q[:, [0, 2]], 0.0)
    with pytest.raises(InvalidParameterError, match=r"joints \(3, 1\).*two distinct joints of 0\.\.1"):
        contour_joint_path(circle, 2)
    lopsided = types.SimpleNamespace(joints=(0, 1), center=(0.0, 0.0, 0.0), radius=1.0)
    with pytest.raises(InvalidParameterError, match=r"center \[0\.0, 0\.0, 0\.0\].*a centre of two numbers"):
        contour_joint_path(lopsided, 2)


@pytest.mark.parametrize(
    "contour, missing",
    [
        (types.SimpleNamespace(radius=0.5, center=(0.2, -0.1)), "a JointCircle needs 'joints'"),
        (
            types.SimpleNamespace(radius=0.5, centre=(0.2, -0.1), joints=(0, 1)),
            "a JointCircle needs 'center'",
        ),
        (object(), "a JointCircle needs 'joints', 'center', 'radius'; a DrawnCurve needs 'points'"),
    ],
)
def test_a_contour_without_the_protocols_members_is_refused_by_name_before_a_server_starts(contour, missing):
    robot = load_robot("scara")
    with pytest.raises(InvalidParameterError, match=missing) as caught:
        compare_runs(robot, {"PVFC": still_run()}, contour=contour)
    assert "cannot be drawn" in str(caught.value) and type(contour).__name__ in str(caught.value)
    assert open_viewers() == []  # refused before a viewer (and its server) was made


@pytest.mark.parametrize(
    "wrong", [{"t": [0.0, 1.0], "q": [[0.0, 0.0]] * 2}, types.SimpleNamespace(t=[0.0], q=[[0.0]])]
)
def test_a_result_of_the_wrong_type_is_refused_by_name(wrong):
    robot = load_robot("scara")
    with pytest.raises(
        InvalidParameterError,
        match=rf"compare_runs 'DCCL': got a {type(wrong).__name__}; expected a SimulationResult",
    ):
        compare_runs(robot, {"PVFC": still_run(), "DCCL": wrong})
    with pytest.raises(
        InvalidParameterError, match=r"animate_run 'arm': got a .*; expected a SimulationResult"
    ):
        animate_run(robot, wrong, name="arm")
    assert open_viewers() == []


def test_animate_refuses_a_wrong_result_and_a_flywheel_of_no_run():
    robot = load_robot("scara")
    with Viewer() as viewer:
        view = viewer.add_robot(robot, "arm", label=False)
        with pytest.raises(
            InvalidParameterError, match=r"animate 'arm': got a dict; expected a SimulationResult"
        ):
            viewer.animate({view: {"t": [0.0], "q": [[0.0, 0.0]]}})
        node = viewer.add_flywheel("other", (0.0, 0.0, 0.0))
        with pytest.raises(
            InvalidParameterError,
            match=r"flywheel 'flywheels/other' shows run 'other'; .* \(\['flywheels/other'\]\) and a run's name \(\['arm'\]\)",
        ):
            viewer.animate({view: still_run()}, flywheels={node: "other"})
        with pytest.raises(InvalidParameterError, match=r"flywheel 'flywheels/arm' shows run 'arm'"):
            viewer.animate({view: still_run()}, flywheels={"flywheels/arm": "arm"})  # never added


def test_a_drawn_curve_is_drawn_as_its_own_points_beside_each_arm():
    robot = load_robot("scara")
    circle = CircleContour((0.5, 0.2, 0.1), 0.15)
    with compare_runs(
        robot, {"PVFC": still_run(flywheel=1.0), "DCCL": still_run()}, contour=circle
    ) as viewer:
        commands = scene_commands(viewer.static_html())
    offsets = {
        c["path"]: np.array(c["matrix"]).reshape(4, 4, order="F")[:3, 3]
        for c in commands
        if c["type"] == "set_transform" and c["path"] in ("/meshcat/PVFC", "/meshcat/DCCL")
    }
    for name, offset in offsets.items():
        drawn = line_points(commands, f"/meshcat/paths/{name.rsplit('/', 1)[1]}_contour")
        np.testing.assert_allclose(drawn, circle.points() + offset, atol=1e-6)  # float32 in the page
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    assert "/meshcat/flywheels/PVFC/disc" in objects and "/meshcat/flywheels/DCCL/disc" not in objects


def test_a_run_of_another_robot_or_a_diverged_one_is_refused_by_name():
    """They reached Pinocchio (a raw IndexError) and meshcat ("Eigenvalues did not converge")."""
    robot = load_robot("scara")
    with pytest.raises(
        InvalidParameterError, match=r"animate_run 'arm': the run's q has shape \(11, 4\); expected \(T, 2\)"
    ):
        animate_run(robot, still_run(nv=4), name="arm")
    diverged = still_run()
    diverged.q[6:] = np.nan
    with pytest.raises(
        InvalidParameterError, match=r"compare_runs 'PVFC': the run's q is not finite from t = 0.6 s"
    ):
        compare_runs(robot, {"PVFC": diverged})
    with pytest.raises(InvalidParameterError, match=r"compare_runs: runs = \{\}; expected at least one"):
        compare_runs(robot, {})
    assert open_viewers() == []


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Viewer(fps=0), r"Viewer: fps = 0; expected a number > 0"),  # it divided by zero
        (lambda: Viewer(fps=-5), r"Viewer: fps = -5; expected a number > 0"),  # it drew no frame
        (lambda: Viewer(fps=29.5), r"fps = 29.5; expected a whole number"),
    ],
)
def test_a_frame_rate_that_draws_nothing_is_refused(make, match):
    with pytest.raises(InvalidParameterError, match=match):
        make()


def test_a_refused_framing_or_speed_leaves_the_viewer_as_it_was():
    """A refused frame() kept its bad points, and every later automatic framing failed with them."""
    robot = load_robot("scara")
    with Viewer() as viewer:
        view = viewer.add_robot(robot, "arm", label=False)
        for call, match in (
            (
                lambda: viewer.frame([[math.nan, 0.0, 0.0]]),
                r"frame: points = \[\[nan, 0.0, 0.0\]\]; expected k × 3",
            ),
            (lambda: viewer.frame([[1.0, 2.0]]), r"frame: points = \[\[1.0, 2.0\]\]"),
            (lambda: viewer.frame(elevation=math.inf), r"frame: elevation = inf; expected a finite number"),
            (lambda: viewer.frame(elevation=120.0), r"frame: elevation = 120 deg; expected −90 to 90"),
            (lambda: viewer.frame(azimuth=math.nan), r"frame: azimuth = nan"),
            (
                lambda: viewer.animate({view: still_run()}, speed=0.0),
                r"animate: speed = 0; expected a number > 0",
            ),
        ):
            with pytest.raises(InvalidParameterError, match=match):
                call()
        assert viewer.animate({view: still_run()}) > 0  # the viewer still frames and animates
        assert np.all(np.isfinite(viewer.frame().position))
