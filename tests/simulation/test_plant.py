"""PinocchioPlant's RK4 step against a textbook RK4 written with pin.aba and pin.integrate."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot

import pvfc
from pvfc.simulation import Actuation, HardwarePlant, JointFriction, PinocchioPlant
from pvfc.simulation import plant as plant_module


def textbook_rk4(robot, friction, q, v, tau, dt, substeps):
    """Classic RK4 in Pinocchio's configuration space: stages by pin.integrate, numpy arithmetic."""
    model, data = robot.model, robot.data

    def f(v_stage):
        return np.zeros(robot.nv) if friction is None else friction.torque(v_stage)

    h = dt / substeps
    q_pin, friction_work = robot.to_pinocchio(q), 0.0
    q_local = q.copy()
    for _ in range(substeps):
        k_v, k_a, powers = [], [], []
        stage_q, stage_v = q_pin, v
        for c, weight in ((0.0, 1.0), (0.5, 2.0), (0.5, 2.0), (1.0, 1.0)):
            if k_v:
                stage_q = pin.integrate(model, q_pin, c * h * k_v[-1])
                stage_v = v + c * h * k_a[-1]
            k_v.append(stage_v)
            k_a.append(pin.aba(model, data, stage_q, stage_v, tau + f(stage_v)))
            powers.append(weight * float(f(stage_v) @ stage_v))
        dq = h / 6.0 * (k_v[0] + 2 * k_v[1] + 2 * k_v[2] + k_v[3])
        q_pin = pin.integrate(model, q_pin, dq)
        q_local = q_local + dq
        v = v + h / 6.0 * (k_a[0] + 2 * k_a[1] + 2 * k_a[2] + k_a[3])
        friction_work += h / 6.0 * sum(powers)
    return q_local, q_pin, v, friction_work


@pytest.mark.parametrize("name", ["scara", "rrpc_arm", "panda"])
@pytest.mark.parametrize("substeps", [1, 3])
@pytest.mark.parametrize("with_friction", [False, True])
def test_the_step_is_textbook_rk4(name, substeps, with_friction):
    """Revolute, prismatic and continuous joints (cos/sin stages): the same step to rounding."""
    robot = load_robot(name)
    n = robot.nv
    friction = JointFriction([0.3] * n, [0.05] * n, smoothing=0.02) if with_friction else None
    plant = PinocchioPlant(robot, friction)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = robot.random_configuration(rng) + (2 * np.pi * robot.continuous)  # past a turn: local q unwrapped
        v, tau = rng.normal(size=n), rng.normal(size=n)
        q_next, v_next, friction_work, work = plant.step(q, v, tau, 2e-3, substeps)
        q_ref, q_pin_ref, v_ref, friction_ref = textbook_rk4(robot, friction, q, v, tau, 2e-3, substeps)
        np.testing.assert_allclose(q_next, q_ref, rtol=0, atol=1e-13)
        np.testing.assert_allclose(robot.to_pinocchio(q_next), q_pin_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v_next, v_ref, rtol=1e-12, atol=1e-12)
        assert friction_work == pytest.approx(friction_ref, rel=1e-12, abs=1e-15)
        assert (friction_work < 0) == with_friction
        assert work == pytest.approx(float(tau @ (q_next - q)), rel=1e-13, abs=1e-16)


def interpreted_rk4(monkeypatch):
    """The RK4 kernels as plain Python from the next step on, the compiled ones restored after the test."""
    import pvfc.jit as jit_module

    monkeypatch.setenv("PVFC_JIT", "0")
    monkeypatch.setattr(jit_module, "_COMPILED", {})
    for name in ("_KERNELS", "_BEGIN", "_STAGE", "_END"):  # _compile_kernels rewrites all four
        monkeypatch.setattr(plant_module, name, getattr(plant_module, name))
    monkeypatch.setattr(plant_module, "_KERNELS", None)


