"""The runner against the in-process robot: it holds the circle, records what a user debugs with, and saves a simulation's kind of file."""

from __future__ import annotations

import math

import numpy as np
import pytest
from realtime_cases import FLYWHEEL, START, circle_pvfc, created_beyond_ledger, ledger_total, scara, simulated

import pvfc
from pvfc.control import DCCL
from pvfc.control.passive_ds import PassiveDS
from pvfc.errors import InvalidParameterError, NonFiniteError
from pvfc.fields import CircleTrajectory, JointCircleField
from pvfc.realtime import PassivityObserver, Safety, energy_report_of, run
from pvfc.realtime.record import saved_ledger
from pvfc.simulation import SimulationResult, format_energy_report, load_runs, simulate

RATE = 1000.0
ROUNDING = 1e-9  # [J]: sums over a few thousand samples of a 5 J run


@pytest.fixture(scope="module")
def circle_run(tmp_path_factory):
    """PVFC on the circle for 2 s at 1 kHz, in process, saved; (run, controller, backend, path)."""
    controller = circle_pvfc()
    backend = simulated()
    path = tmp_path_factory.mktemp("realtime") / "circle.npz"
    done = run(controller, backend, duration=2.0, rate=RATE, state=FLYWHEEL, out=path)
    return done, controller, backend, path


def test_pvfc_holds_the_circle_and_ramps_down_to_rest(circle_run):
    done, controller, backend, _ = circle_run
    result, phase = done.result, done.extras["phase"]
    assert done.completed and done.stop.at_rest
    running = phase == 0
    np.testing.assert_allclose(result.t[running], np.arange(running.sum()) / RATE, atol=1e-12)
    assert result.t[running][-1] == pytest.approx(2.0 - 1 / RATE)
    # on the contour: within 2 % of the unit circle over the last second of the run
    late = running & (result.t > 1.0)
    assert np.abs(result.contour_error[late]).max() < 0.02
    assert np.abs(result.contouring_speed[late]).min() > 0.5  # moving along it
    # then the stop: the controller's torque blended into the brake, and the robot at rest
    assert (phase == 1).sum() > 0.2 * RATE and phase[-1] == 2
    assert np.abs(result.v[-1]).max() <= Safety().rest_speed


