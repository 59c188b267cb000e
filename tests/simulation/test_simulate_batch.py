"""simulate_batch: N lock-step runs equal N sampled simulate() runs, each with its own ledger."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.fields import JointCircleField, TwoTaskField
from pvfc.simulation import JointFriction, PinocchioPlant, simulate, simulate_batch

#: a batch run against simulate's, in q [rad] (the rest at 10×): one RK4 (the plant's kernels), one
#: clock; what differs is the law's products with M and C (RNEA passes against crba and the Coriolis
#: matrix) and ABA's convention (abaInParallel's WORLD, pin.aba's LOCAL), each in the last bits.
#: 48 two-task runs of 2 s differed by at most 4e-15 rad in q, 2.4e-14 J in energy (the tolerance
#: was 1e-12 on the SCARA and 1e-10 on the Panda when the batch had an RK4 of its own)
RUN_TOLERANCE = 3e-14


def assert_runs_equal(batch, single, atol=RUN_TOLERANCE):
    np.testing.assert_allclose(batch.q, single.q, rtol=0, atol=atol)
    np.testing.assert_allclose(batch.v, single.v, rtol=0, atol=10 * atol)
    np.testing.assert_allclose(batch.flywheel_velocity, single.flywheel_velocity, rtol=0, atol=10 * atol)
    np.testing.assert_allclose(batch.energy, single.energy, rtol=1e-12, atol=10 * atol)
    np.testing.assert_allclose(batch.control_work, single.control_work, rtol=0, atol=10 * atol)
    for key in ("coupling", "regulation", "friction_compensation", "gravity_compensation", "discretization"):
        assert batch.meta["energy_report"][key] == pytest.approx(
            single.meta["energy_report"][key], abs=10 * atol
        )


def test_initial_conditions_in_lock_step_equal_serial_runs(rng):
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1)
    Q0, V0, F0 = rng.uniform(-3, 3, size=(6, 2)), rng.normal(size=(6, 2)), rng.normal(size=6)
    F0[0] = 0.0  # a flywheel at rest starts on credit: the batch books it as the single run does
    batch = simulate_batch(controller, Q0, V0, 2.0, flywheel_velocities=F0, progress=False)
    for run, q0, v0, vF0 in zip(batch, Q0, V0, F0, strict=True):
        single = simulate(controller, q0, v0, 2.0, flywheel_velocity=vF0, mode="sampled", progress=False)
        assert_runs_equal(run, single)
        assert abs(run.meta["energy_report"]["coupling"]) < 1e-12  # lossless, run by run


def test_a_batch_of_one_is_the_single_run():
    """Pinocchio's batch algorithms return a vector for one state: the batch path reshapes it."""
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0, gamma=0.1)
    (run,) = simulate_batch(
        controller, [[0.3, 0.1]], [[1.0, 0.0]], 0.5, flywheel_velocities=[1.0], progress=False
    )
    single = simulate(
        controller, [0.3, 0.1], [1.0, 0.0], 0.5, flywheel_velocity=1.0, mode="sampled", progress=False
    )
    assert_runs_equal(run, single)
    np.testing.assert_allclose(
        controller.torque_batch([[0.3, 0.1]], [[1.0, 0.0]], [1.0])[0],
        controller.torque([0.3, 0.1], [1.0, 0.0], 1.0),
    )


@pytest.mark.parametrize(
    ("duration", "output_rate", "times"),
    [(0.505, 100.0, [0.49, 0.5, 0.505]), (0.05, 1e-310, [0.0, 0.05]), (0.0123, 100.0, [0.0, 0.01, 0.012])],
)
def test_the_batch_records_on_simulates_clock(duration, output_rate, times):
    """Its end off the output grid recorded, an output rate below one sample a run the first and last only."""
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0, gamma=0.1)
    (run,) = simulate_batch(
        controller, [[0.3, 0.1]], [[1.0, 0.0]], duration, output_rate=output_rate, flywheel_velocities=[1.0],
        progress=False,
    )  # fmt: skip
    single = simulate(
        controller, [0.3, 0.1], [1.0, 0.0], duration, output_rate=output_rate, flywheel_velocity=1.0,
        mode="sampled", progress=False,
    )  # fmt: skip
    np.testing.assert_allclose(run.t[-len(times) :], times, rtol=1e-12)
    np.testing.assert_array_equal(run.t, single.t)
    assert_runs_equal(run, single)


