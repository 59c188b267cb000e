"""By construction: the single plant's step and the batch's step run one RK4, the plant's row kernels.

:meth:`PinocchioPlant.step` calls the RK4's three kernels for one state; :meth:`PinocchioPlant.step_rows`
(what :func:`simulate_batch` steps its runs with) loops them over the rows. With the JIT off, the
stage kernel replaced by a marked one (the true stage, then an extra torque of 0.5 N·m at every
joint, and each call counted) moves both, identically; with the accelerations the same bits, each
row of ``step_rows`` is ``step`` of that row, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot

import pvfc
import pvfc.jit as jit_module
from pvfc.control.batch import _pools
from pvfc.fields import TwoTaskField
from pvfc.simulation import JointFriction, PinocchioPlant, simulate, simulate_batch
from pvfc.simulation import plant as plant_module

#: a batch run against simulate's: the law's products with M and C (RNEA passes against crba and
#: the Coriolis matrix) and ABA's convention (abaInParallel's WORLD, pin.aba's LOCAL) differ in
#: the last bits; over a second of a two-task run that stays within a few ulps of the state
STATE_TOLERANCE = 1e-14
#: works and energies [J]: sums over a run of terms of up to ~20 J
WORK_TOLERANCE = 1e-13


@pytest.fixture
def interpreted(monkeypatch):
    """The RK4 kernels as plain Python (the JIT off), the compiled ones restored after the test."""
    monkeypatch.setenv("PVFC_JIT", "0")
    monkeypatch.setattr(jit_module, "_COMPILED", {})
    for name in ("_KERNELS", "_BEGIN", "_STAGE", "_END"):  # _compile_kernels rewrites all four
        monkeypatch.setattr(plant_module, name, getattr(plant_module, name))
    monkeypatch.setattr(plant_module, "_KERNELS", None)
    return monkeypatch


def local_aba(robot):
    """``step_rows``'s accelerations by ``pin.aba`` column by column: the single plant's bits."""
    model, data = robot.model, robot.model.createData()

    def accelerations(q_pin, v, tau, out):
        for r in range(q_pin.shape[1]):
            out[:, r] = pin.aba(model, data, q_pin[:, r].copy(), v[:, r].copy(), tau[:, r].copy())

    return accelerations


def in_parallel(robot):
    """``step_rows``'s accelerations as simulate_batch takes them: abaInParallel on the model's pool."""
    pool, _ = _pools(robot.model)
    return lambda q_pin, v, tau, out: pin.abaInParallel(1, pool, q_pin, v, tau, out)


def states(robot, rng, rows=4):
    n = robot.nv
    Q = np.array([robot.random_configuration(rng) for _ in range(rows)]) + 2 * np.pi * robot.continuous
    return Q, rng.normal(size=(rows, n)), rng.normal(size=(rows, n))


def one_by_one(plant, Q, V, U, dt, substeps):
    steps = [plant.step(q, v, u, dt, substeps) for q, v, u in zip(Q, V, U, strict=True)]
    return tuple(np.array([step[i] for step in steps]) for i in range(4))


@pytest.mark.parametrize("name", ["scara", "rrpc_arm", "panda"])
@pytest.mark.parametrize("substeps", [1, 3])
def test_each_row_of_step_rows_is_step_of_that_row_bit_for_bit(name, substeps, rng):
    """Revolute, prismatic and continuous joints, with friction: the same kernels give the same bits."""
    robot = load_robot(name)
    n = robot.nv
    plant = PinocchioPlant(robot, JointFriction([0.3] * n, [0.05] * n, smoothing=0.02))
    Q, V, U = states(robot, rng)
    rows = plant.step_rows(Q, V, U, 2e-3, substeps, local_aba(robot))
    single = one_by_one(plant, Q, V, U, 2e-3, substeps)
    for got, expected, what in zip(rows, single, ("q", "v", "friction work", "actuator work"), strict=True):
        np.testing.assert_array_equal(got, expected, err_msg=what)
    assert np.all(rows.friction_work < 0)


@pytest.mark.parametrize("name", ["scara", "panda"])
def test_with_aba_in_parallel_the_rows_differ_from_step_only_by_its_convention(name, rng):
    """abaInParallel is pin.aba in Pinocchio's WORLD convention: with those accelerations, the same bits."""
    robot = load_robot(name)
    plant = PinocchioPlant(robot, JointFriction([0.3] * robot.nv, [0.05] * robot.nv))
    Q, V, U = states(robot, rng)
    model, data = robot.model, robot.model.createData()

    def world_aba(q_pin, v, tau, out):
        for r in range(q_pin.shape[1]):
            out[:, r] = pin.aba(model, data, q_pin[:, r], v[:, r], tau[:, r], pin.Convention.WORLD)

    parallel = plant.step_rows(Q, V, U, 1e-3, 2, in_parallel(robot))
    for got, expected in zip(parallel, plant.step_rows(Q, V, U, 1e-3, 2, world_aba), strict=True):
        np.testing.assert_array_equal(got, expected)
    single = one_by_one(plant, Q, V, U, 1e-3, 2)
    np.testing.assert_allclose(parallel.q, single[0], rtol=0, atol=STATE_TOLERANCE)
    np.testing.assert_allclose(parallel.v, single[1], rtol=1e-12, atol=STATE_TOLERANCE)


