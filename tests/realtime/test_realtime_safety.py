"""The safety layer, one guard at a time, against the in-process robot; and what its changes cost in energy."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from realtime_cases import (
    FLYWHEEL,
    FailsAt,
    Push,
    SlowFrom,
    Step,
    Unpaying,
    circle_pvfc,
    created_beyond_ledger,
    scara,
    simulated,
)

import pvfc
from pvfc.errors import RealtimeError
from pvfc.fields import JointCircleField
from pvfc.realtime import FRANKA_REFLEX_AFTER, FRANKA_TORQUE_RATE, Safety, run
from pvfc.simulation import SimulationResult

RATE = 1000.0
STEP = Safety().torque_rate / RATE  # 1 N·m a cycle, less the margin for rounding
TIGHT = 1e-12  # [N·m]: a limit is met to rounding
ROUNDING = 1e-9  # [J]


def torque_steps(done) -> np.ndarray:
    """|Δτ| between consecutive torques written, joint by joint (k − 1, n)."""
    written = done.extras["tau_written"]
    written = written[np.isfinite(written[:, 0])]
    return np.abs(np.diff(np.vstack([np.zeros(written.shape[1]), written]), axis=0))


def test_a_torque_step_is_rate_limited_not_aborted():
    """The robot stops at a torque discontinuity (Franka's check); the rate limit ramps the step at 1 N·m a cycle."""
    robot = scara()
    done = run(Step(robot, 20.0, at=0.1), simulated(torque_rate=FRANKA_TORQUE_RATE), duration=0.5)
    assert done.completed
    written, commanded = done.extras["tau_written"], done.extras["tau_commanded"]
    k0 = 100  # the step's first sample
    rise = written[k0 : k0 + 19, 0] - written[k0 - 1 : k0 + 18, 0]
    np.testing.assert_allclose(rise, STEP, atol=TIGHT)  # exactly one step a cycle while it catches up
    assert torque_steps(done).max() <= STEP + TIGHT
    caught = int(np.flatnonzero(np.abs(written[k0:400, 0] - commanded[k0:400, 0]) < TIGHT)[0])
    assert 19 <= caught <= 22  # 20 N·m at 1 N·m a cycle, while the damper's share moves a little
    assert done.summary["rate_limited_cycles"] >= 19


def test_without_the_rate_limit_the_robot_aborts_and_the_record_is_kept(tmp_path):
    robot = scara()
    with pytest.raises(RealtimeError, match="controller_torque_discontinuity") as caught:
        run(
            Step(robot, 20.0, at=0.1),
            simulated(torque_rate=FRANKA_TORQUE_RATE),
            duration=0.5,
            safety=Safety(torque_rate=None),
            out=tmp_path / "aborted.npz",
        )
    error = caught.value
    assert error.reason == "backend" and str(tmp_path / "aborted.npz") in str(error)
    partial = SimulationResult.load(tmp_path / "aborted.npz")
    assert partial.meta["stop"]["reason"] == "backend"
    assert partial.t[-1] == pytest.approx(0.1)  # the step was refused: no state after it


def test_torque_limits_come_from_the_description():
    robot = scara()  # effort limits 200 and 50 N·m
    done = run(Push(robot, 80.0, joint=1), simulated(), duration=0.05, safety=Safety(torque_rate=None))
    assert done.completed
    running = done.extras["phase"] == 0
    np.testing.assert_array_equal(done.extras["tau_commanded"][running, 1], 80.0)
    np.testing.assert_array_equal(done.extras["tau_written"][running, 1], robot.effort_limit[1])
    assert np.all(done.extras["guard"][running] == 1)  # clipped, every cycle
    assert (
        np.abs(done.extras["tau_written"][:, 1][np.isfinite(done.extras["tau_written"][:, 1])]).max() <= 50.0
    )


def test_the_position_guard_stops_within_its_margin():
    robot = scara()
    safety = Safety(position_limit=([-1.5, -3.0], [1.5, 3.0]), position_margin=0.25)
    done = run(Push(robot, 5.0, joint=0), simulated(), duration=5.0, safety=safety)
    stop, q = done.stop, done.result.q
    assert stop.reason == "position_limit" and "joint 'joint1'" in stop.message and "1.25" in stop.message
    assert q[stop.cycle, 0] > 1.25 >= q[stop.cycle - 1, 0]
    assert stop.at_rest and np.abs(done.result.v[-1]).max() <= safety.rest_speed
    assert q[:, 0].max() < 1.5  # the ramp-down stopped it before the limit itself


def test_the_velocity_guard_stops_within_its_margin():
    robot = scara()
    safety = Safety(velocity_limit=(5.0, 1.0), velocity_margin=0.1)
    done = run(Push(robot, 2.0, joint=1), simulated(), duration=5.0, safety=safety)
    stop, v = done.stop, done.result.v
    assert stop.reason == "velocity_limit" and "joint 'joint2'" in stop.message
    assert abs(v[stop.cycle, 1]) > 0.9 >= abs(v[stop.cycle - 1, 1])
    assert stop.at_rest


def test_the_watchdog_stops_on_lost_commands_before_the_robots_reflex():
    lost = range(300, 315)  # 15 in a row: the robot's reflex needs 20
    done = run(circle_pvfc(), simulated(lost=lost), duration=1.0, state=FLYWHEEL)
    stop = done.stop
    assert stop.reason == "watchdog" and "10 consecutive" in stop.message
    assert done.extras["lost_commands"][stop.cycle] == 10
    assert stop.at_rest and done.summary["lost_commands"] == len(lost)


def test_without_the_watchdog_the_robot_stops_itself():
    lost = range(300, 300 + FRANKA_REFLEX_AFTER + 5)
    with pytest.raises(RealtimeError, match="communication_constraints_violation") as caught:
        run(
            circle_pvfc(),
            simulated(lost=lost),
            duration=1.0,
            state=FLYWHEEL,
            safety=Safety(watchdog_cycles=None),
        )
    partial = caught.value.run.result
    assert partial.t[-1] == pytest.approx((300 + FRANKA_REFLEX_AFTER - 1) / RATE)


def test_the_watchdog_stops_on_late_cycles():
    done = run(SlowFrom(at=0.2, seconds=0.0015), simulated(), duration=1.0, state=FLYWHEEL)
    stop, late = done.stop, done.extras["late"]
    assert stop.reason == "watchdog" and "late" in stop.message
    assert late[stop.cycle - 10 : stop.cycle].all()
    assert done.result.t[stop.cycle] < 0.2 + 0.02


def test_an_exception_ramps_down_to_rest_then_is_raised(tmp_path):
    with pytest.raises(RealtimeError, match="ZeroDivisionError: a bug in the controller") as caught:
        run(FailsAt(0.3), simulated(), duration=1.0, state=FLYWHEEL, out=tmp_path / "failed.npz")
    error = caught.value
    assert error.reason == "controller" and isinstance(error.__cause__, ZeroDivisionError)
    done = error.run
    phase = done.extras["phase"]
    assert done.result.t[phase == 1][0] == pytest.approx(0.3)
    assert torque_steps(done).max() <= STEP + TIGHT  # smooth: within the rate limit all the way
    assert done.stop.at_rest and np.abs(done.result.v[-1]).max() <= Safety().rest_speed
    assert SimulationResult.load(tmp_path / "failed.npz").meta["stop"]["reason"] == "controller"


class Interrupts(pvfc.PVFC):
    """PVFC on the circle that presses Ctrl-C on its own process at t = ``at``."""

    def __init__(self, at):
        super().__init__(scara(), JointCircleField(normal_gain=3.0), energy=5.0, gamma=1.0)
        self.at, self.pressed = at, False

    def step(self, q, v, dt, t=0.0):
        if t >= self.at and not self.pressed:
            self.pressed = True
            os.kill(os.getpid(), signal.SIGINT)
        return super().step(q, v, dt, t)


def test_ctrl_c_ramps_down_and_returns():
    done = run(Interrupts(0.4), simulated(), duration=5.0, state=FLYWHEEL)
    assert done.stop.reason == "interrupted" and done.stop.at_rest
    assert done.stop.time == pytest.approx(0.401)  # noticed at the next sample
    assert torque_steps(done).max() <= STEP + TIGHT
    assert signal.getsignal(signal.SIGINT) is not None  # the handler given back


def test_a_limited_torque_creates_no_energy():
    """Tight limits bite all run long; the flywheel pays what they change, so the true state shows nothing beyond the ledger."""
    safety = Safety(torque_rate=15.0, torque_limit=(3.0, 1.0))
    results = {}
    for name, kind in (("paid", pvfc.PVFC), ("unpaid", Unpaying)):
        controller = kind(
            scara(),
            JointCircleField(normal_gain=3.0),
            energy=5.0,
            gamma=1.0,
            speed_gain=0.5,
            desired_speed=2.0,
        )
        backend = simulated()
        done = run(controller, backend, duration=3.0, state=FLYWHEEL, safety=safety)
        assert (
            done.completed
            and done.summary["rate_limited_cycles"] > 100
            and done.summary["clipped_cycles"] > 100
        )
        written, commanded, q = done.extras["tau_written"], done.extras["tau_commanded"], done.result.q
        rows = np.isfinite(commanded[:-1, 0])
        changed = np.sum(((written - commanded)[:-1] * np.diff(q, axis=0))[rows])
        results[name] = (created_beyond_ledger(backend, controller, 0.5 * FLYWHEEL**2), changed, done)
    created, changed, _ = results["paid"]
    assert abs(changed) > 1e-2  # the guards' change did that much work on the robot
    assert abs(created) <= ROUNDING
    created, _, done = results["unpaid"]
    assert abs(created) > 1e-2  # the test can fail: unpaid, the same change is energy made
    assert created == pytest.approx(done.summary["unpaid_work"], rel=1e-9)


def test_the_suspended_controller_pays_what_the_guards_change():
    """SuspendedPVFC's flywheel pays on [q; s]: the guards' change on the joints, the curve parameter's torque left as the law's."""
    from pvfc.fields import SuspendedCurveField, figure_eight

    robot = scara()
    curve = figure_eight([0.0, 1.2], 0.8, 0.4)
    controller = pvfc.SuspendedPVFC(
        robot, SuspendedCurveField(curve, speed=1.0, gain=4.0, robot=robot), energy=8.0, gamma=1.0
    )
    q0 = curve.point(1.0)
    s0 = float(controller.initial_state_positions(q0)[0])
    state = [s0, 0.0, controller.flywheel_velocity_on_field(q0, s0)]
    backend = simulated(start=q0)
    done = run(
        controller,
        backend,
        duration=2.0,
        state=state,
        safety=Safety(torque_rate=30.0, torque_limit=(6.0, 2.0)),
    )
    assert done.completed and done.summary["rate_limited_cycles"] + done.summary["clipped_cycles"] > 100
    stored0 = controller.state_energy(np.array(state))
    assert abs(created_beyond_ledger(backend, controller, stored0)) <= ROUNDING
    s = done.result.state_position["curve_parameter"]
    assert s[0] == pytest.approx(s0) and s[-1] > s0 + 0.5  # the curve's point moved on
