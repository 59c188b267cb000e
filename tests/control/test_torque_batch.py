"""torque_batch: the single-state law's τ̄ row by row, on every test robot and field kind."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot
from field_cases import FIELD_CASES

import pvfc
from pvfc.control.batch import split_torque_batch, torque_batch
from pvfc.control.energy import field_energy
from pvfc.fields import JointCircleField, TwoTaskField
from pvfc.fields.batch import value_and_rate_batch

RTOL = 1e-12  # the polarization of the Coriolis term and Pinocchio's matrix differ in the last bits


def batch_of_states(robot, field, rng, count=12, t=0.4):
    Q = np.array([robot.random_configuration(rng) for _ in range(count)])
    V = rng.normal(size=(count, robot.nv))
    F = rng.normal(size=count)
    energy = 3.0 * max(field_energy(robot, field, q, t) for q in Q) + 1.0
    return Q, V, F, energy


@pytest.mark.parametrize("case", sorted(FIELD_CASES))
@pytest.mark.parametrize(
    "options", [{}, {"speed_gain": 0.7, "desired_speed": 1.3}], ids=["plain", "regulated"]
)
def test_batch_equals_the_single_state_law(case, options, rng):
    robot_name, make_field = FIELD_CASES[case]
    robot = load_robot(robot_name)
    field = make_field(robot.nv)
    Q, V, F, energy = batch_of_states(robot, field, rng)
    controller = pvfc.PVFC(robot, field, energy=energy, gamma=0.7, flywheel_inertia=2.0, **options)
    batch = controller.torque_batch(Q, V, F, 0.4)
    single = np.array([controller.torque(q, v, vF, 0.4) for q, v, vF in zip(Q, V, F, strict=True)])
    np.testing.assert_allclose(batch, single, rtol=RTOL, atol=RTOL * np.abs(single).max())
    coupling = split_torque_batch(controller.law, Q, V, F, 0.4).coupling
    power = np.einsum("ij,ij->i", coupling[:, :-1], V) + coupling[:, -1] * F  # the coupling does no work
    np.testing.assert_allclose(
        power, 0.0, atol=1e-10 * np.abs(coupling).max() * (np.abs(V).max() + np.abs(F).max())
    )


def test_batch_with_compensation_and_saturation(rng):
    robot = load_robot("panda")
    field = FIELD_CASES["panda-circle"][1](robot.nv)
    Q, V, F, energy = batch_of_states(robot, field, rng, count=40)
    controller = pvfc.PVFC(
        robot,
        field,
        energy=energy,
        gamma=50.0,
        friction_compensation=[0.4] * 7,
        friction_smoothing=0.05,
        torque_limit=[5.0] * 7,
    )
    batch = controller.torque_batch(Q, V, 30.0 * F)
    single = np.array([controller.torque(q, v, vF) for q, v, vF in zip(Q, V, 30.0 * F, strict=True)])
    assert (np.abs(single[:, :-1]) >= 5.0 - 1e-9).any()  # some rows were saturated
    np.testing.assert_allclose(batch, single, rtol=RTOL, atol=RTOL * np.abs(single).max())


@pytest.mark.parametrize("field", [JointCircleField(center=(0.3, -0.2), speed=-1.5), TwoTaskField()])
def test_vectorized_fields_equal_their_own_value_and_rate(field, rng):
    Q, V = rng.normal(size=(20, 2)), rng.normal(size=(20, 2))
    values, rates = value_and_rate_batch(field, Q, V)
    for q, v, value, rate in zip(Q, V, values, rates, strict=True):
        expected_value, expected_rate = field.value_and_rate(q, v)
        np.testing.assert_allclose(value, expected_value, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(rate, expected_rate, rtol=1e-13, atol=1e-14)


def test_batch_refuses_bad_shapes_and_values():
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    with pytest.raises(pvfc.DimensionError, match=r"TwoTaskField batch: Q \(3, 3\)"):
        value_and_rate_batch(
            TwoTaskField(), np.zeros((3, 3)), np.zeros((3, 3))
        )  # its kernel reads two columns
    with pytest.raises(pvfc.DimensionError, match=r"expected \(N, 2\), \(N, 2\) and \(N,\)"):
        controller.torque_batch(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros(4))
    with pytest.raises(pvfc.NonFiniteError, match="V has non-finite entries in row 1"):
        controller.torque_batch(np.zeros((3, 2)), [[0, 0], [np.nan, 0], [0, 0]], np.zeros(3))
    with pytest.raises(pvfc.EnergyTooLowError, match=r"too small .* \(row 0 of the batch\)") as raised:
        pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=0.01).torque_batch(
            np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2)
        )
    assert raised.value.row == 0


class HalfCircle(JointCircleField):
    """A subclass that changes V: the parent's vectorized form would compute the parent's field."""

    def value_and_rate(self, q, v, t=0.0):
        value, rate = super().value_and_rate(q, v, t)
        return 0.5 * value, 0.5 * rate


def test_a_subclass_of_a_vectorized_field_takes_the_loop_until_it_registers_its_own(rng):
    field = HalfCircle(center=(0.3, -0.2))
    Q, V = rng.normal(size=(6, 2)), rng.normal(size=(6, 2))
    values, rates = value_and_rate_batch(field, Q, V)
    parent_values, parent_rates = value_and_rate_batch(JointCircleField(center=(0.3, -0.2)), Q, V)
    np.testing.assert_allclose(values, 0.5 * parent_values, rtol=1e-14)
    np.testing.assert_allclose(rates, 0.5 * parent_rates, rtol=1e-13, atol=1e-15)
    controller = pvfc.PVFC(load_robot("scara"), field, energy=20.0)
    F = rng.normal(size=6)
    single = np.array([controller.torque(q, v, f) for q, v, f in zip(Q, V, F, strict=True)])
    np.testing.assert_allclose(controller.torque_batch(Q, V, F), single, rtol=RTOL, atol=1e-12)


class Misshapen(TwoTaskField):
    """Registers a batch form that returns one column too few."""


@value_and_rate_batch.register
def _misshapen(field: Misshapen, Q, V, t=0.0):
    return np.zeros((len(Q), 1)), np.zeros((len(Q), 1))


def test_a_batch_form_of_the_wrong_shape_is_refused_by_name():
    """Pinocchio and the law's kernel read V and V̇ by row: a wrong shape is refused before them."""
    controller = pvfc.PVFC(load_robot("scara"), Misshapen(), energy=20.0)
    with pytest.raises(pvfc.DimensionError, match=r"field Misshapen's batch form returned V \(3, 1\)"):
        controller.torque_batch(np.zeros((3, 2)), np.zeros((3, 2)), np.ones(3))


