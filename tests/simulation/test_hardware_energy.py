"""What each hardware effect did to the energy: the plant line of the report, split by effect.

The report's ``plant_clipping`` is Σ τ_appliedᵀΔq − Σ τ_paidᵀΔq_m, the simulator's control work
less the controller's ledger; the effects come from the plant's own sums. Each test sets up a run
whose plant line one effect alone makes (or none does), so the split must match it: the
remainder ``effect_payment`` is defined as the difference, and would absorb any error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import load_robot

import pvfc
import pvfc.jit as jit_module
from pvfc.fields import JointCircleField
from pvfc.simulation import Actuation, HardwarePlant, PinocchioPlant, Sensing, format_energy_report, simulate
from pvfc.simulation.energy_report import EFFECT_LINES
from pvfc.simulation.hardware import EFFECTS

COUNTS = 2**12
RIPPLE, PERIODS = 0.3, 32
TORQUE_STEP = 0.05
# rounding in the ledger's and the plant's sums over these 3000 samples: found ≤ 3e-15 J, and each
# effect alone within 2e-12 of the plant line (a 5 J run)
SPLIT_RTOL, ROUNDING = 1e-10, 1e-13


def circle_run(sensing=None, actuation=None, *, torque_limit=None, substeps=1, **options):
    """PVFC on the joint-space circle for 3 s at 1 kHz, every sample recorded; (result, report)."""
    robot = load_robot("scara")
    plant = HardwarePlant.around(
        PinocchioPlant(robot, torque_limit=torque_limit), sensing or Sensing(), actuation or Actuation()
    )
    controller = pvfc.PVFC(robot, JointCircleField(normal_gain=3.0), energy=5.0, gamma=1.0, **options)
    result = simulate(
        controller,
        [1.0, 0.0],
        [0.0, 0.0],
        3.0,
        flywheel_velocity=2.5,
        mode="sampled",
        plant=plant,
        progress=False,
        output_rate=1000.0,
        plant_substeps=substeps,
    )
    return result, result.meta["energy_report"]


def others_are_zero(report, *on):
    return all(report[f"effect_{name}"] == 0.0 for name in EFFECTS if name not in on)


ALONE = {
    "encoder": (Sensing(counts_per_revolution=COUNTS), Actuation()),
    "position_noise": (Sensing(position_noise=1e-4, seed=1), Actuation()),
    "delay": (Sensing(), Actuation(delay_samples=1)),
    "lag": (Sensing(), Actuation(lag=2e-3)),
    "ripple": (Sensing(), Actuation(ripple=RIPPLE, ripple_periods=PERIODS)),
    "torque_quantization": (Sensing(), Actuation(torque_step=TORQUE_STEP)),
}


@pytest.mark.parametrize("effect", list(ALONE))
def test_an_effect_alone_makes_the_whole_plant_line(effect):
    result, report = circle_run(*ALONE[effect])
    assert abs(report["plant_clipping"]) > 1e-4  # the effect did something the ledger cannot see
    assert report[f"effect_{effect}"] == pytest.approx(report["plant_clipping"], rel=SPLIT_RTOL)
    assert abs(report["effect_payment"]) < ROUNDING
    assert others_are_zero(report, effect)


def test_the_split_holds_over_substeps():
    """Lag and ripple change the torque within a sample: each substep's stage is its own term."""
    result, report = circle_run(
        actuation=Actuation(lag=2e-3, ripple=RIPPLE, ripple_periods=PERIODS), substeps=4
    )
    assert abs(report["effect_lag"]) > 1e-4 and abs(report["effect_ripple"]) > 1e-4
    assert report["effect_lag"] + report["effect_ripple"] == pytest.approx(
        report["plant_clipping"], rel=SPLIT_RTOL
    )
    assert abs(report["effect_payment"]) < ROUNDING


def work_against(torque, q):
    """Σ_k τ_kᵀ(q_{k+1} − q_k) over the recorded samples (the last one's torque is never applied)."""
    return float(np.sum(torque[:-1] * np.diff(q, axis=0)))


