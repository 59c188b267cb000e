"""The law's one row kernel against a plain transcription of the paper (``law_oracle.py``), compiled and interpreted.

At random states on every test robot and field kind, with every optional term: the torque, each
term of :meth:`PVFCLaw.terms`, the augmented quantities, the zero power of the coupling (16) and
Lemma 1 (w̄ᵀV̄ = 0), and the batch of the same states.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot
from field_cases import FIELD_CASES
from law_oracle import oracle

import pvfc
import pvfc.jit as jit_module
from pvfc.control.batch import split_torque_batch, torque_batch
from pvfc.control.energy import field_energy

REL = 1e-11
CASES = sorted(FIELD_CASES)
OPTIONS = {
    "plain": dict(gravity_compensation=False),
    "gravity": dict(gravity_compensation=True),
    "regulation": dict(speed_gain=0.7, desired_speed=1.3, gravity_compensation=False),
    "friction": dict(friction_compensation=0.3, friction_smoothing=0.05, gravity_compensation=True),
    "coulomb": dict(friction_compensation=0.2, speed_gain=0.2),
}


@pytest.fixture(params=["compiled", "interpreted"])
def jit(request, monkeypatch):
    """Each test twice: with the kernels compiled by numba, and with PVFC_JIT=0 (the interpreter)."""
    if request.param == "interpreted":
        monkeypatch.setenv("PVFC_JIT", "0")
        monkeypatch.setattr(jit_module, "_COMPILED", {})
    return request.param


def states(case, option, rng, count=3):
    robot_name, make_field = FIELD_CASES[case]
    robot = load_robot(robot_name)
    field = make_field(robot.nv)
    t = float(rng.uniform(0, 5))
    Q = np.array([robot.random_configuration(rng) for _ in range(count)])
    V = rng.normal(size=(count, robot.nv))
    F = rng.normal(size=count)
    energy = 3.0 * max(field_energy(robot, field, q, t) for q in Q) + 1.0
    options = dict(OPTIONS[option])
    if "friction_compensation" in options:
        options["friction_compensation"] = np.full(robot.nv, options["friction_compensation"])
    controller = pvfc.PVFC(robot, field, energy=energy, gamma=0.7, flywheel_inertia=2.0, **options)
    return controller, Q, V, F, t


def close(actual, expected, scale):
    np.testing.assert_allclose(actual, expected, rtol=0, atol=REL * max(scale, 1.0))


@pytest.mark.parametrize("option", sorted(OPTIONS))
@pytest.mark.parametrize("case", CASES)
def test_the_law_kernel_computes_the_papers_equations(case, option, rng, jit):
    controller, Q, V, F, t = states(case, option, rng)
    law = controller.law
    for q, v, vF in zip(Q, V, F, strict=True):
        expected = oracle(law, q, v, vF, t)
        scale = float(np.abs(expected.total).max() + np.abs(expected.inverse_dynamics).max())
        close(controller.torque(q, v, vF, t), expected.total, scale)
        terms = controller.terms(q, v, vF, t)
        for name in ("inverse_dynamics", "feedback", "regulation", "friction", "gravity"):
            close(getattr(terms, name), getattr(expected, name), scale)
        parts = controller.split_torque(q, v, vF, t)
        close(parts.coupling, expected.coupling, scale)
        aug = controller.augmented(q, v, vF, t)
        for name in ("V_bar", "P_bar", "p_bar", "w_bar", "q_bar_dot", "M_bar"):
            reference = getattr(expected, name)
            close(getattr(aug, name), reference, float(np.abs(reference).max()))
        assert aug.field_energy == pytest.approx(expected.field_energy, rel=REL)


@pytest.mark.parametrize("option", sorted(OPTIONS))
@pytest.mark.parametrize("case", CASES)
def test_the_batch_computes_the_papers_equations(case, option, rng, jit):
    controller, Q, V, F, t = states(case, option, rng)
    law = controller.law
    expected = [oracle(law, q, v, vF, t) for q, v, vF in zip(Q, V, F, strict=True)]
    scale = max(float(np.abs(e.total).max() + np.abs(e.inverse_dynamics).max()) for e in expected)
    # the batch's C(q, q̇)V is RNEA's polarization: equal to rounding of a larger sum
    np.testing.assert_allclose(
        torque_batch(law, Q, V, F, t), [e.total for e in expected], rtol=0, atol=1e-9 * max(scale, 1.0)
    )
    coupling = split_torque_batch(law, Q, V, F, t).coupling
    np.testing.assert_allclose(coupling, [e.coupling for e in expected], rtol=0, atol=1e-9 * max(scale, 1.0))


@pytest.mark.parametrize("case", CASES)
def test_the_kernels_coupling_does_zero_power_and_keeps_lemma_1(case, rng, jit):
    """q̄̇ᵀτ̄_c = q̄̇ᵀτ̄_f = 0 (the terms of (16)) and w̄ᵀV̄ = 0 (Lemma 1, eq. 26), from the kernel's own rows."""
    controller, Q, V, F, t = states(case, "regulation", rng)
    for q, v, vF in zip(Q, V, F, strict=True):
        sample = controller.law.evaluate(q, v, vF, t)
        q_bar_dot = np.append(v, vF)
        for tau in (
            sample.coupling,
            controller.terms(q, v, vF, t).inverse_dynamics,
            controller.terms(q, v, vF, t).feedback,
        ):
            assert abs(q_bar_dot @ tau) <= 1e-11 * np.linalg.norm(q_bar_dot) * np.linalg.norm(tau)
        aug = controller.augmented(q, v, vF, t)
        assert abs(aug.w_bar @ aug.V_bar) <= 1e-11 * np.linalg.norm(aug.w_bar) * np.linalg.norm(aug.V_bar)
        assert 0.5 * aug.V_bar @ aug.M_bar @ aug.V_bar == pytest.approx(controller.energy, rel=1e-12)


def test_the_oracle_is_not_the_kernel():
    """The oracle builds on the robot's matrices and the field's value and rate, never on the law's kernel."""
    import law_oracle

    source = open(law_oracle.__file__, encoding="utf-8").read()
    for name in ("_law_row", "evaluate", "law_kernels", "value_and_rate", "terms(", "augmented("):
        assert name not in source.split('"""', 2)[2], name
