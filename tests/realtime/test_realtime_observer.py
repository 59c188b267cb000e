"""The passivity observer sees, on measured signals, the energy one sample of delay makes: HardwarePlant's true-state figure.

Section VI's arm (friction, model mismatch, the URDF's torque limits) at ω_d = 3 rad/s for 12 s,
with one sample between a command and its application. The simulator's HardwarePlant gives the
energy the actuators put in beyond the ledger from the true states (docs/hardware.md: +0.55 J);
the real-time run has the delay in the robot's link (SimulatedRobot's, another implementation),
and its observer has only what the robot reports: the torque applied over each cycle and the
measured positions.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import load_robot

from pvfc.experiments.section_vi import SECTION_VI, START, ContourRig, make_plant, pvfc_controller
from pvfc.realtime import PassivityObserver, Safety, SimulatedBackend, run
from pvfc.simulation import Actuation

SPEED = 3.0  # ω_d [rad/s]
TARGET = 0.10  # the target: within 10 % of the true-state figure
BUDGET = 0.05  # [J], for the passivity controller


@pytest.fixture(scope="module")
def true_figure() -> float:
    """The HardwarePlant run's plant line: Σ τ_appliedᵀΔq − Σ τ_paidᵀΔq_m on the true states [J]."""
    setting = replace(SECTION_VI, actuation=Actuation(delay_samples=1))
    result = ContourRig(load_robot("scara"), "arm", "sampled", setting.duration, setting).regulated_run(
        "pvfc", SPEED
    )
    report = result.meta["energy_report"]
    assert report["plant_clipping"] == pytest.approx(report["effect_delay"], rel=1e-9)  # the delay's alone
    return float(report["plant_clipping"])


def delayed_run(**options):
    model = load_robot("scara")
    controller = pvfc_controller(model, SPEED, "arm", SECTION_VI)
    flywheel = SPEED * controller.flywheel_velocity_on_field(np.array(START))
    backend = SimulatedBackend(make_plant(model, "arm", SECTION_VI), START, [0.0, 0.0], delay_cycles=1)
    return run(controller, backend, duration=SECTION_VI.duration, state=flywheel, **options)


def excess_at_stop(done) -> float:
    """The observer's E_obs − E_expected when the run's 12 s ended (the ramp-down adds its own)."""
    k = done.stop.cycle
    return float(done.extras["observed_energy"][k] - done.extras["expected_energy"][k])


def test_the_documented_figure(true_figure):
    assert true_figure == pytest.approx(0.55, abs=0.01)


@pytest.fixture(scope="module")
def observed():
    return delayed_run()


def test_the_observer_sees_one_sample_of_delay(true_figure, observed):
    """Within 10 % (found: −0.25 %: the rate limit's first cycles change the run a little, not the observer)."""
    assert observed.completed
    assert excess_at_stop(observed) == pytest.approx(true_figure, rel=TARGET)
    assert excess_at_stop(observed) == pytest.approx(true_figure, rel=0.01)


def test_both_forms_recomputed_from_the_record(true_figure, observed):
    """Σ τᵀΔq and Hannaford–Ryu's Σ τᵀq̇ΔT from the saved arrays alone: the first is the observer's own sum."""
    extras, result = observed.extras, observed.result
    k = observed.stop.cycle
    applied, paid = extras["tau_applied"][:k], extras["tau_paid"][:k]
    dq = np.diff(result.q[: k + 1], axis=0)
    v = result.v[: k + 1]
    position = float(np.sum((applied - paid) * dq))
    velocity = float(np.sum((applied - paid) * 0.5 * (v[:-1] + v[1:]) / SECTION_VI.control_rate))
    assert position == pytest.approx(excess_at_stop(observed), rel=1e-9)
    assert velocity == pytest.approx(true_figure, rel=TARGET)


def test_without_the_rate_limit_the_two_runs_are_one_and_the_figures_agree_to_rounding(true_figure):
    """Both runs then hold the same torques over the same motion: the observer's sum is the plant's, term by term."""
    done = delayed_run(safety=Safety(torque_rate=None))
    assert done.summary["rate_limited_cycles"] == 0
    assert excess_at_stop(done) == pytest.approx(true_figure, rel=1e-9)


def test_the_passivity_controller_dissipates_the_excess(observed):
    done = delayed_run(observer=PassivityObserver(act=True, budget=BUDGET))
    extras = done.extras
    excess = extras["observed_energy"] - extras["expected_energy"]
    assert excess_at_stop(observed) > 10 * BUDGET  # what it would have been
    assert excess[: done.stop.cycle + 1].max() <= BUDGET + 0.005  # held at the budget, a sample late at most
    assert np.nanmax(extras["passivity_damping"]) > 0.0
    # the contour is still followed: the damping takes energy, not the path
    running = (extras["phase"] == 0) & (done.result.t > 6.0)
    assert np.abs(done.result.contour_error[running]).max() < 0.05
