"""β (eq. 34) and the contour figures are computed from a result; a plant declares whether it delays the torque."""

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.control import StaticController
from pvfc.fields import JointCircleField
from pvfc.simulation import HardwarePlant, PinocchioPlant, simulate
from pvfc.simulation.result import beta, contour_figures, judged


class _Still(StaticController):
    """No torque at all, and nothing declared to judge a run by."""

    def __init__(self, robot):
        self.robot = robot

    def torque(self, q, v, t=0.0):
        return np.zeros(self.robot.nv)


@pytest.fixture(scope="module")
def two_task_pvfc():
    """PVFC on the two-link arm around a joint-space circle: a controller with Ē and a contour."""
    return pvfc.PVFC(load_robot("scara"), JointCircleField(normal_gain=3.0), energy=5.0, gamma=1.0)


def test_beta_is_the_square_root_of_energy_over_target():
    energy = np.array([0.0, 1.0, 4.0, 9.0])
    assert np.array_equal(beta(energy, 4.0), np.sqrt(energy / 4.0))
    assert np.isnan(beta(energy, None)).all() and beta(energy, None).shape == (4,)
    assert np.isnan(beta(energy, 0.0)).all()


def test_judged_result_equals_the_runs_own(two_task_pvfc):
    controller = two_task_pvfc
    run = simulate(controller, [0.3, -0.2], [0.0, 0.0], 0.2, mode="sampled", output_rate=100.0)
    assert np.array_equal(run.beta, np.sqrt(run.energy / controller.energy))
    again = judged(run, target_energy=None, contour=None)
    assert again is run and np.isnan(run.beta).all() and run.contour_error is None
    error, speed = contour_figures(controller.contour, run.q, run.v)
    assert controller.contour is not None
    assert np.array_equal(error, controller.contour.contour_error(run.q))
    assert np.array_equal(speed, controller.contour.contouring_speed(run.q, run.v))
    assert contour_figures(None, run.q, run.v) == (None, None)


def test_a_controller_without_energy_or_contour_runs_and_gets_nan_beta(two_task_pvfc):
    robot = two_task_pvfc.robot
    run = simulate(_Still(robot), [0.3, -0.2], [0.0, 0.0], 0.05, mode="sampled")
    assert np.isnan(run.beta).all() and run.contour_error is None and run.contouring_speed is None


def test_the_plant_declares_whether_it_delays_the_torque(two_task_pvfc):
    plant = PinocchioPlant(two_task_pvfc.robot)
    assert plant.delays_torque is False
    assert HardwarePlant.around(plant).delays_torque is True
    window = pvfc.simulation.ForceWindow(0.0, 0.01, (0.1, 0.0))
    with pytest.raises(pvfc.InvalidParameterError, match="force windows on a HardwarePlant"):
        simulate(two_task_pvfc, [0.3, -0.2], [0, 0], 0.05, mode="sampled",
                 plant=HardwarePlant.around(plant), forces=[window])  # fmt: skip
