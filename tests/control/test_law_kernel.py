"""The law's kernel: the compiled path against the paper's law written out (``law_oracle.py``) and against itself interpreted.

- ``torque``/``split_torque`` (one row kernel, :func:`pvfc.control.law._law_row`) equal the plain
  transcription of the paper (one matrix at a time) to rounding, on every field kind and robot, with
  every optional term;
- each compiled kernel equals the same kernel run by the interpreter (numba's condition);
- the fixed-rate step keeps the energy-consistent update's semantics: it equals the update as it
  was written before the fusing (reproduced below), flywheel, torques and ledger, on a run that
  scales, saturates and starts on credit;
- the joint-space fields' fused ``value_and_rate`` equal their former formulas;
- ``import pvfc`` does not load numba.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import load_robot
from field_cases import FIELD_CASES
from law_oracle import oracle

import pvfc
import pvfc.jit as jit_module
from pvfc.control.energy import field_energy
from pvfc.control.law import TorqueParts
from pvfc.fields import FunctionField, JointCircleField, RegulationField, TwoTaskField

REL = 1e-12
CASES = sorted(FIELD_CASES)
OPTIONS = ["plain", "gravity", "regulation", "friction", "limit"]


def make(case, rng, option="plain", **extra):
    robot_name, make_field = FIELD_CASES[case]
    robot = load_robot(robot_name)
    field = make_field(robot.nv)
    q = robot.random_configuration(rng)
    v = rng.normal(size=robot.nv)
    t = float(rng.uniform(0, 5))
    energy = 3.0 * field_energy(robot, field, q, t) + 1.0
    options = {
        "plain": dict(gravity_compensation=False),
        "gravity": dict(gravity_compensation=True),
        "regulation": dict(speed_gain=0.7, desired_speed=1.3),
        "friction": dict(friction_compensation=np.linspace(0.1, 0.5, robot.nv), friction_smoothing=0.05),
        # limits low enough that the scaling and the clipping both happen somewhere
        "limit": dict(torque_limit=np.full(robot.nv, 0.5), speed_gain=0.3, gravity_compensation=True),
    }[option]
    controller = pvfc.PVFC(robot, field, energy=energy, gamma=0.7, flywheel_inertia=2.0, **options, **extra)
    return controller, q, v, float(rng.normal()), t


def reference_parts(controller, q, v, vF, t) -> TorqueParts:
    """The parts of τ̄ from the oracle, the law written out term by term from the paper."""
    terms = oracle(controller.law, q, v, vF, t)
    n = controller.robot.nv
    law = controller.law
    return TorqueParts(
        terms.coupling,
        terms.regulation if law.speed_gain else None,
        terms.friction[:n] if law.friction is not None else None,
        terms.gravity[:n] if law.gravity_compensation else None,
    )


def scale_of(parts: TorqueParts) -> float:
    return max(float(np.abs(part).max()) for part in parts if part is not None)


@pytest.mark.parametrize("option", OPTIONS)
@pytest.mark.parametrize("case", CASES)
def test_fused_law_equals_the_law_written_out(case, option, rng):
    controller, q, v, vF, t = make(case, rng, option)
    expected = reference_parts(controller, q, v, vF, t)
    parts = controller.split_torque(q, v, vF, t)
    atol = REL * scale_of(expected)
    for part, reference in zip(parts, expected, strict=True):
        assert (part is None) == (reference is None)
        if part is not None:
            np.testing.assert_allclose(part, reference, rtol=0, atol=atol)
    np.testing.assert_allclose(
        controller.torque(q, v, vF, t), controller.law.saturate(expected).tau_bar, rtol=0, atol=atol
    )


@pytest.fixture
def interpreted(monkeypatch):
    """Kernels resolved from here on run in the interpreter (PVFC_JIT=0)."""

    def use() -> None:
        monkeypatch.setenv("PVFC_JIT", "0")
        monkeypatch.setattr(jit_module, "_COMPILED", {})

    return use


@pytest.mark.parametrize("case", CASES)
def test_compiled_kernels_equal_the_interpreted_ones(case, rng, interpreted):
    numba = pytest.importorskip("numba")
    compiled, q, v, vF, t = make(case, rng, "limit")
    parts, tau = compiled.split_torque(q, v, vF, t), compiled.torque(q, v, vF, t)
    assert isinstance(compiled.law._kernel, numba.core.registry.CPUDispatcher)
    interpreted()
    plain = pvfc.PVFC(
        compiled.robot,
        compiled.field,
        energy=compiled.energy,
        gamma=0.7,
        flywheel_inertia=2.0,
        torque_limit=compiled.torque_limit,
        speed_gain=0.3,
        gravity_compensation=True,
    )
    assert plain.law._kernel is pvfc.control.law._law_kernel
    atol = 1e-14 * scale_of(parts)
    for part, reference in zip(parts, plain.split_torque(q, v, vF, t), strict=True):
        if part is not None:
            np.testing.assert_allclose(part, reference, rtol=0, atol=atol)
    np.testing.assert_allclose(tau, plain.torque(q, v, vF, t), rtol=0, atol=atol)


def test_the_law_raises_as_before_when_the_kernel_finds_no_flywheel_field():
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=1e-3)
    with pytest.raises(pvfc.EnergyTooLowError):
        controller.torque([1.0, 0.0], [0.0, 0.0], 0.0)
    nan_field = FunctionField(lambda q: np.full(2, np.nan))
    with pytest.raises(pvfc.NonFiniteError, match="field FunctionField returned"):
        pvfc.PVFC(load_robot("scara"), nan_field, energy=5.0).torque([1.0, 0.0], [0.0, 1.0], 0.0)


# ---- the fixed-rate step, against the update as it was written before the fusing


class ReferenceFlywheel:
    """FixedRateFlywheel's step and settle before the law was fused, on the law's public methods."""

    def __init__(self, law, flywheel_velocity, consistent=True):
        self.law, self.consistent = law, consistent
        self.velocity = float(flywheel_velocity)
        self.ledger = dict.fromkeys(
            ("regulation", "friction_compensation", "gravity_compensation", "debt", "max_debt"), 0.0
        )
        self.ledger.update(scaled_samples=0, samples=0)
        self.initial = self.energy()
        self.coupling_work = self.regulation_flywheel = 0.0
        self.held = None

    def energy(self):
        return 0.5 * self.law.flywheel_inertia * self.velocity**2

    def coupling(self):
        return self.coupling_work + self.energy() - self.initial - self.regulation_flywheel

    def settle(self, q):
        if self.held is None:
            return
        (q_held, coupling_robot, regulation, compensation, friction, v_predicted, dt), self.held = (
            self.held,
            None,
        )
        ledger = self.ledger
        dq = np.asarray(q, dtype=float) - q_held
        ledger["samples"] += 1
        work = float(coupling_robot @ dq)
        self.coupling_work += work
        share = 0.0
        if regulation is not None:
            share = float(regulation[-1]) * self.velocity * dt
            self.regulation_flywheel += share
            ledger["regulation"] += float(regulation[:-1] @ dq) + share
        if compensation is not None:
            friction_work = 0.0 if friction is None else float(friction @ dq)
            ledger["friction_compensation"] += friction_work
            ledger["gravity_compensation"] += float(compensation @ dq) - friction_work
        if not self.consistent:
            self.velocity = v_predicted
            return
        tank = self.energy() - ledger["debt"] - work + share
        sign = math.copysign(1.0, v_predicted if v_predicted != 0.0 else self.velocity)
        if tank >= 0.0:
            self.velocity = sign * math.sqrt(2.0 * tank / self.law.flywheel_inertia)
            ledger["debt"] = 0.0
        else:
            self.velocity = v_predicted
            ledger["debt"] = self.energy() - tank
            ledger["max_debt"] = max(ledger["max_debt"], ledger["debt"])

    def step(self, q, v, dt, t=0.0):
        self.settle(q)
        law, vF = self.law, self.velocity
        parts = law.split_torque(q, v, vF, t)
        coupling, regulation, friction, gravity = parts
        if self.consistent:
            tau_F = float(coupling[-1])
            payment = -tau_F * (vF + 0.5 * dt * tau_F / law.flywheel_inertia) * dt
            available = 0.5 * (self.energy() - self.ledger["debt"])
            if regulation is not None:
                available += float(regulation[-1]) * vF * dt
            scale = 1.0 if payment <= 0.0 or payment <= available else max(0.0, available) / payment
            if scale < 1.0:
                coupling = scale * coupling
                regulation = None if regulation is None else scale * regulation
                parts = parts._replace(coupling=coupling, regulation=regulation)
                self.ledger["scaled_samples"] += 1
        tau_bar, saturation = law.saturate(parts)
        if saturation < 1.0:
            coupling = saturation * coupling
            regulation = None if regulation is None else saturation * regulation
        compensation = None
        if friction is not None or gravity is not None:
            compensation = tau_bar[:-1] - coupling[:-1] - (0.0 if regulation is None else regulation[:-1])
        tau_F = float(tau_bar[-1])
        self.held = (
            np.array(q, dtype=float),
            coupling[:-1],
            regulation,
            compensation,
            friction,
            vF + dt * tau_F / law.flywheel_inertia,
            dt,
        )
        self.last_flywheel_torque = tau_F
        return tau_bar[:-1]


SAMPLED = {
    # friction compensation, regulation, torque limits that scale the coupling and regulation
    "panda, saturated": (
        "panda",
        0.4,
        dict(
            speed_gain=0.5,
            friction_compensation=np.full(7, 0.3),
            torque_limit=np.full(7, 1.0),
            gravity_compensation=False,
        ),
    ),
    # gravity beyond the limits: the compensation is clipped, nothing is left for the coupling
    "panda, clipped": (
        "panda",
        0.4,
        dict(speed_gain=0.5, torque_limit=np.full(7, 2.0), gravity_compensation=True),
    ),
    # a flywheel at rest that cannot pay: it starts on credit; a strong γ asks for more than it has
    "scara, from rest": ("scara", 0.0, dict(gamma=50.0)),
}


@pytest.mark.parametrize("update", ["energy-consistent", "explicit"])
@pytest.mark.parametrize("name", sorted(SAMPLED))
def test_fixed_rate_step_keeps_the_energy_consistent_update(name, update, rng):
    robot_name, flywheel_velocity, options = SAMPLED[name]
    robot = load_robot(robot_name)
    n = robot.nv
    field = JointCircleField(dimension=n, joints=(0, 1), radius=0.6, speed=1.5, normal_gain=2.0)
    options = {"gamma": 1.0, **options}
    controller = pvfc.PVFC(
        robot, field, energy=8.0, flywheel_velocity=flywheel_velocity, flywheel_update=update, **options
    )
    reference = ReferenceFlywheel(controller.law, flywheel_velocity, update == "energy-consistent")
    q, v, dt = robot.random_configuration(rng), rng.normal(size=n), 1e-3
    for k in range(200):
        tau = controller.step(q, v, dt, k * dt)
        expected = reference.step(q, v, dt, k * dt)
        np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-12 * max(1.0, np.abs(expected).max()))
        assert controller.last_flywheel_torque == pytest.approx(
            reference.last_flywheel_torque, rel=1e-12, abs=1e-13
        )
        assert controller.flywheel_velocity == pytest.approx(reference.velocity, rel=1e-12, abs=1e-13)
        # the arm moves under the held torque (and a little the other way: the flywheel sometimes pays)
        q = q + dt * v + 1e-7 * rng.normal(size=n)
        v = v + dt * (tau - 0.5 * v)
    controller.settle(q)
    reference.settle(q)
    ledger = controller.ledger
    scale = max(1e-12, max(abs(x) for x in reference.ledger.values()))
    for key, value in reference.ledger.items():
        assert getattr(ledger, key) == pytest.approx(value, rel=1e-9, abs=1e-12 * scale), key
    assert ledger.coupling == pytest.approx(reference.coupling(), abs=1e-12 * max(1.0, scale))
    if name == "panda, saturated":
        assert ledger.friction_compensation != 0.0 and ledger.regulation != 0.0
    if name == "scara, from rest" and update == "energy-consistent":
        assert ledger.max_debt > 0.0 or ledger.scaled_samples > 0


def test_hold_on_the_laws_parts_is_the_step(rng):
    """hold() is step()'s second half for loops that evaluate the law themselves."""
    robot = load_robot("panda")
    options = dict(energy=8.0, speed_gain=0.5, friction_compensation=np.full(7, 0.2), flywheel_velocity=0.5)
    field = JointCircleField(dimension=7, joints=(0, 1), radius=0.6, speed=1.5)
    stepped, held = pvfc.PVFC(robot, field, **options), pvfc.PVFC(robot, field, **options)
    q, v, dt = robot.random_configuration(rng), rng.normal(size=7), 1e-3
    for k in range(20):
        tau = stepped.step(q, v, dt, k * dt)
        held.settle(q)
        parts = held.split_torque(q, v, held.flywheel_velocity, k * dt)
        np.testing.assert_array_equal(held.flywheel.hold(q, v, dt, parts), tau)
        q, v = q + dt * v, v + dt * tau
    stepped.settle(q)
    held.settle(q)
    assert stepped.flywheel_velocity == held.flywheel_velocity
    assert stepped.ledger == held.ledger