def test_the_batch_flywheels_give_copies_and_copy_whole():
    """Their state is updated in place by a kernel: what they hand out must not move afterwards, nor a deep copy drift."""
    import copy

    from pvfc.control.fixed_rate_batch import FixedRateFlywheels

    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0, gamma=0.1)
    flywheels = FixedRateFlywheels(controller.law, np.array([1.0, 2.0]))
    Q, V = np.array([[0.3, 0.1], [1.0, -0.5]]), np.array([[1.0, 0.0], [0.5, 2.0]])
    flywheels.step(Q, V, 1e-3)
    kept = flywheels.velocity
    twin = copy.deepcopy(flywheels)
    flywheels.step(Q + 1e-3 * V, V, 1e-3)
    twin.step(Q + 1e-3 * V, V, 1e-3)
    np.testing.assert_array_equal(kept, [1.0, 2.0])  # settled only at the second step: unchanged, and a copy
    assert not np.array_equal(flywheels.velocity, kept)
    np.testing.assert_array_equal(twin.velocity, flywheels.velocity)


def test_parameter_sets_on_a_panda_with_gravity_friction_and_limits(rng):
    robot = load_robot("panda")
    field = JointCircleField(
        dimension=7, joints=(1, 3), center=(0.3, -1.8), radius=0.3, rest=[0.0, 0.0, 1.6, 0.8, 0.0]
    )
    settings = [
        dict(energy=e, gamma=g, speed_gain=d)
        for e, g, d in ((8.0, 2.0, 0.0), (12.0, 1.0, 0.5), (20.0, 0.5, 1.0))
    ]
    controllers = [
        pvfc.PVFC(
            robot, field, friction_compensation=[0.3] * 7, friction_smoothing=0.05, torque_limit="urdf", **s
        )
        for s in settings
    ]
    plant = PinocchioPlant(robot, JointFriction(coulomb=[0.5] * 7, viscous=[0.1] * 7, smoothing=0.05))
    q0 = np.array([0.0, 0.6, 0.0, -1.8, 0.0, 1.6, 0.8])
    Q0, V0 = np.tile(q0, (3, 1)), 0.1 * rng.normal(size=(3, 7))
    F0 = np.array([c.flywheel_velocity_on_field(q0) for c in controllers])
    batch = simulate_batch(
        controllers, Q0, V0, 0.5, flywheel_velocities=F0, plant=plant, plant_substeps=2, progress=False
    )
    for run, controller, v0, vF0 in zip(batch, controllers, V0, F0, strict=True):
        single = simulate(
            controller,
            q0,
            v0,
            0.5,
            flywheel_velocity=vF0,
            plant=plant,
            mode="sampled",
            plant_substeps=2,
            progress=False,
        )
        assert_runs_equal(run, single)


def test_batch_refuses_what_it_cannot_run():
    robot = load_robot("scara")
    explicit = pvfc.PVFC(robot, TwoTaskField(), energy=20.0, flywheel_update="explicit")
    with pytest.raises(pvfc.InvalidParameterError, match="energy-consistent flywheel update only"):
        simulate_batch(explicit, np.zeros((2, 2)), np.zeros((2, 2)), 0.1)
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0)
    with pytest.raises(pvfc.DimensionError, match=r"expected \(N, 2\)"):
        simulate_batch(controller, np.zeros((2, 3)), np.zeros((2, 3)), 0.1)
    other_field = pvfc.PVFC(robot, JointCircleField(), energy=20.0)
    with pytest.raises(pvfc.InvalidParameterError, match="differs from controller 0"):
        simulate_batch([controller, other_field], np.zeros((2, 2)), np.zeros((2, 2)), 0.1)
    with pytest.raises(pvfc.InvalidParameterError, match="shorter than one control period"):
        simulate_batch(controller, np.zeros((2, 2)), np.zeros((2, 2)), 1e-4)


