"""What the runner refuses before the robot moves, and how it stops on a controller's bad torque.

Each case is one a new user met: a NaN torque reached the robot, a torque of one number was
broadcast to every joint, an unwritable ``out=`` lost the record after the whole run, a PVFC with
gravity compensation on a robot that compensates gravity itself flung the arm, a brake faster than
the loop chattered, a default suspended state started far from the robot.
"""

from __future__ import annotations

import numpy as np
import pytest
from realtime_cases import START, Step, circle_pvfc, scara, simulated

import pvfc
from pvfc.control import EnergyTankImpedance
from pvfc.errors import InvalidParameterError, OutputError, RealtimeError
from pvfc.fields import CircleTrajectory, SuspendedCurveField, figure_eight
from pvfc.realtime import Safety, energy_report_of, run
from pvfc.simulation import SimulationResult


class BadTorque(Step):
    """The damper of `Step`, whose torque turns into ``bad`` from ``at`` [s]."""

    def __init__(self, robot, bad, at: float):
        super().__init__(robot, 0.0, at)
        self.bad = bad

    def torque(self, q, v, t=0.0):
        return np.asarray(self.bad, dtype=float) if t >= self.at else super().torque(q, v, t)


class Spy:
    """A backend's write, recorded."""

    def __init__(self, backend):
        self.written: list[np.ndarray] = []
        write = backend.write

        def spied(tau):
            self.written.append(np.array(tau))
            write(tau)

        backend.write = spied


@pytest.mark.parametrize(
    ("bad", "error"),
    [
        (
            [np.nan, 0.0],
            r"NonFiniteError: BadTorque.step gave the torque \[nan, 0.0\]; expected 2 finite numbers",
        ),
        ([np.inf, 0.0], r"NonFiniteError: BadTorque.step gave the torque \[inf, 0.0\]"),
        ([0.5], r"DimensionError: BadTorque.step gave a torque of shape \(1,\); expected \(2,\)"),
        ([0.1, 0.2, 0.3], r"DimensionError: BadTorque.step gave a torque of shape \(3,\)"),
    ],
)
def test_a_torque_that_is_not_n_finite_numbers_stops_the_run_and_never_reaches_the_robot(
    tmp_path, bad, error
):
    backend = simulated()
    spy = Spy(backend)
    path = tmp_path / "bad.npz"
    with pytest.raises(RealtimeError, match=error) as raised:
        run(BadTorque(scara(), bad, at=0.05), backend, duration=0.3, out=path)
    assert raised.value.reason == "controller"
    assert all(tau.shape == (2,) and np.all(np.isfinite(tau)) for tau in spy.written)  # the brake after it
    assert raised.value.run is not None and raised.value.run.stop.at_rest
    saved = SimulationResult.load(path)  # the partial record, finite
    assert 0.05 <= saved.t[-1] < 0.3 and np.all(np.isfinite(saved.q))


def test_an_unwritable_out_is_refused_before_the_robot_is_connected(tmp_path):
    (tmp_path / "circle.npz").write_text("a file, not a folder")
    backend = simulated()
    connected = []
    connect = backend.connect
    backend.connect = lambda rate: connected.append(rate) or connect(rate)
    with pytest.raises(OutputError, match=r"'.*circle.npz' is a file; expected a folder to write in"):
        run(circle_pvfc(), backend, duration=0.2, out=tmp_path / "circle.npz" / "run.npz")
    assert connected == []
    with pytest.raises(
        InvalidParameterError, match=r"out = 5; expected a path for the record \(.npz\) or None"
    ):
        run(circle_pvfc(), simulated(), duration=0.2, out=5)


def test_gravity_twice_is_refused_and_a_controller_without_it_runs():
    panda = pvfc.Robot.from_example_robot_data(
        "panda", locked_joints=["panda_finger_joint1", "panda_finger_joint2"]
    )
    q0 = np.array([0.0, -0.2, 0.0, -2.0, 0.0, 1.7, 0.8])  # on the circle about (−0.3, −2.0)
    backend = simulated(panda, start=q0, gravity_compensated=True)
    field = pvfc.fields.JointCircleField(dimension=7, joints=(1, 3), centre=(-0.3, -2.0), radius=0.1,
                                         rest=np.array([0.0, 0.0, 1.7, 0.8, 0.0]))  # fmt: skip
    with pytest.raises(
        InvalidParameterError, match=r"compensates gravity itself, and PVFC adds g\(q\) to its torque too"
    ):
        run(pvfc.PVFC(panda, field, energy=5.0, gamma=1.0), backend, duration=0.1)
    done = run(
        pvfc.PVFC(panda, field, energy=5.0, gamma=1.0, gravity_compensation=False), backend, duration=0.1
    )
    assert done.completed