def test_step_refuses_a_bad_measurement_before_paying_for_it():
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=5.0, flywheel_velocity=1.0)
    controller.step([1.0, 0.0], [0.0, 1.0], 1e-3)
    with pytest.raises(pvfc.NonFiniteError, match="q has non-finite entries"):
        controller.step([np.nan, 0.0], [0.0, 1.0], 1e-3)
    assert controller.flywheel_velocity == 1.0 and controller.ledger.samples == 0
    with pytest.raises(pvfc.DimensionError, match=r"q has shape \(3,\)"):
        controller.step([1.0, 0.0, 0.0], [0.0, 1.0], 1e-3)
    controller.step([1.0, 1e-3], [0.0, 1.0], 1e-3)
    assert controller.ledger.samples == 1


def test_the_torque_a_step_returns_is_the_callers():
    """Changing the returned τ in place (a driver's clipping) does not change what is settled."""
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=5.0, flywheel_velocity=1.0)
    twin = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=5.0, flywheel_velocity=1.0)
    q, v = np.array([1.0, 0.2]), np.array([0.3, 1.0])
    controller.step(q, v, 1e-3)[:] = 0.0
    twin.step(q, v, 1e-3)
    controller.settle(q + 1e-3 * v)
    twin.settle(q + 1e-3 * v)
    assert controller.flywheel_velocity == twin.flywheel_velocity