def test_the_effects_recomputed_from_the_recorded_run():
    """Each effect's energy from the run's own record (q and the commanded τ at every sample), and the ledger's line with it."""
    resolution = 2 * math.pi / COUNTS  # scara's joints are revolute
    for effect, expected in {
        "ripple": lambda q, tau: work_against(RIPPLE * np.sin(PERIODS * q), q),
        "encoder": lambda q, tau: -work_against(tau, np.round(q / resolution) * resolution - q),
        "delay": lambda q, tau: work_against(np.vstack([np.zeros(2), tau[:-1]]) - tau, q),
        "torque_quantization": lambda q, tau: work_against(
            np.round(tau / TORQUE_STEP) * TORQUE_STEP - tau, q
        ),
    }.items():
        result, report = circle_run(*ALONE[effect])
        value = expected(result.q, result.tau)
        assert abs(value) > 1e-4
        assert report[f"effect_{effect}"] == pytest.approx(value, rel=1e-9), effect
        # and the ledger side: actuators' work on the true motion less what the flywheel paid
        assert report["plant_clipping"] == pytest.approx(value, rel=1e-9), effect


@pytest.mark.parametrize(("delay", "lag"), [(1, 0.0), (3, 0.0), (0, 2e-3), (1, 5e-4)])
def test_a_delay_and_lag_aware_payment_cancels_their_work(delay, lag):
    """The effects still put the same kind of energy in; the flywheel now pays it: the remainder cancels it."""
    _, plain = circle_run(actuation=Actuation(delay_samples=delay, lag=lag))
    _, aware = circle_run(
        actuation=Actuation(delay_samples=delay, lag=lag), actuation_delay=delay, actuation_lag=lag
    )
    made = aware["effect_delay"] + aware["effect_lag"]
    assert abs(made) > 1e-4
    assert made == pytest.approx(plain["effect_delay"] + plain["effect_lag"], rel=0.2)  # near the same run
    assert aware["effect_payment"] == pytest.approx(-made, rel=1e-9)
    assert abs(aware["plant_clipping"]) < ROUNDING
    assert abs(plain["effect_payment"]) < ROUNDING


def test_the_velocity_estimate_and_its_noise_make_no_unaccounted_energy():
    """They change the torque the controller computes, and it pays for that torque."""
    exact, _ = circle_run()
    result, report = circle_run(Sensing(velocity_cutoff=50.0, velocity_noise=1e-2, seed=2))
    assert np.abs(result.q - exact.q).max() > 1e-3  # the run did change
    assert abs(report["plant_clipping"]) < ROUNDING
    assert others_are_zero(report)


def test_the_plants_own_clipping_is_in_the_payment_remainder():
    result, report = circle_run(torque_limit=(1.0, 0.3))
    assert report["plant_clipping"] < -1e-2
    assert others_are_zero(report)
    assert report["effect_payment"] == report["plant_clipping"]


def test_every_effect_on_each_has_its_share_and_the_summary_shows_them():
    sensing = Sensing(
        counts_per_revolution=2**16, velocity_cutoff=100.0, position_noise=1e-5, velocity_noise=1e-3, seed=3
    )
    actuation = Actuation(delay_samples=1, lag=0.002, torque_step=0.01, ripple=0.05)
    result, report = circle_run(sensing, actuation, torque_limit=(1.0, 0.3))
    shares = [report[f"effect_{name}"] for name in EFFECTS]
    assert all(share != 0.0 for share in shares) and abs(report["effect_payment"]) > 1e-3  # the clipping
    assert sum(shares) + report["effect_payment"] == pytest.approx(report["plant_clipping"], abs=1e-15)
    lines = format_energy_report(report, "energy-consistent")
    assert (
        lines[0] == "  energy report (energy-consistent flywheel update) [J]:"
        and "tank_created" not in report
    )
    assert "created by the coupling law (16)" in lines[1]
    plant = next(i for i, line in enumerate(lines) if "plant actuators" in line)
    assert "of which:" in lines[plant + 1]
    split = lines[plant + 1 : plant + 1 + len(EFFECT_LINES)]
    assert [name in line for name, line in zip(EFFECT_LINES.values(), split, strict=True)] == [True] * 7


