"""The actuator lag, integrated exactly within each substep, and the aware payment against it.

The drive's lag dτ/dt = (c − τ)/T with the (delayed) command c held over each control sample has
the zero-order-hold solution τ(t) = c + (τ₀ − c)e^{−t/T}; each substep holds its exact mean
(``Actuation(lag_hold="substep")``, the default), or the drive holds the mean over the whole
sample (``lag_hold="sample"``). The runs are Section VI's contour-speed setting at 3 rad/s with a 3 ms lag,
shortened to 1.5 s; the same 12 s runs are in docs/hardware.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest
from conftest import load_robot

import pvfc
from pvfc.control.fixed_rate import lag_response
from pvfc.experiments.section_vi import SECTION_VI, ContourRig
from pvfc.simulation import Actuation, HardwarePlant, PinocchioPlant
from pvfc.simulation import hardware as hardware_module
from pvfc.simulation.hardware import LAG_HOLDS

LAG = 3e-3
# the payment is exact to rounding where the plant holds what it pays for (found ≤ 4e-13 J over 12 s)
EXACT = 1e-9


def lag_run(substeps, *, aware, rate=1000.0, duration=1.5, lag_hold="substep"):
    """PVFC at ω_d = 3 rad/s on Section VI's arm with a 3 ms lag; the energy report."""
    actuation = Actuation(lag=LAG, lag_hold=lag_hold)
    setting = replace(SECTION_VI, actuation=actuation, delay_aware=aware, control_rate=rate)
    rig = ContourRig(pvfc.robots.scara(), "arm", "sampled", duration, setting)
    return rig.regulated_run("pvfc", 3.0, plant_substeps=substeps).meta["energy_report"]


def simpson_mean(values):
    """The mean over an interval of samples on an even number of equal steps (axis 0), by Simpson's rule."""
    weights = np.ones(values.shape[0])
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    return np.tensordot(weights, values, axes=1) / (3.0 * (values.shape[0] - 1))


@pytest.fixture(params=LAG_HOLDS)
def lag_hold(request):
    return request.param


def test_the_lag_response_is_the_exact_mean_and_end_of_the_exponential():
    """lag_response against a quadrature of τ(t) = c + (τ₀ − c)e^{−t/T}, from h ≪ T to h ≫ T."""
    assert lag_response(1.0, 1e6)[1] == pytest.approx(1e-6, rel=1e-15)  # h ≫ T: T/h, the exponential gone
    assert lag_response(1.0, 1e-300) == (1.0, 1.0)  # h ≪ T: nothing moves, and no 0/0
    for h_over_T in (1e-12, 1e-6, 0.01, 1.0 / 3.0, 1.0, 30.0):
        T, h = 2e-3, 2e-3 * h_over_T
        decay, mean = lag_response(T, h)
        t = np.linspace(0.0, h, 20001)
        samples = np.exp(-t / T)  # (τ − c)/(τ₀ − c)
        assert decay == pytest.approx(math.exp(-h_over_T), rel=1e-15)
        assert mean == pytest.approx(simpson_mean(samples), rel=1e-10)
        assert 0.0 <= decay <= mean <= 1.0


@dataclass(frozen=True)
class RecordingPlant(PinocchioPlant):
    """A Pinocchio plant that records each torque it is stepped with (the wrapper's substeps)."""

    def step(self, q, v, tau, dt, substeps=1):
        self._log().append((np.array(tau, dtype=float), dt, substeps))
        return super().step(q, v, tau, dt, substeps)

    def _log(self):
        log = self.__dict__.get("_recorded")
        if log is None:
            log = []
            object.__setattr__(self, "_recorded", log)
        return log


def exact_means(commands, T, dt, substeps):
    """Each substep's mean of the continuous lag under the commands held over each sample (an oracle).

    Integrates dτ/dt = (c − τ)/T by the exponential's values on a fine grid, not by lag_response.
    """
    means, state = [], np.zeros_like(commands[0])
    h = dt / substeps
    for c in commands:
        for j in range(substeps):
            t = np.linspace(j * h, (j + 1) * h, 4001)[:, None]
            values = c + (state - c) * np.exp(-t / T)
            means.append(simpson_mean(values))
        state = c + (state - c) * math.exp(-dt / T)
    return np.array(means)