# ---- the joint-space fields' fused value_and_rate, against their former formulas


def central_rate(fn, q, v, t, time_varying):
    """FunctionField.rate's central difference as it was written before (numpy reductions)."""
    eps3 = np.finfo(float).eps ** (1.0 / 3.0)
    reach = float(np.max(np.abs(v))) if np.size(v) else 0.0
    scale = max(1.0, float(np.max(np.abs(q))) if np.size(q) else 1.0)
    if time_varying:
        reach, scale = max(reach, 1.0), max(scale, abs(t))
    if reach == 0.0:
        return np.zeros(np.shape(q))
    h = eps3 * scale / reach
    if time_varying:
        return (np.asarray(fn(q + h * v, t + h)) - np.asarray(fn(q - h * v, t - h))) / (2.0 * h)
    return (np.asarray(fn(q + h * v)) - np.asarray(fn(q - h * v))) / (2.0 * h)


@pytest.mark.parametrize("time_varying", [False, True])
def test_function_field_rate_is_the_former_central_difference(time_varying, rng):
    A = rng.normal(size=(5, 5))
    fn = (lambda q, t: np.tanh(A @ q) * np.cos(t)) if time_varying else (lambda q: np.tanh(A @ q))
    field = FunctionField(fn)
    for scale in (0.0, 1e-3, 1.0, 30.0):
        q, v, t = scale * rng.normal(size=5), scale * rng.normal(size=5), float(rng.uniform(0, 40))
        expected = central_rate(fn, q, v, t, time_varying)
        np.testing.assert_array_equal(field.rate(q, v, t), expected)
        V, V_dot = field.value_and_rate(q, v, t)
        np.testing.assert_array_equal(V_dot, expected)