def test_a_plant_without_effects_reports_no_split():
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, JointCircleField(normal_gain=3.0), energy=5.0, gamma=1.0)
    result = simulate(
        controller, [1.0, 0.0], [0.0, 0.0], 0.5, flywheel_velocity=2.5, mode="sampled", progress=False
    )
    report = result.meta["energy_report"]
    assert PinocchioPlant(robot).effect_work() == {}
    assert not [key for key in report if key.startswith("effect_")]
    assert not [line for line in format_energy_report(report, "energy-consistent") if "of which" in line]


def test_the_noise_drawn_in_blocks_is_the_per_sample_stream():
    """σ·z read from a block of standard normals is normal(0, σ) called sample after sample, past a block's end."""
    robot = load_robot("scara")
    plant = HardwarePlant.around(
        PinocchioPlant(robot), Sensing(position_noise=1e-3, velocity_noise=0.1, seed=7)
    )
    generator = np.random.default_rng(7)
    q, v = np.array([0.5, -0.25]), np.array([1.0, 2.0])
    for _ in range(2500):  # more than two blocks
        q_m, v_m = plant.measure(q, v, 1e-3)
        np.testing.assert_array_equal(q_m, q + generator.normal(0.0, 1e-3, size=2))
        np.testing.assert_array_equal(v_m, v + generator.normal(0.0, 0.1, size=2))


def test_the_compiled_kernels_equal_the_interpreted_ones(monkeypatch):
    pytest.importorskip("numba")
    sensing = Sensing(
        counts_per_revolution=2**16, velocity_cutoff=100.0, position_noise=1e-5, velocity_noise=1e-3, seed=3
    )
    actuation = Actuation(delay_samples=2, lag=0.002, torque_step=0.01, ripple=0.05)

    def run():
        result, report = circle_run(sensing, actuation, substeps=2)
        return result.q, [report[f"effect_{name}"] for name in EFFECTS]

    compiled = run()
    monkeypatch.setenv("PVFC_JIT", "0")
    monkeypatch.setattr(jit_module, "_COMPILED", {})
    interpreted = run()
    np.testing.assert_array_equal(interpreted[0], compiled[0])  # the same arithmetic: the same bits
    np.testing.assert_allclose(interpreted[1], compiled[1], rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("duration", [3.0, 12.0])
def test_what_the_controller_cannot_pay_for_is_bounded(duration):
    """Ripple, torque quantization and the encoder: the bounds docs/hardware.md derives, at any run length.

    - ripple A sin(p q) is the gradient of a bounded potential: |W| ≤ Σ_j 2A/p, however long the run
      (up to the hold's second-order terms, which average out);
    - torque quantization errs by at most half a step: |W| ≤ (step/2) Σ_k ‖Δq_k‖₁;
    - the encoder errs by at most half a count, and summing by parts,
      |W| ≤ (res/2)(‖τ_0‖₁ + ‖τ_{N−1}‖₁ + Σ_k ‖τ_k − τ_{k−1}‖₁).
    """
    robot = load_robot("scara")

    def run(sensing, actuation):
        plant = HardwarePlant.around(PinocchioPlant(robot), sensing, actuation)
        controller = pvfc.PVFC(robot, JointCircleField(normal_gain=3.0), energy=5.0, gamma=1.0)
        result = simulate(
            controller,
            [1.0, 0.0],
            [0.0, 0.0],
            duration,
            flywheel_velocity=2.5,
            mode="sampled",
            plant=plant,
            progress=False,
            output_rate=1000.0,
        )
        return result, result.meta["energy_report"]

    _, report = run(Sensing(), Actuation(ripple=RIPPLE, ripple_periods=PERIODS))
    assert 0.0 < abs(report["effect_ripple"]) <= robot.nv * 2.0 * RIPPLE / PERIODS
    result, report = run(Sensing(), Actuation(torque_step=TORQUE_STEP))
    path = np.abs(np.diff(result.q, axis=0)).sum()
    assert 0.0 < abs(report["effect_torque_quantization"]) <= 0.5 * TORQUE_STEP * path
    result, report = run(Sensing(counts_per_revolution=COUNTS), Actuation())
    applied = result.tau[:-1]  # the last row is the final sample's torque, never held
    variation = np.abs(applied[0]).sum() + np.abs(applied[-1]).sum() + np.abs(np.diff(applied, axis=0)).sum()
    assert 0.0 < abs(report["effect_encoder"]) <= 0.5 * (2.0 * math.pi / COUNTS) * variation