def test_torque_batch_takes_one_law_per_row(rng):
    robot = load_robot("scara")
    field = TwoTaskField()
    controllers = [pvfc.PVFC(robot, field, energy=e, gamma=g) for e, g in ((20.0, 0.1), (30.0, -0.5))]
    Q, V, F = rng.normal(size=(2, 2)), rng.normal(size=(2, 2)), rng.normal(size=2)
    batch = torque_batch([c.law for c in controllers], Q, V, F)
    for row, controller in enumerate(controllers):
        np.testing.assert_allclose(batch[row], controller.torque(Q[row], V[row], F[row]), rtol=RTOL)
    with pytest.raises(pvfc.DimensionError, match="2 laws for 3 rows; expected one law, or one per row"):
        torque_batch([c.law for c in controllers], np.zeros((3, 2)), np.zeros((3, 2)), np.ones(3))
    with pytest.raises(pvfc.InvalidParameterError, match="a batch of laws is empty"):
        split_torque_batch([], Q, V, F)


@pytest.mark.parametrize("setting", ["abc", "0", "-1", " 2", "1.5", "99999999", ""])
def test_a_bad_thread_count_is_named_at_its_first_use_not_at_import(setting):
    """``import pvfc`` works whatever PVFC_THREADS says; the first batch call refuses it by name."""
    import os
    import subprocess
    import sys

    script = (
        "import numpy as np, pvfc\n"
        "from pvfc.fields import TwoTaskField\n"
        "controller = pvfc.PVFC(pvfc.robots.scara(), TwoTaskField(), energy=20.0)\n"
        "print('imported', flush=True)\n"
        "controller.torque_batch(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", script],
        env={**os.environ, "PVFC_THREADS": setting},
        capture_output=True,
        text=True,
    )
    assert result.stdout == "imported\n"
    assert result.returncode != 0
    assert (
        f"InvalidParameterError: environment variable PVFC_THREADS = {setting!r}; expected a whole number from 1"
        in (result.stderr)
    )