def test_function_field_outputs_of_any_kind_are_differenced_as_numpy_would(rng):
    """Lists, integers, float32, a cached array, views of q: the same quotient, the cache untouched."""
    A = rng.normal(size=(3, 3))
    cached = np.ones(3)
    functions = {
        "list": lambda q: list(np.tanh(A @ q)),
        "float32": lambda q: np.tanh(A @ q).astype(np.float32),
        "integers": lambda q: np.round(10 * q).astype(int),
        "cached array": lambda q: cached,
        "a view of its argument": lambda q: q[::-1],
        "its argument": lambda q: q,
    }
    q, v = rng.normal(size=3), rng.normal(size=3)
    for name, fn in functions.items():
        expected = central_rate(fn, q, v, 0.0, False)
        np.testing.assert_array_equal(FunctionField(fn).rate(q, v), expected, err_msg=name)
    np.testing.assert_array_equal(cached, np.ones(3))


def circle_value_and_rate(field, q, v):
    """JointCircleField's value and rate as they were written before (numpy indexing)."""
    i, j = field.joints
    r, k, sense = field.radius, field.normal_gain, math.copysign(1.0, field.speed)
    scale = abs(field.speed) * r * math.sqrt(2.0)
    others = [c for c in range(q.size) if c not in field.joints]
    x0, x1 = (q[i] - field.center[0]) / r, (q[j] - field.center[1]) / r
    xd0, xd1 = v[i] / r, v[j] / r
    radial = k * (1.0 - x0 * x0 - x1 * x1)
    u0, u1 = -sense * x1 + radial * x0, sense * x0 + radial * x1
    k2xxd = 2.0 * k * (x0 * xd0 + x1 * xd1)
    ud0, ud1 = -sense * xd1 + radial * xd0 - k2xxd * x0, sense * xd0 + radial * xd1 - k2xxd * x1
    norm2 = 1.0 + u0 * u0 + u1 * u1
    factor, along = scale / math.sqrt(norm2), (u0 * ud0 + u1 * ud1) / norm2
    V, V_dot = np.zeros(q.size), np.zeros(q.size)
    V[i], V[j] = factor * u0, factor * u1
    V_dot[i], V_dot[j] = factor * (ud0 - u0 * along), factor * (ud1 - u1 * along)
    if others:
        V[others] = -field.rest_gain * (q[others] - field.rest)
        V_dot[others] = -field.rest_gain * v[others]
    return V, V_dot