def test_a_brake_faster_than_the_loop_is_refused():
    with pytest.raises(
        InvalidParameterError,
        match=r"Safety.stop_time_constant = 0.0001 s at 1000 Hz; expected more than the period 0.001 s",
    ):
        run(circle_pvfc(), simulated(), duration=0.1, safety=Safety(stop_time_constant=1e-4))


def test_a_record_too_large_for_memory_is_refused_before_anything_is_allocated():
    with pytest.raises(
        InvalidParameterError, match=r"duration = 86400 s at rate = 10000 Hz is \d+ samples, about .* GiB"
    ):
        run(circle_pvfc(), simulated(), duration=86400.0, rate=10_000.0)


def test_a_record_without_a_ledger_has_no_energy_report_and_says_so(tmp_path):
    path = tmp_path / "damper.npz"
    run(Step(scara(), 0.0, at=1.0), simulated(), duration=0.1, out=path)
    with pytest.raises(InvalidParameterError, match=r"the record has no controller ledger"):
        energy_report_of(SimulationResult.load(path))


def test_default_states_start_where_the_robot_is():
    """A tank's storage from the first measured q (not NaN), a curve's parameter nearest the robot (not 0)."""
    robot = scara()
    tank = EnergyTankImpedance(robot, CircleTrajectory(), stiffness=100.0, damping=20.0)
    done = run(tank, simulated(), duration=0.2)
    assert np.all(np.isfinite(done.result.energy)) and np.isfinite(
        done.result.meta["energy_report"]["discretization"]
    )
    assert done.result.energy[0] == pytest.approx(
        tank.tank_level0
        + 0.5 * 100.0 * float(np.sum((np.array(CircleTrajectory().position(0.0)) - np.array(START)) ** 2))
    )
    curve = figure_eight([0.0, 1.2], 0.8, 0.4)
    field = SuspendedCurveField(curve, speed=1.0, gain=4.0, robot=robot)
    suspended = pvfc.SuspendedPVFC(robot, field, energy=10.0, gamma=1.0, speed_gain=2.0)
    done = run(suspended, simulated(start=curve.point(1.0)), duration=0.1)
    assert done.result.state_position["curve_parameter"][0] == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda: Safety(torque_limit=("a", "b")),
            r"Safety.torque_limit = \('a', 'b'\); expected 'urdf', one limit per joint",
        ),
        (lambda: Safety(velocity_limit={"a": 1}), r"Safety.velocity_limit = \{'a': 1\}; expected"),
        (lambda: simulated(lost=5), r"lost = 5; expected the cycles whose command is lost"),
        (
            lambda: pvfc.fields.JointCircleField(dimension=7, joints=(1, 3), rest=np.zeros(7)),
            r"rest = \[0.0, .*\]; expected 5 finite positions, one per coordinate off the circle's joints \(1, 3\)",
        ),
    ],
)
def test_settings_a_user_might_mistype_are_refused_by_name(make, match):
    with pytest.raises(InvalidParameterError, match=match):
        make()


def test_a_damaged_or_foreign_record_is_named(tmp_path):
    from pvfc.simulation import load_runs

    path = tmp_path / "truncated.npz"
    run(circle_pvfc(), simulated(), duration=0.1, out=path)
    path.write_bytes(path.read_bytes()[:300])
    for load in (SimulationResult.load, load_runs):
        with pytest.raises(
            InvalidParameterError, match=r"truncated.npz' is not a results file written by pvfc \(BadZipFile"
        ):
            load(path)
    with pytest.raises(InvalidParameterError, match=r"path = \[.*\]; expected the path of a results file"):
        load_runs([path])


def test_what_the_refusals_still_take():
    """Inputs that worked before the checks above still work (an independent review's list)."""
    from pvfc.errors import TimeLimitError

    circle = pvfc.fields.JointCircleField(
        dimension=4, joints=(0, 1), rest=0.5
    )  # one rest for every other joint
    assert circle.rest.tolist() == [0.5, 0.5]
    backend = simulated(lost=(k for k in (5, 6)))  # any iterable of cycles
    assert backend.robot.lost == {5, 6}
    assert not issubclass(TimeLimitError, OSError)  # an `except OSError` around a run must not take it


def test_a_tank_stepped_first_at_a_later_time_starts_full():
    """Its storage is set up by the first step at that step's t (a settle first sets it at t = 0, as a robot's run)."""
    tank = EnergyTankImpedance(scara(), CircleTrajectory(), stiffness=100.0, damping=20.0)
    tank.reset(None)
    tank.step(np.array(START), np.zeros(2), 1e-3, t=1.0)
    assert tank.tank_level == pytest.approx(tank.tank_level0, abs=1e-12)


def test_a_state_for_a_controller_without_one_is_refused():
    with pytest.raises(InvalidParameterError, match=r"state = 2.5; Step has no controller state: expected None"):
        run(Step(scara(), 0.0, at=1.0), simulated(), duration=0.1, state=2.5)
