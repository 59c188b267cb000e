"""The fast task-space field: one pass of kinematics, a Cholesky solve in one kernel, against the former formula.

The former ``value_and_rate`` (``np.linalg.inv`` of A = JJᵀ + λ²I, numpy throughout) and the former
circle contour are written out below as the reference; the kernels are also held to themselves
interpreted, and the controller's fused torque to ``terms()`` with a task-space field.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot

import pvfc
import pvfc.jit as jit_module
from pvfc.fields import CircleContour, ClosedCurveContour, TaskSpaceField, segment_loop

FRAMES = {"panda": "panda_hand", "ur5": "tool0"}
WORLD = pin.LOCAL_WORLD_ALIGNED


def former_circle(contour: CircleContour, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CircleContour.velocity_and_jacobian as it was written before the kernel."""
    y1, y2, z = ((contour.basis @ (np.asarray(x, dtype=float) - contour.center)) / contour.radius).tolist()
    k, sigma, kn = contour.normal_gain, math.copysign(1.0, contour.speed), contour.plane_gain
    radial = k * (1.0 - y1 * y1 - y2 * y2)
    u1, u2, u3 = -sigma * y2 + radial * y1, sigma * y1 + radial * y2, -kn * z
    d11, d12 = radial - 2 * k * y1 * y1, -sigma - 2 * k * y1 * y2
    d21, d22 = sigma - 2 * k * y1 * y2, radial - 2 * k * y2 * y2
    norm2 = 1.0 + u1 * u1 + u2 * u2 + u3 * u3
    factor = abs(contour.speed) * contour.radius * math.sqrt(2.0) / math.sqrt(norm2)
    a1, a2, a3 = u1 / norm2, u2 / norm2, u3 / norm2
    g = np.array(
        [
            [(1 - u1 * a1) * d11 - u1 * a2 * d21, (1 - u1 * a1) * d12 - u1 * a2 * d22, u1 * a3 * kn],
            [-u2 * a1 * d11 + (1 - u2 * a2) * d21, -u2 * a1 * d12 + (1 - u2 * a2) * d22, u2 * a3 * kn],
            [-u3 * a1 * d11 - u3 * a2 * d21, -u3 * a1 * d12 - u3 * a2 * d22, -(1 - u3 * a3) * kn],
        ]
    )
    B = contour.basis
    return B.T @ np.array((factor * u1, factor * u2, factor * u3)), (factor / contour.radius) * (B.T @ g @ B)


def former_value_and_rate(
    field: TaskSpaceField, q: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """TaskSpaceField.value_and_rate as it was written before the kernel (A inverted by numpy)."""
    robot, rows = field.robot, 3 if field.orientation is None else 6
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobiansTimeVariation(model, data, robot.to_pinocchio(q), v)
    pin.updateFramePlacement(model, data, field.frame_id)
    J = pin.getFrameJacobian(model, data, field.frame_id, WORLD)[:rows]
    J_dot = pin.getFrameJacobianTimeVariation(model, data, field.frame_id, WORLD)[:rows]
    placement = data.oMf[field.frame_id]
    v_x, dv_dx = field.contour.velocity_and_jacobian(placement.translation)
    twist = J @ v
    w, w_dot = v_x, dv_dx @ twist[:3]
    if field.orientation is not None:
        error_rotation = field.orientation @ placement.rotation.T
        w = np.concatenate((v_x, field.orientation_gain * pin.log3(error_rotation)))
        w_dot = np.concatenate((w_dot, -field.orientation_gain * pin.Jlog3(error_rotation) @ twist[3:]))
    s, g = field.posture_speed, field.posture_gain
    z = np.tanh(g * (q - field.posture) / s)
    v_null, v_null_dot = -s * z, -g * (1.0 - z * z) * v
    A_inv = np.linalg.inv(J @ J.T + field.damping**2 * np.eye(rows))
    c = A_inv @ (w - J @ v_null)
    JdotJT = J_dot @ J.T
    c_dot = A_inv @ (w_dot - J_dot @ v_null - J @ v_null_dot - (JdotJT + JdotJT.T) @ c)
    return v_null + J.T @ c, v_null_dot + J_dot.T @ c + J.T @ c_dot


def contours_near(x0: np.ndarray) -> dict[str, object]:
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    wavy = x0 + 0.1 * np.array([[np.cos(a), np.sin(a), 0.3 * np.sin(2 * a)] for a in angles])
    return {
        "circle": CircleContour(x0 + [0.05, 0.02, 0.0], 0.1, normal=(0.2, 0.1, 1.0), speed=1.5),
        "circle, clockwise": CircleContour(x0 - [0.03, 0.0, 0.02], 0.2, normal=(1.0, 0.0, 0.0), speed=-2.0),
        "closed curve": ClosedCurveContour(wavy, speed=0.1),
        "segment loop": segment_loop(x0 - [0.1, 0.0, 0.0], x0 + [0.1, 0.05, 0.0]),
    }


def fields_for(robot_name: str, rng) -> list[tuple[TaskSpaceField, np.ndarray]]:
    robot = load_robot(robot_name)
    frame = FRAMES[robot_name]
    q0 = robot.random_configuration(rng)
    out = []
    for contour in contours_near(robot.frame_position(q0, frame)).values():
        for orientation in (None, pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), robot.frame_pose(q0, frame).rotation):
            out.append((TaskSpaceField(robot, frame, contour, orientation=orientation, posture=q0), q0))
    return out