def regulation_value_and_rate(field, q, v):
    """RegulationField's value and rate as they were written before."""
    y, y_dot = field.gain * (q - field.target), field.gain * v
    if field.max_speed is None:
        return -y, -y_dot
    s = 1.0 / math.sqrt(1.0 + (y @ y) / field.max_speed**2)
    return -y / math.sqrt(1.0 + (y @ y) / field.max_speed**2), -s * y_dot + (
        s**3 * (y @ y_dot) / field.max_speed**2
    ) * y


def two_task_value_and_rate(field, q, v):
    k, s, m = field.settle_gain, field.spin, field.modulation
    return (
        np.array([-k * math.cos(q[0]), s * (1.0 + m * math.cos(q[1]))]),
        np.array([k * math.sin(q[0]) * v[0], -s * m * math.sin(q[1]) * v[1]]),
    )


JOINT_FIELDS = {
    "circle": (
        lambda: JointCircleField(
            dimension=5,
            joints=(3, 1),
            center=(0.2, -0.4),
            radius=0.7,
            speed=-1.5,
            normal_gain=2.0,
            rest=[0.1, 0.2, 0.3],
        ),
        circle_value_and_rate,
    ),
    "circle, two joints": (lambda: JointCircleField(speed=2.0), circle_value_and_rate),
    "regulation": (
        lambda: RegulationField(np.linspace(-1, 1, 5), gain=1.7, max_speed=0.8),
        regulation_value_and_rate,
    ),
    "regulation, linear": (
        lambda: RegulationField(np.ones(5), gain=0.5, max_speed=None),
        regulation_value_and_rate,
    ),
    "two-task": (lambda: TwoTaskField(settle_gain=1.3, spin=0.7, modulation=0.4), two_task_value_and_rate),
}


