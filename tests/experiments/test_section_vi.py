"""Section VI in simulation: speed regulation, pushes, PVFC vs DCCL, and the torque outage."""

from __future__ import annotations

import numpy as np
import pytest

from pvfc.experiments import section_vi as section6
from pvfc.experiments.section_vi import PUSHES, SPEEDS
from pvfc.robots import scara


@pytest.fixture(scope="module")
def exact_speeds():
    return section6.contour_speed(plant="exact", progress=False)


@pytest.fixture(scope="module")
def arm_speeds():
    return section6.contour_speed(plant="arm", progress=False)


@pytest.mark.parametrize("speed", SPEEDS)
def test_regulated_pvfc_settles_at_the_commanded_speed_without_unmodelled_friction(exact_speeds, speed):
    """Eq. (46) with the sign derived from it: q̄̇ → ω_d V̄, so the contouring speed → ω_d."""
    m = exact_speeds.metrics
    assert m[f"pvfc_w{speed:g}_mean_speed"] == pytest.approx(speed, rel=0.02)
    assert m[f"pvfc_w{speed:g}_max_contour_error"] < 1e-3
    # the baseline is sound on the exact model too
    assert m[f"dccl_w{speed:g}_mean_speed"] == pytest.approx(speed, rel=1e-3)
    assert m[f"dccl_w{speed:g}_max_contour_error"] < 1e-3


def test_regulated_pvfc_converges_to_the_speed_from_off_it():
    """From the field at speed 1 (flywheel on V̄), regulation at ω_d = 2 brings ω to 2: not just held there."""
    model = scara()
    controller = section6.pvfc_controller(model, 2.0, "exact")
    result = section6.run(
        controller,
        section6.make_plant(model, "exact"),
        duration=12.0,
        flywheel_velocity=controller.flywheel_velocity_on_field(np.array(section6.START)),
        progress=False,
    )
    early, late = result.contouring_speed[result.t < 0.5], result.contouring_speed[result.t > 10.0]
    assert early.mean() < 1.3
    assert late.mean() == pytest.approx(2.0, rel=0.02)


def test_with_plant_friction_the_shortfall_is_reported(arm_speeds, exact_speeds):
    """Under-compensated friction (70 % of Coulomb) holds PVFC below ω_d; the table says by how much."""
    m = arm_speeds.metrics
    for speed in SPEEDS:
        reached = m[f"pvfc_w{speed:g}_mean_speed"]
        assert 0.0 < reached < speed  # energy leaks faster than δ restores it
        assert (
            m[f"pvfc_w{speed:g}_rms_contour_error"]
            > exact_speeds.metrics[f"pvfc_w{speed:g}_rms_contour_error"]
        )
        assert f"{reached:8.3f}" in arm_speeds.text["table.txt"]
    # the paper's stiction: at 1 rad/s the speed reached is well below the command
    assert m["pvfc_w1_mean_speed"] < 0.7
    # PVFC's contour error shrinks as the speed rises (Figs. 11–13)
    errors = [m[f"pvfc_w{speed:g}_rms_contour_error"] for speed in SPEEDS]
    assert errors[0] > errors[1] > errors[2]


def test_without_regulation_the_speed_is_set_by_the_energy_and_pushes_raise_it():
    """Frictionless plant: between pushes ω stays at |β| (q̇ → βV, speed 1 on the circle); each push raises it."""
    output = section6.contour_push(plant="exact", progress=False)
    result, m = output.result, output.metrics
    settled = np.zeros(result.t.size, dtype=bool)
    for start, end in (
        (1.0, PUSHES[0][0]),
        (PUSHES[0][0] + 1.5, PUSHES[1][0]),
        (PUSHES[1][0] + 1.5, result.t[-1]),
    ):
        settled |= (result.t > start) & (result.t < end)
    assert np.abs(result.contouring_speed[settled] / result.beta[settled] - 1.0).max() < 0.02
    assert m["speed_after_push1"] > 1.2 * m["speed_before_push1"]
    assert m["speed_after_push2"] > 1.2 * m["speed_before_push2"]
    assert m["speed_before_push2"] == pytest.approx(m["speed_after_push1"], rel=0.05)  # held: no friction
    assert result.external_work[-1] > 0.0  # the pushes did positive work


def test_pushes_raise_the_speed_on_the_arm_with_friction():
    output = section6.contour_push(progress=False)
    m = output.metrics
    assert m["speed_before_push1"] < 0.1  # a small flywheel start: stiction holds the arm nearly still
    assert m["speed_after_push1"] > 3 * m["speed_before_push1"]
    assert m["speed_after_push2"] > 1.5 * m["speed_before_push2"]
    assert m["speed_after_push2"] > m["speed_after_push1"]
    assert m["friction_work"] < 0.0


@pytest.fixture(scope="module")
def outage_run():
    return section6.outage(progress=False)


def test_outage_dccl_leaves_the_contour_to_catch_up_while_pvfc_closes_in(outage_run):
    """Figs. 14–15 as numbers: deviation at restore vs the largest one in the second after."""
    m = outage_run.metrics
    for name in ("pvfc", "dccl"):
        assert m[f"{name}_deviation_at_restore"] > 0.0
    assert m["dccl_max_deviation_recovery"] > 1.5 * m["dccl_deviation_at_restore"]
    assert m["pvfc_max_deviation_recovery"] <= m["pvfc_deviation_at_restore"] * (1.0 + 1e-6)
    assert "DCCL moved further from the contour" in "\n".join(outage_run.summary)


def test_outage_arm_slows_markedly_while_unpowered(outage_run):
    """The plant friction is a direct-drive arm's: with the torques off the arm nearly stops."""
    pvfc_run, extras = outage_run.result, outage_run.extras
    for name, t, speed in (
        ("pvfc", pvfc_run.t, pvfc_run.contouring_speed),
        ("dccl", extras["dccl_t"], extras["dccl_contouring_speed"]),
    ):
        late_in_outage = (t > 6.8) & (t < 7.0)
        assert speed[late_in_outage].max() < 0.2 * outage_run.metrics[f"{name}_speed_at_cut"], name