def test_the_run_is_the_lock_step_simulation(circle_run):
    """Nothing lost, no guard acting: the robot's motion is simulate's sampled run, sample for sample."""
    done, _, _, _ = circle_run
    running = done.extras["phase"] == 0
    assert np.flatnonzero(done.extras["guard"][running]).tolist() == [
        0
    ]  # the first torque only: 1.86 N·m from 0
    free = run(circle_pvfc(), simulated(), duration=1.5, state=FLYWHEEL, safety=Safety(torque_rate=None))
    reference = simulate(
        circle_pvfc(),
        START,
        [0.0, 0.0],
        1.5,
        flywheel_velocity=FLYWHEEL,
        mode="sampled",
        control_rate=RATE,
        output_rate=RATE,
        progress=False,
    )
    np.testing.assert_allclose(free.result.q[:1501], reference.q, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(free.result.tau[:1500], reference.tau[:1500], rtol=0.0, atol=1e-12)


def test_the_record_has_what_a_user_debugs_with(circle_run):
    done, controller, _, _ = circle_run
    extras, summary = done.extras, done.summary
    written = np.isfinite(extras["tau_written"][:, 0])
    assert written.sum() == done.result.t.size - 1  # every sample but the final one
    assert np.all(extras["latency"][written] > 0.0) and np.all(np.isfinite(extras["latency"][written]))
    assert summary["latency_p50_us"] <= summary["latency_p99_us"] <= summary["latency_p999_us"]
    assert summary["lost_commands"] == 0 and summary["success_rate"] == 1.0
    assert extras["lost_commands"].sum() == 0 and extras["skipped_states"].sum() == 0
    # commanded vs applied: the robot reports the torque written, over the next cycle
    np.testing.assert_array_equal(extras["tau_applied"][:-1], extras["tau_written"][:-1])
    # the ledger at every sample ends as the controller's own
    final = controller.ledger
    np.testing.assert_allclose(
        extras["ledger"][-1],
        [final.coupling, final.regulation, final.friction_compensation, final.gravity_compensation],
    )


def test_the_observer_expects_what_the_ledger_paid(circle_run):
    """Two computations of one sum: the observer's Σ τ_paidᵀΔq, and the ledger's entries less the flywheel's gain."""
    done, controller, backend, _ = circle_run
    result = done.result
    flywheel_gain = 0.5 * controller.flywheel_inertia * (result.flywheel_velocity[-1] ** 2 - FLYWHEEL**2)
    assert done.summary["expected_energy"] == pytest.approx(
        ledger_total(controller) - flywheel_gain, abs=ROUNDING
    )
    # exact link, exact sensors: the loop made nothing beyond the ledger, as the true state says too
    assert abs(done.summary["observer_excess"]) < ROUNDING
    assert abs(created_beyond_ledger(backend, controller, 0.5 * FLYWHEEL**2)) < ROUNDING


def test_the_saved_record_reads_as_a_simulation(circle_run, tmp_path):
    done, controller, _, path = circle_run
    loaded = SimulationResult.load(path)
    np.testing.assert_array_equal(loaded.q, done.result.q)
    np.testing.assert_array_equal(loaded.flywheel_velocity, done.result.flywheel_velocity)
    assert "latency" in loaded.meta["extras"] and loaded.meta["stop"]["reason"] == "completed"
    runs = load_runs(path)
    assert list(runs) == ["realtime"]
    np.testing.assert_array_equal(runs["realtime"].tau, done.result.tau)
    # the energy report, from the file alone, as the run computed it
    report = energy_report_of(loaded)
    assert report == pytest.approx(done.result.meta["energy_report"], abs=1e-15)
    assert sum(report[key] for key in list(report)[:8]) == pytest.approx(
        report["kinetic_energy_change"], abs=ROUNDING
    )
    lines = format_energy_report(loaded.meta["energy_report"], loaded.meta["flywheel_update"])
    assert any("coupling law" in line for line in lines)


def test_a_tank_controllers_record_has_its_report_from_the_file_alone(tmp_path):
    """PassiveDS on the robot: its tank's ledger is saved, read back as a TankLedger, and reported in its words."""
    controller = PassiveDS(scara(), JointCircleField(normal_gain=3.0))
    path = tmp_path / "passive_ds.npz"
    done = run(controller, simulated(), duration=0.5, state=controller.initial_state, out=path)
    assert done.completed
    report = done.result.meta["energy_report"]
    # the tank paid for the robot's motion (it once paid for none: the runner's q refilled in place)
    assert controller.ledger.drawn > 1e-3 and controller.ledger.stored > 1e-3
    assert report["tank_dissipated"] == controller.ledger.dissipated
    assert report["tank_created"] == controller.ledger.created
    assert sum(report[key] for key in list(report)[:8]) == pytest.approx(
        report["kinetic_energy_change"], abs=ROUNDING
    )
    loaded = SimulationResult.load(path)
    assert energy_report_of(loaded) == pytest.approx(report, abs=1e-15)
    lines = format_energy_report(report, controller.tank_update)
    assert "tank update" in lines[0] and not [line for line in lines if "flywheel" in line]


def test_a_damaged_ledger_in_a_record_is_named():
    with pytest.raises(
        InvalidParameterError, match=r"meta\['ledger'\] has the entries \['coupling', 'spare'\]"
    ):
        saved_ledger({"coupling": 0.0, "spare": 1.0})


def test_the_plots_and_the_viewer_take_the_record(circle_run, tmp_path):
    from pvfc.viz import animate_run
    from pvfc.viz.plotting import run_figures

    _, _, _, path = circle_run
    loaded = SimulationResult.load(path)
    (figure,) = run_figures(loaded, tmp_path)
    assert figure.stat().st_size > 10_000
    with animate_run(scara(), loaded, frame="tool") as viewer:
        page = viewer.save_html(tmp_path / "run.html")
    assert "set_animation" in page.read_text()


def test_a_controller_without_a_ledger_runs_and_its_limited_torque_is_booked():
    """DCCL has nothing to pay a guard's change with: the record books the work as unpaid, and the observer sees it."""
    robot = scara()
    controller = DCCL(robot, CircleTrajectory(speed=1.0), contour=JointCircleField(normal_gain=3.0))
    done = run(controller, simulated(), duration=0.5, safety=Safety(torque_limit=(20.0, 5.0)))
    assert done.completed and "energy_report" not in done.result.meta
    assert done.summary["clipped_cycles"] > 10
    unpaid = done.summary["unpaid_work"]
    assert abs(unpaid) > 1e-3
    assert done.summary["observer_excess"] == pytest.approx(unpaid, rel=1e-9)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"duration": 0.0}, "duration = 0"),
        ({"duration": math.inf}, "duration = inf"),
        ({"duration": 1e-4}, "shorter than one control period"),
        ({"rate": -5.0}, "rate = -5"),
        ({"safety": "on"}, "expected a pvfc.realtime.Safety"),
        ({"observer": 1}, "expected a pvfc.realtime.PassivityObserver"),
    ],
)
def test_bad_arguments_are_refused_by_name(options, message):
    arguments = {"duration": 1.0, **options}
    with pytest.raises(InvalidParameterError, match=message):
        run(circle_pvfc(), simulated(), **arguments)