@pytest.mark.parametrize("option", [{"actuation_delay": 2}, {"actuation_lag": 0.01}])
def test_batch_refuses_delay_or_lag_aware_controllers(option):
    """The batch flywheels pay each command as computed: a delay- or lag-aware payment would be lost."""
    robot = load_robot("scara")
    field = TwoTaskField()
    plain, aware = (pvfc.PVFC(robot, field, energy=20.0, **extra) for extra in ({}, option))
    with pytest.raises(pvfc.InvalidParameterError, match="controller 1 has actuation_delay"):
        simulate_batch([plain, aware], np.zeros((2, 2)), np.zeros((2, 2)), 0.1)


def test_batch_refuses_a_plant_it_would_not_step():
    """It integrates the model with abaInParallel: a hardware or MuJoCo plant's own physics would be dropped."""
    from pvfc.simulation import HardwarePlant, Sensing

    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0)
    plants = [(HardwarePlant.around(PinocchioPlant(robot), Sensing(position_noise=1e-3)), "HardwarePlant")]
    try:
        from pvfc.simulation.mujoco_plant import MuJoCoPlant

        plants.append((MuJoCoPlant(robot), "MuJoCoPlant"))
    except ImportError:  # mujoco is an extra: the hardware plant is refused all the same
        pass
    for plant, name in plants:
        with pytest.raises(pvfc.InvalidParameterError, match=f"plant is a {name}; .* takes a PinocchioPlant"):
            simulate_batch(controller, np.zeros((2, 2)), np.zeros((2, 2)), 0.1, plant=plant)


def test_fortran_ordered_and_list_initial_states_equal_c_ordered_ones(rng):
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    Q0, V0 = rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    expected = simulate_batch(controller, Q0, V0, 0.02, progress=False)
    for q0, v0 in ((np.asfortranarray(Q0), np.asfortranarray(V0)), (Q0.tolist(), V0.tolist())):
        runs = simulate_batch(controller, q0, v0, 0.02, progress=False)
        for run, reference in zip(runs, expected, strict=True):
            np.testing.assert_array_equal(run.q, reference.q)
            np.testing.assert_array_equal(run.energy, reference.energy)
    untouched = np.asfortranarray(Q0)
    simulate_batch(controller, untouched, V0, 0.02, progress=False)
    np.testing.assert_array_equal(untouched, Q0)  # the caller's array is not the state it advances


def test_no_run_gives_no_result_once_every_argument_is_checked():
    """N = 0 with one controller: an empty list (as torque_batch's empty (0, n + 1)), not a reshape error."""
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    assert simulate_batch(controller, np.zeros((0, 2)), np.zeros((0, 2)), 0.1, progress=False) == []
    with pytest.raises(pvfc.InvalidParameterError, match="duration = -1"):
        simulate_batch(controller, np.zeros((0, 2)), np.zeros((0, 2)), -1.0)
    with pytest.raises(pvfc.DimensionError, match=r"expected \(N, 2\)"):
        simulate_batch(controller, np.zeros((0, 3)), np.zeros((0, 3)), 0.1)


def test_numpy_integers_count_and_bools_do_not():
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    Q0, V0 = np.zeros((2, 2)), np.ones((2, 2))
    runs = simulate_batch(controller, Q0, V0, 0.01, plant_substeps=np.int64(2), progress=False)
    assert runs[0].meta["plant_substeps"] == 2 and type(runs[0].meta["plant_substeps"]) is int
    for bad in (True, np.True_, 2.5, "2", 0, 10**400):
        with pytest.raises(
            pvfc.InvalidParameterError, match="plant_substeps = .*; expected a whole number from 1"
        ):
            simulate_batch(controller, Q0, V0, 0.01, plant_substeps=bad)


