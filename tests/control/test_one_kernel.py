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
