"""The robot wrapper: Pinocchio's dynamics in local coordinates, checked against identities of eq. (4)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import PANDA_FINGERS, load_robot

import pvfc

FD_STEP = 1e-6
FD_RTOL = 1e-6


def dM_dq(robot, q):
    """∂M/∂q_t for every t by central differences, shape (n, n, n) with t last."""
    n = robot.nv
    out = np.empty((n, n, n))
    for t in range(n):
        e = np.zeros(n)
        e[t] = FD_STEP
        out[:, :, t] = (robot.mass_matrix(q + e) - robot.mass_matrix(q - e)) / (2 * FD_STEP)
    return out


def christoffel_matrix(robot, q, zeta):
    """C_rs(q, ζ) = ½ Σ_t [∂M_rs/∂q_t + ∂M_tr/∂q_s − ∂M_ts/∂q_r] ζ_t, eq. (4), from finite differences of M."""
    D = dM_dq(robot, q)  # D[r, s, t] = ∂M_rs/∂q_t
    term1 = np.einsum("rst,t->rs", D, zeta)
    term2 = np.einsum("trs,t->rs", D, zeta)
    term3 = np.einsum("tsr,t->rs", D, zeta)
    return 0.5 * (term1 + term2 - term3)


def test_mass_matrix_is_symmetric_positive_definite(robot, rng):
    for _ in range(5):
        M = robot.mass_matrix(robot.random_configuration(rng))
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-14 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0


def test_coriolis_matrix_is_the_christoffel_matrix(robot, rng):
    for _ in range(3):
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        C = robot.coriolis_matrix(q, v)
        scale = np.abs(C).max()
        np.testing.assert_allclose(C, christoffel_matrix(robot, q, v), rtol=0, atol=FD_RTOL * scale)


def test_mdot_minus_two_c_is_skew_symmetric(robot, rng):
    for _ in range(3):
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        M_dot = (robot.mass_matrix(q + FD_STEP * v) - robot.mass_matrix(q - FD_STEP * v)) / (2 * FD_STEP)
        N = M_dot - 2 * robot.coriolis_matrix(q, v)
        np.testing.assert_allclose(N, -N.T, rtol=0, atol=FD_RTOL * np.abs(M_dot).max())


def test_christoffel_product_is_symmetric_and_matches_the_matrix(robot, rng):
    q = robot.random_configuration(rng)
    a, b = rng.normal(size=(2, robot.nv))
    Cab = robot.christoffel_product(q, a, b)
    scale = np.abs(Cab).max()
    np.testing.assert_allclose(Cab, robot.christoffel_product(q, b, a), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(Cab, robot.coriolis_matrix(q, a) @ b, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(
        robot.coriolis_vector(q, a), robot.coriolis_matrix(q, a) @ a, rtol=1e-10, atol=1e-10 * scale
    )


def test_inverse_and_forward_dynamics_agree(robot, rng):
    q = robot.random_configuration(rng)
    v, a = rng.normal(size=(2, robot.nv))
    tau = robot.inverse_dynamics(q, v, a)
    np.testing.assert_allclose(robot.forward_dynamics(q, v, tau), a, rtol=1e-9, atol=1e-9)
    expected = robot.mass_matrix(q) @ a + robot.coriolis_matrix(q, v) @ v + robot.gravity(q)
    np.testing.assert_allclose(tau, expected, rtol=1e-9, atol=1e-9)
    assert robot.kinetic_energy(q, v) == pytest.approx(0.5 * v @ robot.mass_matrix(q) @ v, rel=1e-12)


def test_local_coordinates_round_trip_and_unwrap():
    robot = load_robot("rrpc_arm")
    q = np.array([0.3, -0.5, 0.1, 7.0])  # the continuous wrist beyond 2π
    q_pin = robot.to_pinocchio(q)
    assert q_pin.shape == (robot.model.nq,) == (5,)
    np.testing.assert_allclose(q_pin[3:], [np.cos(7.0), np.sin(7.0)])
    np.testing.assert_allclose(robot.to_local(q_pin, reference=q), q, atol=1e-14)
    assert robot.to_local(q_pin)[3] == pytest.approx(7.0 - 2 * np.pi)
    # pin.integrate on the manifold is q + v dt in the unwrapped coordinates
    v = np.array([0.2, 0.1, -0.3, 5.0])
    np.testing.assert_allclose(robot.integrate(q, v, 0.7), q + 0.7 * v, atol=1e-12)


@pytest.mark.parametrize("name", ["scara", "rrpc_arm", "panda"])
def test_batch_coordinates_are_the_single_state_ones_as_columns(name, rng):
    """Continuous joints only (SCARA), mixed (rrpc), none (Panda): one column per row of Q."""
    robot = load_robot(name)
    Q = np.array([robot.random_configuration(rng) + 4.0 * robot.continuous for _ in range(6)])
    Q_pin = robot.to_pinocchio_batch(Q)
    assert Q_pin.shape == (robot.model.nq, 6)
    assert Q_pin.flags.f_contiguous
    np.testing.assert_allclose(Q_pin, np.array([robot.to_pinocchio(q) for q in Q]).T, rtol=0, atol=1e-15)


def test_continuous_joints_match_the_same_robot_with_revolute_joints():
    """A continuous joint is an unwrapped angle: same M, C, g as an equivalent revolute joint."""
    text = pvfc.robots.urdf_path("scara").read_text()
    revolute = pvfc.Robot.from_urdf(
        text.replace('type="continuous"', 'type="revolute"')
        .replace('<limit effort="200"', '<limit lower="-100" upper="100" effort="200"')
        .replace('<limit effort="50"', '<limit lower="-100" upper="100" effort="50"')
    )
    scara = load_robot("scara")
    assert scara.continuous.all() and not revolute.continuous.any()
    q, v = np.array([5.0, -4.0]), np.array([1.0, -2.0])
    np.testing.assert_allclose(scara.mass_matrix(q), revolute.mass_matrix(q), atol=1e-14)
    np.testing.assert_allclose(scara.coriolis_matrix(q, v), revolute.coriolis_matrix(q, v), atol=1e-14)


def test_scara_matches_its_documented_parameters():
    """The SCARA URDF header gives M(q) in closed form; Pinocchio must agree."""
    scara = load_robot("scara")
    for q2 in (0.0, 0.7, -2.0):
        c2 = np.cos(q2)
        expected = np.array([[1.9475 + 0.36 * c2, 0.1175 + 0.18 * c2], [0.1175 + 0.18 * c2, 0.1175]])
        np.testing.assert_allclose(scara.mass_matrix(np.array([1.0, q2])), expected, rtol=1e-12)
    assert not scara.gravity_does_work
    np.testing.assert_allclose(scara.gravity(np.array([0.3, 1.0])), 0.0, atol=1e-12)
    np.testing.assert_allclose(scara.effort_limit, [200.0, 50.0])


def test_gravity_does_work_on_arms():
    for name in ("panda", "ur5", "rrpc_arm"):
        assert load_robot(name).gravity_does_work


def test_panda_fingers_can_be_locked():
    full = pvfc.Robot.from_example_robot_data("panda")
    arm = load_robot("panda")
    assert full.nv == 9 and arm.nv == 7
    assert arm.joint_names == tuple(f"panda_joint{k}" for k in range(1, 8))
    q_full = np.concatenate([np.full(7, 0.2), [0.0, 0.0]])
    np.testing.assert_allclose(arm.mass_matrix(np.full(7, 0.2)), full.mass_matrix(q_full)[:7, :7], atol=1e-12)
    with pytest.raises(pvfc.URDFError, match="locked joint 'no_such_joint'"):
        pvfc.Robot.from_example_robot_data("panda", locked_joints=["no_such_joint"])
    held = pvfc.Robot.from_example_robot_data("panda", locked_joints={name: 0.04 for name in PANDA_FINGERS})
    assert held.nv == 7


def test_from_urdf_accepts_a_string_and_a_path():
    path = pvfc.robots.urdf_path("scara")
    from_path = pvfc.Robot.from_urdf(path)
    from_text = pvfc.Robot.from_urdf(path.read_text())
    assert from_path.source.name == str(path)
    assert from_text.source.name == "<URDF string>"
    q = np.array([0.1, 0.2])
    np.testing.assert_allclose(from_path.mass_matrix(q), from_text.mass_matrix(q))


def test_example_robot_data_refuses_unknown_and_floating_base_robots():
    with pytest.raises(ValueError, match="no robot 'not_a_robot'"):
        pvfc.Robot.from_example_robot_data("not_a_robot")
    with pytest.raises(pvfc.URDFError, match="floating base"):
        pvfc.Robot.from_example_robot_data("solo12")


def test_floating_base_pinocchio_model_is_refused():
    model = pin.buildModelFromUrdf(str(pvfc.robots.urdf_path("scara")), pin.JointModelFreeFlyer())
    with pytest.raises(pvfc.URDFError, match="not supported"):
        pvfc.Robot(model)


@pytest.mark.parametrize(
    ("bad", "error"),
    [
        (np.zeros(3), pvfc.DimensionError),
        (np.array([np.nan, 0.0]), pvfc.NonFiniteError),
        (np.array([0.0, np.inf]), pvfc.NonFiniteError),
        (np.zeros((2, 1)), pvfc.DimensionError),
    ],
)
def test_bad_state_vectors_raise(bad, error):
    robot = load_robot("scara")
    with pytest.raises(error, match="q has"):
        robot.check_vector(bad, "q")


@pytest.mark.parametrize("robot_name, frame", [("scara", "tool"), ("panda", "panda_hand"), ("ur5", "tool0")])
def test_frame_jacobian_equals_finite_differences_of_the_frame_position(robot_name, frame, rng):
    robot = load_robot(robot_name)
    q = robot.random_configuration(rng)
    J = robot.frame_jacobian(q, frame)
    h = 1e-6
    columns = [
        (robot.frame_position(q + h * e, frame) - robot.frame_position(q - h * e, frame)) / (2 * h)
        for e in np.eye(robot.nv)
    ]
    np.testing.assert_allclose(J, np.array(columns).T, atol=1e-8)
