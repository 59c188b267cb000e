"""DemonstrationField on robots: joint space (PVFC on the SCARA), task space (a contour in a plane), the data."""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.errors import DimensionError, InvalidParameterError, ResourceNotFoundError
from pvfc.experiments.lasa_data import lasa_demonstrations, lasa_names, lasa_time_steps
from pvfc.fields import DemonstrationField, TaskSpaceField
from pvfc.fields.demonstration_contour import DemonstrationContour, scale_demonstrations
from pvfc.simulation import simulate

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

SCARA_BOX = (np.array([0.3, -1.2]), np.array([2.3, 1.2]))  # (q1, q2) [rad]
ENERGY_RTOL = 1e-9  # k̄ is constant with no external force (Theorem 1's premise), to the integrator
FLOW_ATOL = 1e-6  # [rad]: the closed loop against the field's RK4 rollout, both to ~1e-9
FD_STEP = 1e-7  # [m]
FD_RTOL = 1e-6


@pytest.fixture(scope="module")
def planar() -> DemonstrationField:
    return DemonstrationField.fit(lasa_demonstrations("Sshape"), components=4, random_state=0)


def test_the_data_set_as_the_loader_gives_it():
    names = lasa_names()
    assert len(names) == 30 and list(names) == sorted(names) and "heee" in names
    demos = lasa_demonstrations("CShape")
    assert len(demos) == 7
    for t, x in demos:
        assert t.shape == (1000,) and x.shape == (1000, 2)
        np.testing.assert_array_equal(x[-1], [0.0, 0.0])
        assert np.all(np.diff(t) > 0)
    assert lasa_demonstrations("CShape")[0][1] is demos[0][1]  # cached, not re-read
    np.testing.assert_allclose(lasa_time_steps("CShape"), [t[1] - t[0] for t, _ in demos], rtol=1e-12)
    with pytest.raises(ResourceNotFoundError, match="LASA shape 'Circle' does not exist; expected one of Angle"):
        lasa_demonstrations("Circle")


def test_scaling_into_a_box_keeps_the_shape():
    demos = lasa_demonstrations("Angle")
    low, high = SCARA_BOX
    scaled = scale_demonstrations(demos, low, high, margin=0.1)
    data = np.vstack([x for _, x in scaled])
    assert np.all(data >= low + 0.1 * (high - low) - 1e-12) and np.all(data <= high - 0.1 * (high - low) + 1e-12)
    original = np.vstack([x for _, x in demos])
    factor = np.ptp(data[:, 0]) / np.ptp(original[:, 0])  # one scale for both axes, and a shift
    np.testing.assert_allclose(data - factor * original, np.broadcast_to(data[0] - factor * original[0], data.shape), atol=1e-12)
    assert all(t is u for (t, _), (u, _) in zip(scaled, demos, strict=True))
    with pytest.raises(InvalidParameterError, match="upper > lower"):
        scale_demonstrations(demos, high, low)
    with pytest.raises(DimensionError, match=r"x of shape \(T, 3\)"):
        scale_demonstrations(demos, np.zeros(3), np.ones(3))


def test_pvfc_started_on_the_field_follows_its_flow_on_the_scara():
    """q̄̇(0) = V̄(q(0)) makes PVFC's torque the inverse dynamics of q̇ = V(q) (R V̄ = 0, w̄ᵀV̄ = 0): the flow exactly."""
    robot = load_robot("scara")
    demos = scale_demonstrations(lasa_demonstrations("Angle"), *SCARA_BOX)
    field = DemonstrationField.fit(demos, components=4, random_state=0)
    energy = pvfc.suggest_energy(robot, field, *SCARA_BOX, samples=300).energy
    controller = pvfc.PVFC(robot, field, energy=energy, gamma=2.0, flywheel_inertia=1.0)
    q0 = demos[0][1][0]
    V0 = field.value(q0)
    spare = energy - 0.5 * V0 @ robot.mass_matrix(q0) @ V0
    result = simulate(controller, q0, V0, 1.0, flywheel_velocity=np.sqrt(2.0 * spare), output_rate=20.0)
    np.testing.assert_allclose(result.energy, result.energy[0], rtol=ENERGY_RTOL)
    flow = field.rollout(q0, result.t, substeps=20)
    np.testing.assert_allclose(result.q, flow, rtol=0, atol=FLOW_ATOL)
    V = field.lyapunov_value(result.q)
    assert np.all(np.diff(V) < 0)  # down the learned V, toward the target
    assert np.max(field.contour_error(result.q)) < 0.05  # near the demonstrations [rad]


def test_the_contour_embeds_the_field_in_a_plane_with_an_exact_jacobian(planar):
    contour = DemonstrationContour.in_square(planar, center=(0.5, 0.0, 0.3), side=0.2)
    rng = np.random.default_rng(4)
    for _ in range(10):
        x = np.array([0.5, 0.0, 0.3]) + rng.uniform(-0.12, 0.12, size=3)
        velocity, jacobian = contour.velocity_and_jacobian(x)
        for axis in range(3):
            e = np.zeros(3)
            e[axis] = FD_STEP
            expected = (contour.velocity(x + e) - contour.velocity(x - e)) / (2 * FD_STEP)
            np.testing.assert_allclose(jacobian[:, axis], expected, rtol=0, atol=FD_RTOL * max(1.0, np.abs(expected).max()))
        p, z = contour.to_plane(x)
        np.testing.assert_allclose(contour.axes @ velocity, contour.scale * planar.value(p), rtol=1e-12)
        assert contour.error(x) == pytest.approx(np.hypot(contour.scale * planar.error(p)[0], z), rel=1e-12)
    start = contour.points(50)
    extent = start.max(axis=0) - start.min(axis=0)
    assert extent[2] == 0.0 and np.max(extent) <= 0.2 + 1e-12
    np.testing.assert_allclose(contour.velocity(contour.target()), 0.0, atol=1e-15)


def test_a_task_space_field_takes_the_contour(planar):
    robot = load_robot("scara")  # its tool moves in a horizontal plane: the plane z = the tool's height
    tool = robot.frame_position(np.array([0.5, 0.8]), "tool")
    contour = DemonstrationContour.in_square(planar, center=(tool[0], tool[1], tool[2]), side=0.1)
    field = TaskSpaceField(robot, "tool", contour=contour, posture=np.zeros(2))
    rng = np.random.default_rng(8)
    for _ in range(5):
        q, v = np.array([0.5, 0.8]) + rng.uniform(-0.3, 0.3, size=2), rng.normal(size=2)
        h = 1e-6
        expected = (field.value(q + h * v) - field.value(q - h * v)) / (2 * h)
        np.testing.assert_allclose(field.rate(q, v), expected, rtol=0, atol=1e-6 * max(1.0, np.abs(expected).max()))
    errors = field.contour_error(np.array([[0.5, 0.8]]))
    assert errors.shape == (1,) and errors[0] >= 0.0
