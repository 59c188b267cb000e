"""By construction: the scalar law, its inspection, the batch and the flywheel's payment run the same code.

With the JIT off, the law's one row kernel (``pvfc.control.law._LAW_ROW``) is replaced by a marked
variant (the true rows, doubled, and each call counted): ``torque()``, ``split_torque()``,
``terms()``, ``augmented()``, ``torque_batch()``, the fixed-rate flywheel's step and the batch of
flywheels all change together, because each of them calls it and none has a copy of the law.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot

import pvfc
import pvfc.control.law as law_module
import pvfc.jit as jit_module
from pvfc.control.batch import torque_batch
from pvfc.control.fixed_rate_batch import FixedRateFlywheels
from pvfc.fields import TwoTaskField


@pytest.fixture
def interpreted(monkeypatch):
    monkeypatch.setenv("PVFC_JIT", "0")
    monkeypatch.setattr(jit_module, "_COMPILED", {})
    return monkeypatch


def controller(**options):
    return pvfc.PVFC(
        load_robot("scara"), TwoTaskField(), energy=40.0, gamma=0.7, flywheel_inertia=2.0, **options
    )


STATES = (np.array([[0.3, 0.9], [1.1, -0.4]]), np.array([[0.2, -0.5], [0.7, 0.1]]), np.array([1.5, -0.8]))


def everything(make):
    """What every path of the law gives at STATES, from fresh controllers (their kernels resolved now)."""
    Q, V, F = STATES
    c = make()
    out = {
        "torque": np.array([c.torque(q, v, f, 0.5) for q, v, f in zip(Q, V, F, strict=True)]),
        "split": np.array([c.split_torque(q, v, f, 0.5).coupling for q, v, f in zip(Q, V, F, strict=True)]),
        "terms": np.array([c.terms(q, v, f, 0.5).feedback for q, v, f in zip(Q, V, F, strict=True)]),
        "augmented": np.array([c.augmented(q, v, f, 0.5).P_bar for q, v, f in zip(Q, V, F, strict=True)]),
        "batch": torque_batch(c.law, Q, V, F, 0.5),
    }
    scalar = make(flywheel_velocity=F[0])
    out["step"] = scalar.step(Q[0], V[0], 1e-3, 0.5)
    flywheels = FixedRateFlywheels(make().law, F.copy())
    out["batch step"] = flywheels.step(Q, V, 1e-3, 0.5)
    return out


@pytest.mark.parametrize("options", [{}, {"speed_gain": 0.4, "gravity_compensation": True}])
def test_every_path_of_the_law_follows_its_one_row_kernel(interpreted, options):
    make = lambda **extra: controller(**options, **extra)  # noqa: E731
    before = everything(make)
    original = law_module._LAW_ROW
    calls = []

    def marked(*args):
        field_energy = original(*args)
        args[-1][:] *= 2.0  # every row the kernel writes, doubled (exact in floating point)
        calls.append(1)
        return field_energy

    interpreted.setattr(law_module, "_LAW_ROW", marked)
    interpreted.setattr(law_module, "_law_row", marked)
    after = everything(make)
    for name in ("torque", "split", "terms", "augmented", "batch", "step", "batch step"):
        np.testing.assert_array_equal(after[name], 2.0 * before[name], err_msg=name)
    # 2 states × 4 scalar calls, 2 batch rows, 1 step, 2 batch-flywheel rows
    assert len(calls) == 8 + 2 + 1 + 2


def test_the_scalar_and_the_batch_flywheel_follow_the_one_payment_rule(interpreted):
    """The payment's row functions (pvfc.control.fixed_rate.PAYMENT_ROWS), marked: both flywheels follow."""
    import pvfc.control.fixed_rate as fixed_rate

    Q, V, F = STATES

    def run():
        scalar = [controller(flywheel_velocity=f) for f in F]
        flywheels = FixedRateFlywheels(controller().law, F.copy())
        taus = []
        for k in range(3):
            taus.append(
                (
                    np.array([c.step(q + 0.01 * k, v, 1e-3) for c, q, v in zip(scalar, Q, V, strict=True)]),
                    flywheels.step(Q + 0.01 * k, V, 1e-3).copy(),
                )
            )
        return taus, np.array([c.flywheel_velocity for c in scalar]), flywheels.velocity

    taus, scalar_velocity, batch_velocity = run()
    calls = {"settle": 0, "affordable": 0}
    settle, affordable = (
        fixed_rate.PAYMENT_ROWS["_settle_kernel"],
        fixed_rate.PAYMENT_ROWS["_affordable_kernel"],
    )

    def marked_settle(q, q_held, torques, friction, account):
        settle(q, q_held, torques, friction, account)
        account[fixed_rate.VELOCITY_SLOT] += 1.0  # the mark: every settled flywheel gains 1 rad/s
        calls["settle"] += 1

    def marked_affordable(torques, dt, account):
        calls["affordable"] += 1
        return 0.5 * affordable(torques, dt, account)  # the mark: half of what it affords

    patched = dict(
        fixed_rate.PAYMENT_ROWS, _settle_kernel=marked_settle, _affordable_kernel=marked_affordable
    )
    interpreted.setattr(fixed_rate, "PAYMENT_ROWS", patched)
    for name, function in patched.items():
        interpreted.setattr(fixed_rate, name, function)
    marked_taus, marked_scalar, marked_batch = run()
    # the scalar flywheels and the batch agree with each other under the mark, and both changed
    for (scalar_tau, batch_tau), (before, _) in zip(marked_taus, taus, strict=True):
        np.testing.assert_allclose(scalar_tau, batch_tau, rtol=1e-9, atol=1e-12)
        assert not np.allclose(scalar_tau, before)
    np.testing.assert_allclose(marked_scalar, marked_batch, rtol=1e-9)
    assert not np.allclose(marked_scalar, scalar_velocity)
    np.testing.assert_allclose(scalar_velocity, batch_velocity, rtol=1e-9)
    # 2 runs × (2 settles, 3 prices), each once in the scalar flywheels and once in the batch
    assert calls == {"settle": 2 * 2 * 2, "affordable": 2 * 3 * 2}