def test_a_good_thread_count_is_read_once_and_used(monkeypatch):
    from pvfc.control import batch

    monkeypatch.setattr(batch, "_THREADS", [])
    monkeypatch.setenv("PVFC_THREADS", "1")
    assert batch.threads() == 1 and batch.THREADS == 1  # the older name still reads it
    monkeypatch.setenv("PVFC_THREADS", "abc")
    assert batch.threads() == 1  # kept: the model pools were built for it
    monkeypatch.setattr(batch, "_THREADS", [])
    with pytest.raises(pvfc.InvalidParameterError, match="PVFC_THREADS = 'abc'"):
        batch.threads()
    with pytest.raises(pvfc.InvalidParameterError, match="PVFC_THREADS = 'abc'"):  # until it is fixed
        batch.threads()


def test_the_first_bad_row_is_named_over_every_array():
    """A NaN in V at row 1 and in Q at row 3: row 1 is named (the docs promise the first)."""
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    Q, V, F = np.zeros((5, 2)), np.zeros((5, 2)), np.zeros(5)
    Q[3, 0], V[1, 1], F[4] = np.nan, np.inf, np.nan
    with pytest.raises(
        pvfc.NonFiniteError, match=r"V has non-finite entries in row 1 \(the first such row\)"
    ):
        torque_batch(controller.law, Q, V, F)
    V[1, 1] = 0.0
    with pytest.raises(pvfc.NonFiniteError, match=r"Q has non-finite entries in row 3 .*Q = \[nan, 0.0\]"):
        torque_batch(controller.law, Q, V, F)
    Q[4, 1] = np.nan
    with pytest.raises(
        pvfc.NonFiniteError, match="Q and flywheel_velocities have non-finite entries in row 3"
    ):
        torque_batch(controller.law, Q, V, np.where(np.arange(5) == 3, np.nan, 0.0))


def test_the_first_row_whose_energy_is_too_low_is_named(rng):
    """Two rows too low for Ē (1 and 3): the error and its ``row`` name row 1."""
    robot = load_robot("scara")
    field = TwoTaskField()
    laws = [pvfc.PVFC(robot, field, energy=energy).law for energy in (20.0, 0.01, 20.0, 0.01)]
    with pytest.raises(pvfc.EnergyTooLowError, match=r"row 1 of the batch") as raised:
        torque_batch(laws, np.zeros((4, 2)), np.zeros((4, 2)), np.zeros(4))
    assert raised.value.row == 1


def test_a_field_that_gives_nan_is_named_at_its_first_row():
    from pvfc.fields import FunctionField

    field = FunctionField(lambda q: np.array([np.nan if q[0] > 0.5 else 1.0, 0.0]))
    controller = pvfc.PVFC(load_robot("scara"), field, energy=20.0)
    Q = np.zeros((4, 2))
    Q[[1, 3], 0] = 1.0
    with pytest.raises(pvfc.NonFiniteError, match=r"field FunctionField gave V = \[nan, 0.0\].* in row 1"):
        torque_batch(controller.law, Q, np.zeros((4, 2)), np.zeros(4))


def test_fortran_ordered_lists_and_integer_inputs_equal_c_ordered_floats(rng):
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    Q, V, F = rng.normal(size=(6, 2)), rng.normal(size=(6, 2)), rng.normal(size=6)
    expected = torque_batch(controller.law, Q, V, F)
    fortran = torque_batch(controller.law, np.asfortranarray(Q), np.asfortranarray(V), F)
    np.testing.assert_array_equal(fortran, expected)
    strided = torque_batch(controller.law, np.repeat(Q, 2, axis=0)[::2], V, F[::1])
    np.testing.assert_array_equal(strided, expected)
    np.testing.assert_array_equal(torque_batch(controller.law, Q.tolist(), V.tolist(), F.tolist()), expected)
    integers = torque_batch(controller.law, np.ones((2, 2), dtype=np.int32), [[1, 0], [0, 1]], [1, 2])
    np.testing.assert_array_equal(
        integers, torque_batch(controller.law, np.ones((2, 2)), np.eye(2), [1.0, 2.0])
    )