def test_the_plant_and_the_batch_follow_the_one_stage_kernel(interpreted, rng):
    """The stage kernel marked (an extra 0.5 N·m at every joint, counted): step, step_rows and both loops follow."""
    robot = load_robot("scara")
    plant = PinocchioPlant(robot, JointFriction([0.2, 0.1], [0.05, 0.05]))
    Q, V, U = states(robot, rng, rows=3)
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1)

    def everything():
        step = one_by_one(plant, Q, V, U, 1e-3, 2)
        rows = plant.step_rows(Q, V, U, 1e-3, 2, local_aba(robot))
        (batch,) = simulate_batch(
            controller, Q[:1], V[:1], 0.02, flywheel_velocities=1.0, plant=plant, progress=False
        )
        single = simulate(
            controller, Q[0], V[0], 0.02, flywheel_velocity=1.0, plant=plant, mode="sampled", progress=False
        )
        return step, rows, batch, single

    before = everything()
    original, calls = plant_module._rk4_stage, []

    def marked(work, k, c, acceleration):
        original(work, k, c, acceleration)
        work[plant_module._TORQUE, : acceleration.shape[0]] += 0.5  # the mark: ABA is given 0.5 N·m more
        calls.append(k)

    interpreted.setattr(plant_module, "_rk4_stage", marked)
    interpreted.setattr(plant_module, "_KERNELS", None)  # the kernels found again, the marked stage among them
    step, rows, batch, single = everything()
    for got, expected in zip(rows, step, strict=True):  # the marked RK4, the same bits in both
        np.testing.assert_array_equal(got, expected)
    assert not np.allclose(step[1], before[0][1])  # and it is not the RK4 of before
    np.testing.assert_allclose(batch.q, single.q, rtol=0, atol=STATE_TOLERANCE)
    np.testing.assert_allclose(batch.v, single.v, rtol=0, atol=STATE_TOLERANCE)
    assert not np.allclose(batch.v, before[2].v) and not np.allclose(single.v, before[3].v)
    # 4 stages a RK4 step: 3 states × 2 steps each way, then 20 periods of the batch run and of the single
    assert len(calls) == 4 * (3 * 2 + 3 * 2 + 20 + 20)
    assert calls[:4] == [0, 1, 2, 3]


def test_step_rows_refuses_other_shapes_by_name():
    plant = PinocchioPlant(load_robot("scara"))
    accelerations = in_parallel(plant.robot)
    with pytest.raises(
        pvfc.DimensionError, match=r"step_rows: Q \(2, 3\), V \(2, 2\), U \(2, 2\); expected \(N, 2\)"
    ):
        plant.step_rows(np.zeros((2, 3)), np.zeros((2, 2)), np.zeros((2, 2)), 1e-3, 1, accelerations)
    with pytest.raises(pvfc.DimensionError, match=r"Q \(0, 2\).*N ≥ 1"):
        plant.step_rows(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), 1e-3, 1, accelerations)
    lists = plant.step_rows([[0, 1]], [[1, 0]], [[0, 1]], 1e-3, 1, accelerations)  # ints become floats
    floats = plant.step_rows(
        np.array([[0.0, 1.0]]), np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]]), 1e-3, 1, accelerations
    )
    np.testing.assert_array_equal(lists.q, floats.q)