@pytest.mark.parametrize("name", sorted(JOINT_FIELDS))
def test_joint_space_fields_fused_value_and_rate_are_their_former_formulas(name, rng):
    make_field, former = JOINT_FIELDS[name]
    field = make_field()
    n = field.dimension or 5
    for _ in range(5):
        q, v = rng.normal(size=n), rng.normal(size=n)
        expected_V, expected_rate = former(field, q, v)
        V, V_dot = field.value_and_rate(q, v)
        np.testing.assert_allclose(V, expected_V, rtol=REL, atol=REL * np.abs(expected_V).max())
        np.testing.assert_allclose(V_dot, expected_rate, rtol=REL, atol=REL * np.abs(expected_rate).max())
        np.testing.assert_array_equal(field.value(q), V)
        np.testing.assert_array_equal(field.rate(q, v), V_dot)


def test_import_pvfc_does_not_load_numba():
    script = (
        "import sys, numpy as np, pvfc\n"
        "assert 'numba' not in sys.modules, 'import pvfc loaded numba'\n"
        "controller = pvfc.PVFC(pvfc.robots.scara(), pvfc.fields.TwoTaskField(), energy=5.0)\n"
        "assert 'numba' not in sys.modules, 'building a controller loaded numba'\n"
    )
    subprocess.run([sys.executable, "-c", script], check=True, timeout=120)


def test_a_function_field_leaves_the_points_it_gave_alone_and_the_law_checks_sizes():
    """fn may keep its arguments; a field's V of the wrong size is refused before the kernel reads it."""
    seen = []

    def keeps(q):
        seen.append(q)
        return np.sin(q)

    q, v = np.array([0.3, 0.2]), np.array([1.0, -1.0])
    rate = FunctionField(keeps).rate(q, v)
    h = np.finfo(float).eps ** (1.0 / 3.0)  # the step, at |q| ≤ 1 and |v| = 1
    np.testing.assert_allclose(seen[0], q + h * v, rtol=1e-15)
    np.testing.assert_allclose(seen[1], q - h * v, rtol=1e-15)
    assert not any(np.shares_memory(rate, point) for point in seen)
    with pytest.raises(pvfc.DimensionError, match=r"q \(2,\), v \(3,\)"):
        FunctionField(keeps).rate(q, np.ones(3))
    wrong = pvfc.PVFC(load_robot("scara"), FunctionField(lambda q: np.ones(3)), energy=50.0)
    with pytest.raises(pvfc.DimensionError, match=r"returned V \(3,\) and V̇ \(3,\).*expected \(2,\)"):
        wrong.torque([0.1, 0.2], [0.0, 1.0], 1.0)