def test_a_batch_of_one_and_of_none():
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    q, v = np.array([0.3, -0.2]), np.array([1.0, 0.5])
    one = torque_batch(controller.law, [q], [v], [0.7])
    np.testing.assert_allclose(one[0], controller.torque(q, v, 0.7), rtol=RTOL)
    empty = torque_batch(controller.law, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    assert empty.shape == (0, 3)


@pytest.mark.parametrize(
    ("Q", "V", "F", "error", "words"),
    [
        (
            [[0, "a"], [1, 2]],
            np.zeros((2, 2)),
            np.zeros(2),
            pvfc.InvalidParameterError,
            "Q holds strings such as 'a'",
        ),
        ("abc", np.zeros((2, 2)), np.zeros(2), pvfc.InvalidParameterError, "Q holds strings"),
        (np.zeros((2, 2)), [[0, None], [0, 0]], np.zeros(2), pvfc.InvalidParameterError, "V holds None"),
        (
            np.ones((2, 2), bool),
            np.zeros((2, 2)),
            np.zeros(2),
            pvfc.InvalidParameterError,
            "Q holds booleans",
        ),
        (
            np.zeros((2, 2)),
            np.zeros((2, 2)),
            [True, False],
            pvfc.InvalidParameterError,
            "flywheel_velocities holds booleans",
        ),
        (
            np.ones((2, 2)) * 1j,
            np.zeros((2, 2)),
            np.zeros(2),
            pvfc.InvalidParameterError,
            "Q holds complex numbers",
        ),
        ([[0, 0], [1]], np.zeros((2, 2)), np.zeros(2), pvfc.DimensionError, "Q is not an array of numbers"),
        (np.zeros((2, 2, 1)), np.zeros((2, 2, 1)), np.zeros(2), pvfc.DimensionError, r"Q \(2, 2, 1\)"),
        (np.zeros(2), np.zeros(2), np.zeros(1), pvfc.DimensionError, r"expected \(N, 2\)"),
        (np.zeros((3, 2)), np.zeros((2, 2)), np.zeros(3), pvfc.DimensionError, r"V \(2, 2\)"),
        (
            np.zeros((2, 2)),
            np.zeros((2, 2)),
            np.zeros((2, 1)),
            pvfc.DimensionError,
            r"flywheel_velocities \(2, 1\)",
        ),
        (
            np.zeros((2, 2)),
            np.zeros((2, 2)),
            [1.0, np.inf],
            pvfc.NonFiniteError,
            "flywheel_velocities has non-finite entries in row 1",
        ),
        (
            [[0, 10**400], [0, 0]],
            np.zeros((2, 2)),
            np.zeros(2),
            pvfc.InvalidParameterError,
            "Q: int too large",
        ),
    ],
)
def test_batch_inputs_that_are_not_real_arrays_are_refused_by_name(Q, V, F, error, words):
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    with pytest.raises(error, match=words):
        torque_batch(controller.law, Q, V, F)
    with pytest.raises(error, match=words):
        split_torque_batch(controller.law, Q, V, F)


@pytest.mark.parametrize(
    ("t", "error"),
    [
        (np.nan, pvfc.NonFiniteError),
        (np.inf, pvfc.NonFiniteError),
        ("1", pvfc.InvalidParameterError),
        (None, pvfc.InvalidParameterError),
    ],
)
def test_a_bad_time_is_refused_by_name(t, error):
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    with pytest.raises(error, match=r"^t = "):
        torque_batch(controller.law, np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2), t=t)


@pytest.mark.parametrize(
    ("laws", "words"), [(None, "laws = None"), ("law", "laws = 'law'"), (42, "laws = 42")]
)
def test_laws_that_are_not_laws_are_refused_by_name(laws, words):
    with pytest.raises(pvfc.InvalidParameterError, match=words):
        torque_batch(laws, np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2))
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    with pytest.raises(pvfc.InvalidParameterError, match=r"laws\[1\] is a PVFC; expected a PVFCLaw"):
        torque_batch([controller.law, controller], np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2))


def test_the_batch_flywheels_refuse_a_measurement_of_another_shape():
    """Their settle kernel indexes the held and the measured positions together: shapes first, nothing paid."""
    from pvfc.control.fixed_rate_batch import FixedRateFlywheels

    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    flywheels = FixedRateFlywheels(controller.law, np.ones(3))
    flywheels.step(np.zeros((3, 2)), np.ones((3, 2)), 1e-3)
    with pytest.raises(pvfc.DimensionError, match=r"Q has shape \(2, 2\); the held sample's is \(3, 2\)"):
        flywheels.settle(np.zeros((2, 2)))
    flywheels.settle(np.zeros((3, 2)))  # the held sample is still there to settle
    assert flywheels.samples == 1
