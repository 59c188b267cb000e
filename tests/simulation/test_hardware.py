"""Hardware effects, each alone on a case whose outcome is known, and the energy report with them all."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.fields import JointCircleField, TwoTaskField
from pvfc.simulation import Actuation, HardwarePlant, PinocchioPlant, Sensing, simulate
from pvfc.simulation.energy_report import REPORT_LINES


def two_task_run(plant=None, duration=2.0, **options):
    robot = load_robot("scara")
    controller = pvfc.PVFC(robot, TwoTaskField(), energy=20.0, gamma=0.1)
    return simulate(
        controller, [np.pi, 0.0], [3.0, 0.5], duration, mode="sampled", plant=plant, progress=False, **options
    )


@pytest.mark.parametrize("substeps", [1, 3])
def test_with_every_effect_off_the_trajectory_is_the_plants(substeps):
    robot = load_robot("scara")
    plain = two_task_run(PinocchioPlant(robot), plant_substeps=substeps)
    wrapped = two_task_run(HardwarePlant.around(PinocchioPlant(robot)), plant_substeps=substeps)
    np.testing.assert_array_equal(wrapped.q, plain.q)
    np.testing.assert_array_equal(wrapped.energy, plain.energy)
    np.testing.assert_array_equal(wrapped.control_work, plain.control_work)


def test_encoder_quantization_rounds_to_the_count():
    robot = load_robot("scara")
    plant = HardwarePlant.around(PinocchioPlant(robot), Sensing(counts_per_revolution=4096))
    step = 2 * math.pi / 4096
    q = np.array([0.1234567, -2.0000001])
    measured, _ = plant.measure(q, np.zeros(2), 1e-3)
    np.testing.assert_allclose(measured / step, np.round(measured / step), atol=1e-9)
    assert np.all(np.abs(measured - q) <= 0.5 * step + 1e-15)


def test_the_velocity_filter_lags_by_its_time_constant():
    """A ramp q = ct through backward difference + first-order low-pass at f_c: v → c, with lag 1/(2πf_c)."""
    robot = load_robot("scara")
    cutoff, dt, c = 20.0, 1e-3, 2.0
    plant = HardwarePlant.around(PinocchioPlant(robot), Sensing(velocity_cutoff=cutoff))
    estimates = [plant.measure(np.array([c * k * dt, 0.0]), np.zeros(2), dt)[1][0] for k in range(2000)]
    assert estimates[-1] == pytest.approx(c, rel=1e-9)
    # the step response of the discretized first order: after one time constant, 1 − e^{-1} of the way
    tau = 1.0 / (2 * math.pi * cutoff)
    k = int(round(tau / dt))  # sample 0 sees no difference yet: k filter updates by sample k
    assert estimates[k] == pytest.approx(c * (1 - math.exp(-1.0)), rel=0.05)


def test_a_delay_of_k_samples_applies_the_torque_k_periods_later():
    robot = load_robot("scara")
    plant = HardwarePlant.around(PinocchioPlant(robot), actuation=Actuation(delay_samples=3))
    q, v = np.zeros(2), np.zeros(2)
    moved = []
    for k in range(6):
        q_next, v, _, work = plant.step(q, v, np.array([1.0 if k == 0 else 0.0, 0.0]), 1e-3, 1)
        moved.append(bool(np.any(v != 0.0)))
        q = q_next
    assert moved == [False, False, False, True, True, True]  # the pulse of sample 0 arrives at sample 3


def test_the_actuator_lag_reaches_one_minus_1_over_e_at_its_time_constant():
    robot = load_robot("scara")
    lag = 0.02
    plant = HardwarePlant.around(PinocchioPlant(robot), actuation=Actuation(lag=lag))
    q, v, dt = np.zeros(2), np.zeros(2), 1e-3
    for _ in range(int(round(lag / dt))):
        q, v, _, _ = plant.step(q, v, np.array([2.0, 0.0]), dt, 1)
    assert plant._state["applied"][0] == pytest.approx(2.0 * (1 - math.exp(-1.0)), rel=1e-9)


def test_torque_quantization_and_ripple():
    robot = load_robot("scara")
    quantized = HardwarePlant.around(PinocchioPlant(robot), actuation=Actuation(torque_step=0.1))
    _, _, _, work = quantized.step(np.zeros(2), np.array([1.0, 0.0]), np.array([0.234, 0.0]), 1e-3, 1)
    plain_q, *_ = PinocchioPlant(robot).step(np.zeros(2), np.array([1.0, 0.0]), np.array([0.2, 0.0]), 1e-3, 1)
    assert work == pytest.approx(0.2 * plain_q[0], rel=1e-12)  # 0.234 N·m applied as 0.2
    ripple = HardwarePlant.around(PinocchioPlant(robot), actuation=Actuation(ripple=0.5, ripple_periods=8))
    q = np.array([math.pi / 16, 0.0])  # sin(8q) = 1 on joint 1
    _, _, _, work = ripple.step(q, np.array([1.0, 0.0]), np.zeros(2), 1e-3, 1)
    moved, *_ = PinocchioPlant(robot).step(q, np.array([1.0, 0.0]), np.array([0.5, 0.0]), 1e-3, 1)
    assert work == pytest.approx(0.5 * (moved[0] - q[0]), rel=1e-12)


def test_the_energy_report_adds_up_with_every_effect_on():
    """k̄'s change splits into the report's entries; the plant line holds what the controller could not see."""
    robot = load_robot("scara")
    plant = HardwarePlant.around(
        PinocchioPlant(robot.with_payload(0.5, (0.3, 0.0, 0.0)), torque_limit=tuple(robot.effort_limit)),
        Sensing(
            counts_per_revolution=2**16,
            velocity_cutoff=100.0,
            position_noise=1e-5,
            velocity_noise=1e-3,
            seed=3,
        ),
        Actuation(delay_samples=1, lag=0.002, torque_step=0.01, ripple=0.05),
    )
    controller = pvfc.PVFC(
        robot, JointCircleField(normal_gain=3.0), energy=5.0, gamma=1.0, speed_gain=0.5, desired_speed=2.0
    )
    result = simulate(
        controller,
        [1.0, 0.0],
        [0.0, 0.0],
        3.0,
        flywheel_velocity=2.0,
        mode="sampled",
        plant=plant,
        progress=False,
    )
    report = result.meta["energy_report"]
    parts = [key for key in REPORT_LINES if key != "kinetic_energy_change"]  # the effect_ keys split one
    assert sum(report[key] for key in parts) == pytest.approx(report["kinetic_energy_change"], abs=1e-12)
    assert abs(report["coupling"]) < 1e-9  # the ledger, on measured positions, sees a lossless coupling
    assert (
        abs(report["plant_clipping"]) > 1e-4
    )  # what delay, lag and quantization did, seen only by the plant
    assert np.abs(result.contour_error[result.t > 2.0]).max() < 0.1  # and the arm still follows the circle


def test_bad_effect_settings_are_refused():
    with pytest.raises(pvfc.InvalidParameterError, match="delay_samples = -1"):
        Actuation(delay_samples=-1)
    with pytest.raises(pvfc.InvalidParameterError, match="velocity_cutoff = 0"):
        Sensing(velocity_cutoff=0)
    with pytest.raises(pvfc.InvalidParameterError, match="force windows on a HardwarePlant"):
        two_task_run(
            HardwarePlant.around(PinocchioPlant(load_robot("scara"))),
            forces=[pvfc.simulation.push(0.5, [1.0, 0.0])],
        )


def test_the_hardware_setting_reaches_the_plant_and_the_cli(tmp_path):
    from conftest import pvfc_command

    from pvfc.experiments.section_vi import HARDWARE, SECTION_VI, make_plant

    robot = load_robot("scara")
    assert isinstance(make_plant(robot, "arm", HARDWARE), HardwarePlant)
    assert isinstance(make_plant(robot, "arm", SECTION_VI), PinocchioPlant)
    result = pvfc_command(
        "run", "outage", "--setting", "hardware", "--no-plot", "--no-progress", cwd=tmp_path
    )
    assert result.returncode == 0, result.stderr
    assert "hardware effects: 131072 counts/rev, 50 Hz velocity filter, delay 1 sample" in result.stdout
    with np.load(tmp_path / "pvfc-out" / "outage.npz") as data:
        meta = json.loads(str(data["meta"]))
    # outputs are ordinary files, readable as the umask allows (not mkstemp's private 0600)
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "pvfc-out" / "outage.npz").stat().st_mode & 0o777 == 0o666 & ~umask
    assert meta["setting"]["actuation"]["delay_samples"] == HARDWARE.actuation.delay_samples
    refused = pvfc_command("run", "two-task", "--setting", "hardware", "--no-progress", cwd=tmp_path)
    assert refused.returncode == 2 and "does not take --setting" in refused.stderr


@pytest.mark.parametrize(("delay", "lag"), [(1, 0.0), (3, 0.0), (1, 5e-4), (0, 2e-3)])
def test_a_delay_and_lag_aware_payment_makes_them_lossless(delay, lag):
    """The flywheel pays for the torque the actuators really apply: delayed d samples, then lagged."""
    robot = load_robot("scara")
    created = {}
    for aware in (False, True):
        plant = HardwarePlant.around(PinocchioPlant(robot), actuation=Actuation(delay_samples=delay, lag=lag))
        controller = pvfc.PVFC(
            robot,
            JointCircleField(normal_gain=3.0),
            energy=5.0,
            gamma=1.0,
            actuation_delay=delay if aware else 0,
            actuation_lag=lag if aware else 0.0,
        )
        result = simulate(
            controller,
            [1.0, 0.0],
            [0.0, 0.0],
            4.0,
            flywheel_velocity=2.5,
            mode="sampled",
            plant=plant,
            progress=False,
        )
        created[aware] = result.energy[-1] - result.energy[0]  # no friction, no forces: the coupling alone
    assert abs(created[False]) > 1e-3  # the plain payment lets the delay or lag create energy
    assert abs(created[True]) < 1e-9  # paid for the applied torque: lossless to rounding