def test_the_compiled_and_interpreted_kernels_agree(monkeypatch):
    robot = load_robot("rrpc_arm")
    plant = PinocchioPlant(robot, JointFriction([0.2] * 4, [0.1] * 4))
    q, v, tau = (
        np.array([0.3, -0.4, 0.1, 4.0]),
        np.array([1.0, -2.0, 0.3, 5.0]),
        np.array([0.5, 0.1, -1.0, 0.2]),
    )
    compiled = plant.step(q, v, tau, 1e-3, 2)
    interpreted_rk4(monkeypatch)
    interpreted = plant.step(q, v, tau, 1e-3, 2)
    assert plant_module.rk4_kernels().stage is plant_module._rk4_stage  # it did run as Python
    np.testing.assert_allclose(compiled.q, interpreted.q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(compiled.v, interpreted.v, rtol=1e-14, atol=1e-14)
    assert compiled.friction_work == pytest.approx(interpreted.friction_work, rel=1e-13)
    assert compiled.actuator_work == pytest.approx(interpreted.actuator_work, rel=1e-13)


def test_a_step_leaves_its_inputs_alone_and_returns_fresh_arrays():
    """The loop records the returned q, q̇ as they are: they must not be the plant's work buffers."""
    robot = load_robot("scara")
    plant = PinocchioPlant(robot)
    q, v, tau = np.array([0.1, 0.2]), np.array([1.0, 0.0]), np.array([0.1, 0.1])
    first = plant.step(q, v, tau, 1e-3)
    kept = first.q.copy(), first.v.copy()
    plant.step(first.q, first.v, tau, 1e-3)
    np.testing.assert_array_equal(first.q, kept[0])
    np.testing.assert_array_equal(first.v, kept[1])
    np.testing.assert_array_equal(q, [0.1, 0.2])
    np.testing.assert_array_equal(v, [1.0, 0.0])


def test_a_step_takes_lists_and_refuses_wrong_sizes_by_name():
    """The stage kernels index q, q̇ and τ: their sizes are checked first, and ints become floats."""
    plant = PinocchioPlant(load_robot("scara"))
    from_lists = plant.step([0, 1], [1, 0], [0, 1], 1e-3)
    from_floats = plant.step(np.array([0.0, 1.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0]), 1e-3)
    np.testing.assert_array_equal(from_lists.q, from_floats.q)
    assert from_lists.q.dtype == np.float64
    with pytest.raises(pvfc.DimensionError, match=r"tau \(1,\); expected \(2,\) each for robot 'scara'"):
        plant.step(np.zeros(2), np.zeros(2), np.zeros(1), 1e-3)
    wrapped = HardwarePlant.around(plant, actuation=Actuation(ripple=0.1))
    with pytest.raises(pvfc.DimensionError, match=r"q \(3,\)"):
        wrapped.step(np.zeros(3), np.zeros(2), np.zeros(2), 1e-3)


def test_copies_pickles_and_threads_each_step_on_their_own_buffers():
    """A copied or unpickled plant steps as the original; two threads stepping one plant do not mix their stages."""
    import copy
    import pickle
    import sys
    import threading

    robot = load_robot("rrpc_arm")
    plant = PinocchioPlant(robot, JointFriction([0.2] * 4, [0.1] * 4))
    q, v, tau = np.full(4, 0.3), np.full(4, 0.5), np.full(4, 0.2)
    expected = plant.step(q, v, tau, 1e-2)
    for clone in (copy.copy(plant), copy.deepcopy(plant), pickle.loads(pickle.dumps(plant))):
        np.testing.assert_array_equal(clone.step(q, v, tau, 1e-2).v, expected.v)

    def run(start, out):
        state = (np.full(4, start), np.zeros(4))
        for _ in range(300):
            state = plant.step(*state, np.full(4, start), 1e-3)[:2]
        out.append(state[0])

    alone = [], []
    run(0.1, alone[0])
    run(-0.4, alone[1])
    together = [], []
    threads = [
        threading.Thread(target=run, args=(s, out)) for s, out in zip((0.1, -0.4), together, strict=True)
    ]
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads between almost any two calls
    try:
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    finally:
        sys.setswitchinterval(interval)
    for a, b in zip(alone, together, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