def test_a_robot_of_another_size_and_bad_settings_are_refused():
    with pytest.raises(InvalidParameterError, match="has 4 joints; the controller's robot 'scara' has 2"):
        run(circle_pvfc(), simulated(pvfc.robots.rrpc_arm(), start=[0.0, 0.0, 0.1, 0.0]), duration=0.1)
    with pytest.raises(InvalidParameterError, match="expected a pvfc.control.Controller"):
        run(object(), simulated(), duration=0.1)  # type: ignore[arg-type]
    with pytest.raises(
        InvalidParameterError, match=r"Safety.torque_limit = \(1.0, 2.0, 3.0\); expected 2 limits"
    ):
        run(circle_pvfc(), simulated(), duration=0.1, safety=Safety(torque_limit=(1.0, 2.0, 3.0)))
    with pytest.raises(InvalidParameterError, match="Safety.velocity_margin = 50 leaves no speed"):
        run(circle_pvfc(), simulated(), duration=0.1, safety=Safety(velocity_margin=50.0))
    with pytest.raises(NonFiniteError, match="torque_rate = nan"):
        Safety(torque_rate=math.nan)
    with pytest.raises(InvalidParameterError, match="PassivityObserver.form = 'force'"):
        PassivityObserver(form="force")


COMPILE_PROBE = """
import numpy as np
import pvfc, pvfc.jit
from pvfc.fields import JointCircleField
from pvfc.realtime import SimulatedBackend, run
from pvfc.simulation import PinocchioPlant

def signatures():
    return {getattr(k, "__qualname__", str(k)): len(getattr(d, "signatures", ())) for k, d in pvfc.jit._COMPILED.items()}

class Snapshot(SimulatedBackend):
    def connect(self, rate):
        self.at_connect = signatures()
        return super().connect(rate)

robot = pvfc.robots.scara()
controller = pvfc.PVFC(robot, JointCircleField(normal_gain=3.0), energy=5.0, gamma=1.0)
plant = PinocchioPlant(robot)
assert not pvfc.jit._COMPILED, "a kernel compiled before the run"
plant.step(np.array([1.0, 0.0]), np.zeros(2), np.zeros(2), 1e-3)  # the simulated robot's own kernels
backend = Snapshot(plant, [1.0, 0.0], np.zeros(2))
run(controller, backend, duration=0.05, state=2.5)
after = signatures()
late = sorted(name for name, count in after.items() if count > backend.at_connect.get(name, 0))
print("compiled", len(backend.at_connect), "late", late)
"""


def test_every_kernel_is_compiled_before_the_robot_is_connected():
    """The FCI runs from the start of torque control: a kernel compiled at the first measured
    state (a second each on a fresh install) loses commands (a fresh CI machine: success rate
    0.06). A fresh process runs PVFC and records, at connect, which kernels have loaded."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", COMPILE_PROBE], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    counts = done.stdout.split()
    assert counts[0] == "compiled" and int(counts[1]) > 0, done.stdout  # kernels there to load
    assert done.stdout.strip().endswith("late []"), done.stdout