@pytest.mark.parametrize(
    ("arguments", "error", "words"),
    [
        (
            {"Q0": [[0, np.nan], [0, 0], [np.nan, 0]]},
            pvfc.NonFiniteError,
            r"Q0 has non-finite entries in row 0",
        ),
        ({"V0": [[0, 0], [0, 0], [np.inf, 0]]}, pvfc.NonFiniteError, r"V0 has non-finite entries in row 2"),
        (
            {"flywheel_velocities": [0, np.inf, np.nan]},
            pvfc.NonFiniteError,
            "flywheel_velocities has non-finite entries in row 1",
        ),
        (
            {"flywheel_velocities": np.nan},
            pvfc.NonFiniteError,
            "flywheel_velocities has non-finite entries in row 0",
        ),
        (
            {"flywheel_velocities": [1.0, 2.0]},
            pvfc.DimensionError,
            r"flywheel_velocities has shape \(2,\); expected a number or \(3,\)",
        ),
        (
            {"flywheel_velocities": "fast"},
            pvfc.InvalidParameterError,
            "flywheel_velocities holds strings such as 'fast'",
        ),
        ({"Q0": "abc"}, pvfc.InvalidParameterError, "Q0 holds strings"),
        ({"Q0": [[0, None], [0, 0], [0, 0]]}, pvfc.InvalidParameterError, "Q0 holds None"),
        ({"Q0": np.ones((3, 2), bool)}, pvfc.InvalidParameterError, "Q0 holds booleans"),
        ({"Q0": np.zeros((3, 2)) + 0j}, pvfc.InvalidParameterError, "Q0 holds complex numbers"),
        ({"Q0": [[0, 0], [0], [0, 0]]}, pvfc.DimensionError, "Q0 is not an array of numbers"),
        ({"Q0": np.zeros((3, 2, 1))}, pvfc.DimensionError, r"Q0 \(3, 2, 1\)"),
        ({"V0": np.zeros((2, 2))}, pvfc.DimensionError, r"V0 \(2, 2\)"),
        ({"duration": 0.0}, pvfc.InvalidParameterError, "duration = 0"),
        ({"duration": -1.0}, pvfc.InvalidParameterError, "duration = -1"),
        ({"duration": np.nan}, pvfc.NonFiniteError, "duration = nan"),
        ({"duration": "1"}, pvfc.InvalidParameterError, "duration = '1'"),
        ({"control_rate": 0.0}, pvfc.InvalidParameterError, "control_rate = 0"),
        ({"control_rate": -1e3}, pvfc.InvalidParameterError, "control_rate = -1000"),
        ({"output_rate": np.inf}, pvfc.NonFiniteError, "output_rate = inf"),
        ({"plant": 0}, pvfc.InvalidParameterError, "plant is a int"),
        ({"progress": "yes"}, pvfc.InvalidParameterError, "progress = 'yes'"),
        ({"duration": 1e300}, pvfc.InvalidParameterError, "GiB, more than this machine's"),
        ({"plant_substeps": 10**6}, pvfc.InvalidParameterError, "from 1 to 10000"),
    ],
)
def test_bad_batch_arguments_are_refused_by_name(arguments, error, words):
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    given = {"Q0": np.zeros((3, 2)), "V0": np.ones((3, 2)), "duration": 0.01, **arguments}
    Q0, V0, duration = given.pop("Q0"), given.pop("V0"), given.pop("duration")
    with pytest.raises(error, match=words):
        simulate_batch(controller, Q0, V0, duration, **given)


def test_a_huge_batch_is_refused_before_any_array_is_made():
    controller = pvfc.PVFC(load_robot("scara"), TwoTaskField(), energy=20.0)
    with pytest.raises(pvfc.InvalidParameterError, match=r"10\d* runs of .* GiB"):
        simulate_batch(
            controller,
            np.broadcast_to(np.zeros(2), (10**9, 2)),
            np.broadcast_to(np.zeros(2), (10**9, 2)),
            1.0,
        )