def test_circle_contour_kernel_is_the_former_formula(rng):
    for contour in contours_near(np.array([0.4, 0.0, 0.5])).values():
        if not isinstance(contour, CircleContour):
            continue
        for _ in range(10):
            x = np.array([0.4, 0.0, 0.5]) + rng.normal(scale=0.1, size=3)
            velocity, jacobian = contour.velocity_and_jacobian(x)
            expected_velocity, expected_jacobian = former_circle(contour, x)
            np.testing.assert_allclose(velocity, expected_velocity, rtol=1e-13, atol=1e-15)
            np.testing.assert_allclose(
                jacobian, expected_jacobian, rtol=1e-13, atol=1e-13 * np.abs(expected_jacobian).max()
            )
            np.testing.assert_array_equal(contour.stacked(x), np.vstack((velocity, jacobian)))


@pytest.mark.parametrize("robot_name", ["panda", "ur5"])
def test_task_space_field_is_the_former_formula(robot_name, rng):
    """To rounding amplified by A's condition number (up to about 3e4 here: |J|²/λ², λ = 0.01).

    inv-then-multiply and the Cholesky solve are equally accurate (each about 1e-12 relative at these
    condition numbers, against an extended-precision solve); they differ from each other by up to 3e-11.
    """
    for field, q0 in fields_for(robot_name, rng):
        for spread in (0.0, 0.3):
            q = q0 + spread * rng.normal(size=q0.size)
            v = rng.normal(size=q0.size)
            V, V_dot = field.value_and_rate(q, v)
            expected_V, expected_rate = former_value_and_rate(field, q, v)
            np.testing.assert_allclose(V, expected_V, rtol=0, atol=1e-10 * max(1.0, np.abs(expected_V).max()))
            np.testing.assert_allclose(
                V_dot, expected_rate, rtol=0, atol=1e-10 * max(1.0, np.abs(expected_rate).max())
            )
            np.testing.assert_array_equal(field.value(q), field.value_and_rate(q, np.zeros(q.size))[0])
            np.testing.assert_array_equal(field.rate(q, v), V_dot)


def test_task_space_field_near_a_singularity_is_the_former_formula():
    """The UR5 stretched out (J loses rank): A = JJᵀ + λ²I is at its worst conditioned."""
    ur5 = load_robot("ur5")
    q = np.zeros(ur5.nv)
    x = ur5.frame_position(q, "tool0")
    field = TaskSpaceField(ur5, "tool0", CircleContour(x - [0.05, 0.0, 0.0], 0.05), orientation=np.eye(3))
    v = np.linspace(-1.0, 1.0, ur5.nv)
    V, V_dot = field.value_and_rate(q, v)
    expected_V, expected_rate = former_value_and_rate(field, q, v)
    np.testing.assert_allclose(V, expected_V, rtol=0, atol=1e-9 * np.abs(expected_V).max())
    np.testing.assert_allclose(V_dot, expected_rate, rtol=0, atol=1e-9 * np.abs(expected_rate).max())