@pytest.mark.parametrize("substeps", [1, 5, 20])
def test_each_substep_holds_the_lags_exact_mean(substeps, lag_hold):
    """The torque the wrapped plant is given, substep by substep, against the continuous lag's means.

    A decay applied per sample instead of per substep (or the end-of-substep value held) fails it.
    """
    robot = load_robot("scara")
    T, dt = LAG, 1e-3
    inner = RecordingPlant(robot)
    plant = HardwarePlant.around(inner, actuation=Actuation(lag=T, delay_samples=1, lag_hold=lag_hold))
    commands = [np.array([2.0, -1.0]), np.array([0.5, 3.0]), np.array([-4.0, 0.0]), np.array([1.0, 1.0])]
    q, v = np.array([0.3, -0.2]), np.array([1.0, 0.5])
    for tau in commands:
        q, v, _, _ = plant.step(q, v, tau, dt, substeps)
    applied = np.array([tau for tau, _, _ in inner._log()])
    assert applied.shape == (len(commands) * substeps, 2)
    delayed = [np.zeros(2), *commands[:-1]]  # one sample of delay: the drives hold zero first
    expected = exact_means(delayed, T, dt, substeps)
    if lag_hold == "sample":  # the sample's mean, over every substep of it
        expected = np.repeat(exact_means(delayed, T, dt, 1), substeps, axis=0)
    np.testing.assert_allclose(applied, expected, rtol=1e-9, atol=1e-12)
    # the lag's state is the response at the sample's end, whatever the substeps
    state = np.zeros(2)
    for c in delayed:
        state = c + (state - c) * math.exp(-dt / T)
    np.testing.assert_allclose(plant._state["applied"], state, rtol=1e-12)


def test_the_lag_energy_converges_with_substeps():
    """The lag's energy: second order in the substep (|E5 − E20| ≈ |E1 − E20|/25), and E1 already close.

    Holding each substep's end value instead (the lag acting as T − h/2) put E1 15 % below E20.
    """
    energy = {substeps: lag_run(substeps, aware=False)["effect_lag"] for substeps in (1, 5, 20)}
    assert energy[20] > 0.1  # the lag does put energy in
    assert 0.0 < abs(energy[5] - energy[20]) < abs(energy[1] - energy[20]) / 10
    assert abs(energy[1] - energy[20]) < 1e-3 * energy[20]


@pytest.mark.parametrize("substeps", [1, 5, 20])
def test_the_aware_payment_cancels_what_a_sample_held_drive_applies(substeps):
    """With the drive's output held over the sample (lag_hold = "sample") the payment is exact at any substeps."""
    report = lag_run(substeps, aware=True, lag_hold="sample")
    assert report["effect_lag"] > 0.1
    assert abs(report["plant_clipping"]) <= EXACT  # the energy beyond the ledger


def test_against_the_continuous_lag_the_payment_misses_only_a_second_order_covariance():
    """lag_hold = "substep" (the default): exact at one substep; above it the within-sample covariance
    of torque and velocity, which no payment on the sampled positions sees, is left: small, ∝ dt²."""
    assert Actuation(lag=LAG).lag_hold == "substep"
    one = lag_run(1, aware=True)
    assert abs(one["plant_clipping"]) <= EXACT
    left = lag_run(5, aware=True)
    paid = -left["effect_payment"]
    assert paid > 0.1 and abs(left["plant_clipping"]) < 1e-3 * paid  # 1.2e-5 J of 0.25 J here
    assert abs(left["plant_clipping"]) > EXACT  # honest: it is there
    halved = lag_run(5, aware=True, rate=2000.0)  # half the period: a quarter of the residual
    assert 3.0 < left["plant_clipping"] / halved["plant_clipping"] < 5.3


def test_the_lag_model_is_the_actuations_own_and_no_module_setting():
    """Two plants in one process hold their lag differently: the choice is a field, not a global."""
    assert not hasattr(hardware_module, "LAG_HOLD")
    robot = load_robot("scara")
    plants = {
        hold: HardwarePlant.around(RecordingPlant(robot), actuation=Actuation(lag=LAG, lag_hold=hold))
        for hold in LAG_HOLDS
    }
    q, v, tau = np.array([0.3, -0.2]), np.array([1.0, 0.5]), np.array([2.0, -1.0])
    for plant in plants.values():
        plant.step(q, v, tau, 1e-3, 4)
    held = np.array([torque for torque, _, _ in plants["sample"].plant._log()])
    moving = np.array([torque for torque, _, _ in plants["substep"].plant._log()])
    np.testing.assert_array_equal(held, np.repeat(held[:1], 4, axis=0))  # one value over the sample
    assert np.all(np.abs(np.diff(moving, axis=0)) > 0.0)  # each substep its own mean
    np.testing.assert_allclose(moving.mean(axis=0), held[0], rtol=1e-12)  # the same mean over the sample


@pytest.mark.parametrize(
    "value", ["Sample", "substeps", "", None, 1, True, ("substep",), ["sample"], b"sample", float("nan")]
)
def test_a_lag_hold_that_is_not_a_known_model_is_refused_by_name(value):
    with pytest.raises(
        pvfc.errors.InvalidParameterError, match=r"^lag_hold = .*expected one of 'substep', 'sample'"
    ):
        Actuation(lag=LAG, lag_hold=value)
