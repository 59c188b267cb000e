"""The runner against a robot in another process over UDP on 127.0.0.1, on the wall clock, started and stopped here.

The robot (pvfc.realtime.loopback_server) behaves as the Franka protocol does: a command late
past its period is lost (the robot holds its last torque), 20 in a row stop it with a reflex, and
a torque that jumps faster than 1000 N·m/s stops it with ``controller_torque_discontinuity``.
On this shared 2-core machine some commands are lost (the robot's success rate, recorded), so the
figures asked of a run are lenient where the machine's load, not the code, decides them.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from realtime_cases import FLYWHEEL, START, Step, circle_pvfc, scara

import pvfc.robots
from pvfc.errors import BackendError, InvalidParameterError, RealtimeError
from pvfc.realtime import FRANKA_TORQUE_RATE, Safety, run
from pvfc.realtime.loopback import LoopbackBackend
from pvfc.realtime.loopback_process import LoopbackServer
from pvfc.simulation import SimulationResult

#: a robot process at 1 kHz on two shared cores: no other test beside it (tests/conftest.py's MachineShare)
pytestmark = pytest.mark.alone

STEP = Safety().torque_rate / 1000.0  # 1 N·m a cycle, less the margin for rounding
LOADED = 0.8  # the least success rate asked of a run on a busy machine (Franka's "many lost": < 0.95)
WAIT = 1.0  # [s] without a state before the link counts as lost: a busy machine starves the robot for 0.1 s
#: the robot's reflex and the watchdog here: a machine shared with other work starves a process
#: for 20 ms and more at times, which Franka's 20 cycles would stop on; these tests are about the
#: loop, the Ctrl-C and the link, and the 20-cycle reflex itself is tested in-process
#: (test_realtime_safety.py), where no scheduler can stall it
REFLEX_AFTER = 200
LENIENT = Safety(watchdog_cycles=REFLEX_AFTER - 1)


def robot_server(**options) -> LoopbackServer:
    options.setdefault("reflex_after", REFLEX_AFTER)
    return LoopbackServer(pvfc.robots.urdf_path("scara"), START, torque_rate=FRANKA_TORQUE_RATE, **options)


@pytest.fixture(scope="module")
def server():
    with robot_server() as running:
        yield running


def torque_steps(done) -> np.ndarray:
    """|τ_written,k − τ_held,k|: each torque sent against the one the robot reported holding (the rate limit's reference)."""
    written, held = done.extras["tau_written"][1:], done.extras["tau_applied"][:-1]
    rows = np.isfinite(written[:, 0])
    return np.abs(written[rows] - held[rows])


def test_pvfc_holds_the_circle_over_loopback(server):
    done = run(circle_pvfc(), server.backend(timeout=WAIT), duration=2.0, state=FLYWHEEL, safety=LENIENT)
    summary, result = done.summary, done.result
    assert done.completed and done.stop.at_rest, done.stop
    assert summary["success_rate"] >= LOADED, summary
    assert summary["robot_cycles"] >= 2000  # the robot's clock: 1 kHz, stretched where it fell behind
    late = (done.extras["phase"] == 0) & (result.t > 1.0)
    assert np.abs(result.contour_error[late]).max() < 0.05
    assert torque_steps(done).max() <= STEP + 1e-12  # the robot's discontinuity reflex never fired
    # the robot's report of the torque it applied: what was written, or held over a lost command
    applied, written = done.extras["tau_applied"][:-1], done.extras["tau_written"][:-1]
    extras = done.extras
    fresh = (extras["lost_commands"][1:] == 0) & (
        extras["skipped_states"][1:] == 0
    )  # the next state came in turn
    assert fresh.mean() > LOADED
    np.testing.assert_array_equal(applied[fresh], written[fresh])


def test_a_torque_step_is_rate_limited_not_aborted(server, tmp_path):
    robot = scara()
    done = run(Step(robot, 20.0, at=0.2), server.backend(timeout=WAIT), duration=0.6, safety=LENIENT)
    assert done.completed, done.stop
    written = done.extras["tau_written"][:, 0]
    assert np.nanmax(written) > 19.0 and done.summary["rate_limited_cycles"] >= 19
    with pytest.raises(RealtimeError, match="controller_torque_discontinuity") as caught:
        run(
            Step(robot, 20.0, at=0.2),
            server.backend(timeout=WAIT),
            duration=0.6,
            safety=Safety(torque_rate=None, watchdog_cycles=REFLEX_AFTER - 1),
            out=tmp_path / "step.npz",
        )
    assert caught.value.reason == "backend"
    partial = SimulationResult.load(tmp_path / "step.npz")
    assert 0.19 < partial.t[-1] < 0.25  # the robot refused the step: nothing after it


def test_a_server_killed_mid_run_gives_a_clear_error_and_a_saved_partial_record(tmp_path):
    path = tmp_path / "killed.npz"
    with robot_server() as own:
        backend = own.backend(timeout=WAIT)
        killer = threading.Timer(1.5, own.kill)  # once the run is well under way
        killer.start()
        try:
            with pytest.raises(RealtimeError, match="connection is lost") as caught:
                run(circle_pvfc(), backend, duration=10.0, state=FLYWHEEL, out=path)
        finally:
            killer.cancel()
    error = caught.value
    assert error.reason == "backend" and str(path) in str(error)
    assert isinstance(error.__cause__, BackendError) and error.__cause__.reason == "connection_lost"
    partial = SimulationResult.load(path)
    assert partial.meta["stop"]["reason"] == "backend"
    assert 0.3 < partial.t[-1] < 10.0
    assert np.all(np.isfinite(partial.q))


CHILD = """
import json, sys
import pvfc
from pvfc.fields import JointCircleField
from pvfc.realtime import Safety, run
from pvfc.realtime.loopback import LoopbackBackend


class Announcing(pvfc.PVFC):
    announced = False

    def step(self, q, v, dt, t=0.0):
        if t >= 0.2 and not self.announced:  # inside the loop: Ctrl-C is watched from here on
            self.announced = True
            print("running", flush=True)
        return super().step(q, v, dt, t)


controller = Announcing(pvfc.robots.scara(), JointCircleField(normal_gain=3.0), energy=5.0, gamma=1.0)
backend = LoopbackBackend(int(sys.argv[1]), timeout=1.0)
done = run(controller, backend, duration=60.0, state=2.5, safety=Safety(watchdog_cycles=199), out=sys.argv[2])
print(json.dumps({"reason": done.stop.reason, "at_rest": done.stop.at_rest, "time": done.stop.time}), flush=True)
"""


def test_ctrl_c_mid_run_ramps_down_without_a_reflex(server, tmp_path):
    script, path = tmp_path / "child.py", tmp_path / "interrupted.npz"
    script.write_text(CHILD)
    child = subprocess.Popen(
        [sys.executable, str(script), str(server.port), str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "running"
        time.sleep(0.5)
        child.send_signal(signal.SIGINT)
        output, errors = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == 0, errors
    stop = json.loads(output.strip().splitlines()[-1])
    assert stop["reason"] == "interrupted" and stop["at_rest"]
    record = SimulationResult.load(path)
    phase = np.load(path)["phase"]
    assert 0.5 < stop["time"] < 30.0 and (phase == 1).sum() > 100 and phase[-1] == 2
    assert np.abs(record.v[-1]).max() <= Safety().rest_speed
    extras = np.load(path)
    written, held = extras["tau_written"][1:], extras["tau_applied"][:-1]
    rows = np.isfinite(written[:, 0])
    assert np.abs(written[rows] - held[rows]).max() <= STEP + 1e-12


def test_the_backend_refuses_what_is_not_a_loopback_robot():
    with pytest.raises(InvalidParameterError, match="expected a loopback address"):
        LoopbackBackend(1337, host="192.0.2.1")
    with pytest.raises(InvalidParameterError, match="port = 0"):
        LoopbackBackend(0)
    silent = LoopbackBackend(9, connect_timeout=0.2)  # the discard port: nothing answers
    with pytest.raises(BackendError, match="no robot answers at 127.0.0.1:9") as caught:
        silent.connect(1000.0)
    assert caught.value.reason == "not_connected"
    with pytest.raises(BackendError, match="not connected; expected connect"):
        silent.read()