@pytest.mark.parametrize("robot_name", ["panda", "ur5"])
def test_compiled_task_space_kernels_equal_the_interpreted_ones(robot_name, rng, monkeypatch):
    pytest.importorskip("numba")
    cases = fields_for(robot_name, rng)
    states = [(q0 + 0.2 * rng.normal(size=q0.size), rng.normal(size=q0.size)) for _, q0 in cases]
    compiled = [field.value_and_rate(q, v) for (field, _), (q, v) in zip(cases, states, strict=True)]
    monkeypatch.setenv("PVFC_JIT", "0")
    monkeypatch.setattr(jit_module, "_COMPILED", {})
    for (field, _), (q, v), (V, V_dot) in zip(cases, states, compiled, strict=True):
        plain = TaskSpaceField(
            field.robot, field.frame, field.contour, orientation=field.orientation, posture=field.posture
        )
        plain_V, plain_rate = plain.value_and_rate(q, v)
        np.testing.assert_allclose(V, plain_V, rtol=0, atol=1e-13 * max(1.0, np.abs(plain_V).max()))
        np.testing.assert_allclose(V_dot, plain_rate, rtol=0, atol=1e-13 * max(1.0, np.abs(plain_rate).max()))


@pytest.mark.parametrize("hold", [False, True])
def test_controller_with_a_task_space_field_equals_the_law_written_out(hold, rng):
    panda = load_robot("panda")
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    hand = panda.frame_pose(q, "panda_hand")
    field = TaskSpaceField(
        panda,
        "panda_hand",
        CircleContour(hand.translation - [0.1, 0.0, 0.0], 0.1),
        orientation=hand.rotation if hold else None,
        posture=q,
    )
    controller = pvfc.PVFC(panda, field, energy=2.0, gamma=2.5, speed_gain=0.5, desired_speed=2.0)
    for _ in range(5):
        qk, v, vF = q + 0.1 * rng.normal(size=7), 0.3 * rng.normal(size=7), float(rng.normal())
        terms = controller.terms(qk, v, vF)
        expected = terms.total
        atol = 1e-12 * max(np.abs(part).max() for part in (terms.coupling, terms.regulation, terms.gravity))
        np.testing.assert_allclose(controller.torque(qk, v, vF), expected, rtol=0, atol=atol)


def test_value_and_rate_checks_what_is_not_a_checked_state():
    panda = load_robot("panda")
    field = TaskSpaceField(panda, "panda_hand", CircleContour([0.4, 0.0, 0.4], 0.1))
    q = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    V, V_dot = field.value_and_rate(q, [0.0] * 7)  # lists are checked and converted
    np.testing.assert_array_equal(V, field.value(np.array(q)))
    with pytest.raises(pvfc.DimensionError, match=r"q has shape \(6,\)"):
        field.value_and_rate(np.zeros(6), np.zeros(7))
    with pytest.raises(pvfc.DimensionError, match=r"v has shape \(6,\)"):
        field.value_and_rate(np.zeros(7), np.zeros(6))
    with pytest.raises(pvfc.NonFiniteError, match="q has non-finite entries"):
        field.value(np.full(7, np.nan))
    with pytest.raises(pvfc.NonFiniteError, match="v has non-finite entries"):
        field.rate(np.zeros(7), np.full(7, np.inf))
    # a controller checks its state before the field sees it: a nan state never gets this far
    controller = pvfc.PVFC(panda, field, energy=5.0)
    with pytest.raises(pvfc.NonFiniteError, match="q has non-finite entries"):
        controller.torque(np.full(7, np.nan), np.zeros(7), 1.0)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, 1e-3, 0.3, 1.0, 2.5, 3.0, 3.14, math.pi])
def test_the_orientation_errors_log_is_pinocchios(angle):
    """The kernel's log₃ and Jlog₃ of R_d Rᵀ equal Pinocchio's to rounding; near a half turn it defers to Pinocchio."""
    from pvfc.fields.task_space import _rotation_error_kernel
    from pvfc.jit import compiled

    kernel = compiled(_rotation_error_kernel)
    rng = np.random.default_rng(7)
    for _ in range(20):
        held = pin.exp3(rng.normal(size=3))
        axis = rng.normal(size=3)
        error = pin.exp3(angle * axis / np.linalg.norm(axis))
        pose = np.eye(4)
        pose[:3, :3] = error.T @ held  # so that R_d Rᵀ is the error rotation
        log_error, log_jacobian = np.empty(3), np.empty((3, 3))
        if kernel(held, pose, log_error, log_jacobian):
            E = held @ pose[:3, :3].T
            np.testing.assert_allclose(log_error, pin.log3(E), rtol=1e-13, atol=1e-14)
            np.testing.assert_allclose(log_jacobian, pin.Jlog3(E), rtol=1e-12, atol=1e-14)
            assert np.all(np.isfinite(log_jacobian))
        else:
            assert angle > math.pi - 1e-2  # only about a half turn is left to Pinocchio
