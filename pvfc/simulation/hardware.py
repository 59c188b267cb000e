"""Hardware effects around any plant: what the sensors give the controller, what the actuators give the robot.

[`HardwarePlant`][pvfc.simulation.HardwarePlant] wraps a [`Plant`][pvfc.simulation.Plant] (Pinocchio or
MuJoCo) with

- [`Sensing`][pvfc.simulation.Sensing]: encoder quantization, a velocity estimate (backward difference of the
  measured positions through a first-order low-pass), position and velocity noise (seeded);
- [`Actuation`][pvfc.simulation.Actuation]: a computation delay of whole samples, a first-order actuator lag,
  torque quantization, and a position-dependent torque ripple, as direct-drive motors have.

Each effect is off by default, and a HardwarePlant with every effect off gives the wrapped plant's
trajectories exactly. The controller sees only
[`HardwarePlant.measure`][pvfc.simulation.hardware.HardwarePlant.measure]; the energy the actuators really
deliver, ``∫τ_appliedᵀq̇ dt``, is reported by
[`HardwarePlant.step`][pvfc.simulation.hardware.HardwarePlant.step], so the simulator's energy balance uses
the true torque and the true motion, not the controller's view. An unmodelled payload is a change of the
plant's model: [`pvfc.Robot.with_payload`][pvfc.model.robot.Robot.with_payload].

What the controller's ledger cannot see, ``Σ τ_appliedᵀΔq − Σ τ_paidᵀΔq_m``, is split by effect
in [`HardwarePlant.effect_work`][pvfc.simulation.hardware.HardwarePlant.effect_work] (the energy report's
``effect_*`` entries). Per sample the wrapper runs a few compiled kernels with the arithmetic of the numpy
expressions they replaced, and draws its noise a block of samples at a time (the same stream), so a run's
trajectory is the same to the bit. The actuator lag is the zero-order-hold solution of its first-order
response, each substep holding its exact mean there
([`pvfc.control.fixed_rate.lag_response`][pvfc.control.fixed_rate.lag_response]), or each control sample
holding the mean over the sample (``Actuation(lag_hold="sample")``).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..arguments import brief, finite_number, positive_integer
from ..control.fixed_rate import MAX_DELAY_SAMPLES, lag_response
from ..errors import InvalidParameterError, NonFiniteError
from ..jit import compiled
from .plant import Plant, PlantStep, _step_inputs

__all__ = ["EFFECTS", "LAG_HOLDS", "Actuation", "HardwarePlant", "Sensing"]


@dataclass(frozen=True)
class Sensing:
    """What the controller measures (every effect off by default).

    Attributes:
        counts_per_revolution: encoder counts per revolution; positions are rounded to
            2π/counts [rad] (prismatic joints to 1/counts of a metre). None: exact positions.
        velocity_cutoff: the velocity is estimated by a backward difference of the measured
            positions, low-passed at this cutoff [Hz] (first order, exact discretization); ``inf``
            keeps the raw difference. None: the true velocity is measured.
        position_noise: standard deviation of white noise added to each position [rad or m].
        velocity_noise: standard deviation of white noise added to each velocity [rad/s or m/s].
        seed: the noise generator's seed, a whole number >= 0.
    """

    counts_per_revolution: int | None = None
    velocity_cutoff: float | None = None
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.counts_per_revolution is not None:
            counts = _whole_number(
                "counts_per_revolution", self.counts_per_revolution, 1, _MAX_WHOLE, " (or None)"
            )
            object.__setattr__(self, "counts_per_revolution", counts)
        if self.velocity_cutoff is not None:
            cutoff: object = self.velocity_cutoff  # checked as any object
            value = math.nan
            if not isinstance(cutoff, bool) and isinstance(cutoff, numbers.Real):
                # inf is allowed, the raw difference; so is a whole number beyond float range, as inf
                if isinstance(cutoff, numbers.Integral) and abs(int(cutoff)) > 10**308:
                    value = math.inf if int(cutoff) > 0 else -math.inf
                else:
                    value = float(cutoff)
            if not value > 0.0:
                raise InvalidParameterError(
                    f"velocity_cutoff = {cutoff!r}; expected a number > 0 [Hz] (inf: the raw difference), or None"
                )
            object.__setattr__(self, "velocity_cutoff", value)
        for name, unit in (("position_noise", "rad"), ("velocity_noise", "rad/s")):
            object.__setattr__(self, name, _number(name, getattr(self, name), unit))
        object.__setattr__(self, "seed", _whole_number("seed", self.seed, 0, None))


@dataclass(frozen=True)
class Actuation:
    """What the actuators do to the commanded torque (every effect off by default).

    Attributes:
        delay_samples: the torque computed at sample k is applied from sample k + d (a
            computation delay of d whole periods); until then the previous one is held.
        lag: time constant T of a first-order actuator lag, dτ/dt = (τ_cmd − τ)/T [s]; 0: none.
            Integrated exactly (the zero-order-hold solution,
            [`pvfc.control.fixed_rate.lag_response`][pvfc.control.fixed_rate.lag_response]), held as
            ``lag_hold`` says.
        torque_step: torque quantization [N·m]; 0: none.
        ripple: amplitude of a position-dependent torque ripple, τ += ripple · sin(periods · q)
            [N·m]; 0: none.
        ripple_periods: ripple periods per revolution, a whole number >= 1.
        lag_hold: what the lagged torque is held over, one of `LAG_HOLDS`:

            - ``"substep"``: a continuous drive; each plant substep holds the exact mean of the
              lag's first-order response over that substep, converging to the continuous
              response as the substeps grow. The aware payment of ``PVFC(actuation_lag=T)`` pays
              for the mean over the sample and misses the within-sample covariance of torque and
              velocity, second order in the period (about 4.5e-5 J at 20 substeps, 3 ms lag and
              3 rad/s; exact at one substep);
            - ``"sample"``: a drive whose output updates once per control cycle; it holds the
              exact mean of the lag's response over the whole sample, whatever the substeps, which
              is exactly what the aware payment pays (≤ 1e-9 J at any substep count).
    """

    delay_samples: int = 0
    lag: float = 0.0
    torque_step: float = 0.0
    ripple: float = 0.0
    ripple_periods: int = 16
    lag_hold: str = "substep"

    def __post_init__(self) -> None:
        delay = _whole_number("delay_samples", self.delay_samples, 0, MAX_DELAY_SAMPLES)
        object.__setattr__(self, "delay_samples", delay)
        object.__setattr__(self, "lag", _number("lag", self.lag, "s"))
        step = _number("torque_step", self.torque_step, "N·m")
        if 0.0 < step < _FINEST_TORQUE_STEP:  # τ/step would overflow for ordinary torques
            raise InvalidParameterError(
                f"torque_step = {step:g}; expected 0 (no quantization) or a step >= "
                f"{_FINEST_TORQUE_STEP:g} [N·m]"
            )
        object.__setattr__(self, "torque_step", step)
        object.__setattr__(self, "ripple", _number("ripple", self.ripple, "N·m"))
        periods = _whole_number("ripple_periods", self.ripple_periods, 1, _MAX_WHOLE)
        object.__setattr__(self, "ripple_periods", periods)
        if not isinstance(self.lag_hold, str) or self.lag_hold not in LAG_HOLDS:
            raise InvalidParameterError(
                f"lag_hold = {brief(self.lag_hold)}; expected one of {', '.join(map(repr, LAG_HOLDS))} "
                "(the lagged torque held over each plant substep, or over the whole control sample)"
            )


def _number(name: str, value: object, unit: str) -> float:
    """`pvfc.arguments.finite_number` ≥ 0, with an integer beyond float range refused as such."""
    try:
        return finite_number(name, value, nonnegative=True, unit=unit)
    except OverflowError:  # float() of an int beyond 1.8e308
        raise NonFiniteError(
            f"{name} is a whole number beyond float range; expected a finite number [{unit}]"
        ) from None


def _whole_number(name: str, value: object, minimum: int, maximum: int | None, alternative: str = "") -> int:
    """``value`` as a Python int in [minimum, maximum] (numpy integers too; bools and floats refused)."""
    bound = f"from {minimum} to {maximum}" if maximum is not None else f">= {minimum}"
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InvalidParameterError(f"{name} = {value!r}; expected a whole number {bound}{alternative}")
    number = int(value)
    if number < minimum or (maximum is not None and number > maximum):
        raise InvalidParameterError(f"{name} = {number}; expected a whole number {bound}{alternative}")
    return number


#: :attr:`Actuation.lag_hold`'s values: the lagged torque held over each substep, or over the sample
LAG_HOLDS = ("substep", "sample")
# the largest counts and ripple periods per revolution taken: every whole number up to it is a float
_MAX_WHOLE = 2**53
_FINEST_TORQUE_STEP = 1e-12  # [N·m]; far below any DAC, and τ/step stays finite for any torque < 1e296 N·m
#: the effects whose energy :meth:`HardwarePlant.effect_work` reports, in the order they act on the loop
EFFECTS = ("encoder", "position_noise", "delay", "lag", "ripple", "torque_quantization")
# samples of noise drawn per generator call: one call per sample cost more than the whole filter
_NOISE_BLOCK = 1024
_NONE = np.zeros(0)  # an effect's array where it is off: the kernels test the length (writable: one compile)
# estimate kinds for _sense_kernel, and the entries of its parameter array
_EXACT, _DIFFERENCE, _FILTERED = 0, 1, 2
_DT, _ALPHA, _ESTIMATE, _FIRST = range(4)


def _sense_kernel(
    q: np.ndarray,
    v: np.ndarray,
    resolution: np.ndarray,
    position_noise: np.ndarray,
    velocity_noise: np.ndarray,
    parameters: np.ndarray,
    memory: np.ndarray,
    tau: np.ndarray,
    commanded_work: float,
    settle: bool,
    q_encoded: np.ndarray,
    q_measured: np.ndarray,
    v_measured: np.ndarray,
    work: np.ndarray,
) -> None:
    """One sample of `Sensing`, and the sensing terms of the torque held since the last one.

    Writes q_encoded = round(q/resolution)·resolution (when ``resolution`` has n entries),
    q_measured = q_encoded + position_noise (when it has n entries) and v_measured: the backward
    difference of the measured positions (estimate 1), low-passed, v_f += α(raw − v_f) (2), or q̇
    (0), plus velocity_noise; ``parameters`` = [dt, α, estimate, first], first ≠ 0 until this has
    run once (there the difference is q̇). ``memory`` = [q_m; q_encoded; v_f] of the last sample
    is the estimator's state; both are updated in place. With
    ``settle``, τ = ``tau`` held over the last sample (true work ``commanded_work`` = τᵀΔq):
    work[0] += τᵀΔq − τᵀΔq_encoded (the encoder), work[1] += τᵀΔq_encoded − τᵀΔq_m (the noise).
    A kernel ([`pvfc.fields.field.compiled`][pvfc.jit.compiled]): the same arithmetic, operation for
    operation, as the numpy expressions it replaced, so the measurements are the same to the bit.
    """
    encoder, noisy = resolution.shape[0] != 0, position_noise.shape[0] != 0
    shaken = velocity_noise.shape[0] != 0
    dt, alpha, estimate = parameters[_DT], parameters[_ALPHA], int(parameters[_ESTIMATE])
    first = parameters[_FIRST] != 0.0
    parameters[_FIRST] = 0.0
    settle = settle and not first
    previous, previous_encoded, filtered = memory[0], memory[1], memory[2]
    encoded_work = measured_work = 0.0
    for i in range(q.shape[0]):
        if encoder:
            q_encoded[i] = np.rint(q[i] / resolution[i]) * resolution[i]
        if noisy:
            q_measured[i] = q_encoded[i] + position_noise[i]
        if settle:
            encoded_work += tau[i] * (q_encoded[i] - previous_encoded[i])
            measured_work += tau[i] * (q_measured[i] - previous[i])
        if estimate != _EXACT:
            raw = v[i] if first else (q_measured[i] - previous[i]) / dt
            if estimate == _FILTERED:
                before = raw if first else filtered[i]
                raw = before + alpha * (raw - before)
            filtered[i] = raw  # before the noise: the estimator's own state
            v_measured[i] = raw + velocity_noise[i] if shaken else raw
        elif shaken:
            v_measured[i] = v[i] + velocity_noise[i]
        previous[i] = q_measured[i]
        previous_encoded[i] = q_encoded[i]
    if settle:
        if encoder:
            work[0] += commanded_work - encoded_work
        else:
            encoded_work = commanded_work
        if noisy:
            work[1] += encoded_work - measured_work


# the actuation stages of a substep, rows of HardwarePlant's stages buffer (n wide): _LAGGED is the
# lag's torque held over the substep (its exact mean there), _LAG_STATE the lag's output at its end
_COMMANDED, _DELAYED, _LAGGED, _RIPPLE, _APPLIED, _LAG_STATE = range(6)
# the actuation constants, entries of a plan's parameter arrays
_DECAY, _MEAN, _AMPLITUDE, _TORQUE_STEP, _LAG_ON, _QUANTIZATION_ON, _ADVANCE = range(7)


def _actuate_kernel(
    tau: np.ndarray,
    command: np.ndarray,
    q: np.ndarray,
    periods: np.ndarray,
    parameters: np.ndarray,
    stages: np.ndarray,
) -> None:
    """One substep of `Actuation` after the delay: each stage's torque into ``stages``.

    Rows: τ_cmd = ``tau``; τ_delayed = c = ``command``; τ_lagged, the first-order lag's exact
    mean over the substep, c + (τ₀ − c)·mean, with τ₀ the lag's state (row _LAG_STATE), which
    becomes c + (τ₀ − c)·decay
    ([`pvfc.control.fixed_rate.lag_response`][pvfc.control.fixed_rate.lag_response]: decay = e^{−h/T}, mean =
    (T/h)(1 − e^{−h/T})); without ``advance`` the lagged row is held as it is (the lag's mean over the whole
    sample, set at its first substep); c itself where the lag is off. Then the ripple's torque, amplitude ·
    sin(periods·q) (``periods`` empty without ripple), and the applied torque, quantize(τ_lagged + ripple).
    ``parameters``: [decay, mean, amplitude, torque step, lag on, quantization on, advance]. A kernel
    ([`pvfc.fields.field.compiled`][pvfc.jit.compiled]; the ripple's sine is libm's).
    """
    decay, mean = parameters[_DECAY], parameters[_MEAN]
    amplitude, torque_step = parameters[_AMPLITUDE], parameters[_TORQUE_STEP]
    lagged, quantized = parameters[_LAG_ON] != 0.0, parameters[_QUANTIZATION_ON] != 0.0
    advance = parameters[_ADVANCE] != 0.0
    rippled = periods.shape[0] != 0
    for i in range(tau.shape[0]):
        value = command[i]
        if lagged:
            if advance:  # the zero-order-hold solution of dτ/dt = (c − τ)/T over the substep
                gap = stages[_LAG_STATE, i] - command[i]
                value = command[i] + gap * mean
                stages[_LAG_STATE, i] = command[i] + gap * decay
            else:
                value = stages[_LAGGED, i]
        stages[_COMMANDED, i] = tau[i]
        stages[_DELAYED, i] = command[i]
        stages[_LAGGED, i] = value
        ripple = amplitude * math.sin(periods[i] * q[i]) if rippled else 0.0
        stages[_RIPPLE, i] = ripple
        if rippled:
            value = value + ripple
        if quantized:
            value = np.rint(value / torque_step) * torque_step
        stages[_APPLIED, i] = value


def _account_kernel(
    q: np.ndarray, q_next: np.ndarray, stages: np.ndarray, parameters: np.ndarray, work: np.ndarray
) -> tuple[float, float]:
    """Each actuation stage's torque change against the true motion Δq = q_next − q, added to ``work``.

    From the rows of ``stages`` (`_actuate_kernel`): work[2] += (τ_delayed − τ_cmd)ᵀΔq,
    work[3] += (τ_lagged − τ_delayed)ᵀΔq, work[4] += τ_rippleᵀΔq, work[5] += (τ_applied − τ_lagged
    − τ_ripple)ᵀΔq where quantization is on; returns (τ_cmdᵀΔq, τ_appliedᵀΔq). A kernel: its sums
    may round apart from numpy's dot, which fuses multiply-adds (by ~1e-17 J a sample; the
    trajectory does not see it).
    """
    commanded = delayed = lagged = ripple = applied = 0.0
    for i in range(q.shape[0]):
        moved = q_next[i] - q[i]
        commanded += stages[_COMMANDED, i] * moved
        delayed += stages[_DELAYED, i] * moved
        lagged += stages[_LAGGED, i] * moved
        ripple += stages[_RIPPLE, i] * moved
        applied += stages[_APPLIED, i] * moved
    work[2] += delayed - commanded
    work[3] += lagged - delayed
    work[4] += ripple
    if parameters[_QUANTIZATION_ON] != 0.0:
        work[5] += applied - (lagged + ripple)
    return commanded, applied


@dataclass(frozen=True)
class HardwarePlant(Plant):
    """A plant with sensing and actuation effects (module docstring); ``robot`` is the wrapped plant's.

    Args:
        plant: the plant wrapped (its friction and torque limits stay its own).
        sensing: what the controller measures.
        actuation: what the actuators apply.
    """

    plant: Plant | None = None
    sensing: Sensing = Sensing()
    actuation: Actuation = Actuation()
    _state: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        plant = self.plant
        if plant is None:
            raise InvalidParameterError(
                "HardwarePlant needs the plant it wraps: HardwarePlant.around(plant, sensing, actuation)"
            )
        if not isinstance(plant, Plant):
            raise InvalidParameterError(
                f"HardwarePlant: plant = {plant!r}; expected a pvfc.simulation.Plant (PinocchioPlant, MuJoCoPlant)"
            )
        if isinstance(plant, HardwarePlant):  # its sensing would never be asked, its effects never split
            raise InvalidParameterError(
                "HardwarePlant: plant is a HardwarePlant already; expected the bare plant, with all the "
                "effects in one Sensing and one Actuation"
            )
        if self.robot is not plant.robot:
            raise InvalidParameterError(
                f"HardwarePlant: robot '{getattr(self.robot, 'name', self.robot)}' is not the wrapped plant's "
                f"robot '{plant.robot.name}'; expected the plant's own: HardwarePlant.around(plant, ...)"
            )
        for name, kind in (("sensing", Sensing), ("actuation", Actuation)):
            if not isinstance(getattr(self, name), kind):
                raise InvalidParameterError(
                    f"HardwarePlant: {name} = {getattr(self, name)!r}; expected a pvfc.simulation.{kind.__name__}"
                )
        for name in ("friction", "torque_limit"):  # the wrapped plant's: set there, not here
            given, own = getattr(self, name), getattr(plant, name)
            if given is not None and given is not own and not (type(given) is type(own) and given == own):
                raise InvalidParameterError(
                    f"HardwarePlant: {name} = {given!r}, but it is the wrapped plant's "
                    f"({own!r}); expected it set on the wrapped plant"
                )
            object.__setattr__(self, name, own)
        super().__post_init__()
        self.reset()

    @property
    def delays_torque(self) -> bool:
        """True: `step`'s torque goes through the actuators' delay, lag and clipping as a command."""
        return True

    @classmethod
    def around(
        cls, plant: Plant, sensing: Sensing = Sensing(), actuation: Actuation = Actuation()
    ) -> HardwarePlant:
        """``plant`` with these effects."""
        return cls(plant.robot, plant=plant, sensing=sensing, actuation=actuation)

    def reset(self) -> None:
        """Forget the estimator's and the actuators' history and the effects' work (the simulator calls it first)."""
        sensing, actuation, state = self.sensing, self.actuation, self._state
        n = self.robot.nv
        resolution = _NONE
        if sensing.counts_per_revolution is not None:
            counts = sensing.counts_per_revolution
            prismatic = np.zeros(n, dtype=bool)
            for joint in self.robot.model.joints[1:]:
                prismatic[joint.idx_v] = "Prismatic" in joint.shortname()
            resolution = np.where(prismatic, 1.0 / counts, 2.0 * math.pi / counts)
        estimate = _EXACT
        if sensing.velocity_cutoff is not None:
            estimate = _DIFFERENCE if math.isinf(sensing.velocity_cutoff) else _FILTERED
        noisy = bool(sensing.position_noise or sensing.velocity_noise)
        measures = bool(resolution.size) or noisy or estimate != _EXACT
        work = np.zeros(len(EFFECTS))
        stages = np.zeros((6, n))
        state.clear()
        state.update(
            # what measure() needs, in one lookup: the kernel (None: nothing sensed), the encoder's
            # resolution, the estimate, whether noise is drawn, the kernel's parameters (dt not
            # known yet) and the estimator's [q_m; q_encoded; v_f]
            sensing=(
                compiled(_sense_kernel) if measures else None,
                resolution,
                estimate,
                noisy,
                np.array([math.nan, 0.0, estimate, 1.0]),
                np.zeros((3, n)),
                work,
            ),
            rng=np.random.default_rng(sensing.seed),
            noise=(None, None),  # the noise drawn ahead: (position, velocity) rows
            noise_row=_NOISE_BLOCK,
            period=math.nan,  # the sample period measure() last saw
            pending=None,  # (τ_cmd, τ_cmdᵀΔq) of the last step: its sensing terms need the next q
            # the sensing terms need the command's true work only where the measured positions are not q
            senses=bool(resolution.size or sensing.position_noise),
            ring=[np.zeros(n) for _ in range(actuation.delay_samples)],  # in flight; the drives hold 0 first
            slot=0,
            stages=stages,  # a substep's torque, stage by stage (_actuate_kernel)
            applied=stages[_LAG_STATE],  # the lag's state: its output at the last substep's end
            actuators=None,  # what step() needs at a (dt, substeps), in one lookup: _plan
            work=work,
        )

    def effect_work(self) -> dict[str, float]:
        """The energy each effect put into the robot beyond what its controller paid for, since `reset` [J].

        One entry per name in `EFFECTS`, each present (0 where the effect is off). With
        τ_cmd the torque this plant was given at a sample, Δq the true motion and Δq_m the measured
        one, ``Σ τ_appliedᵀΔq − Σ τ_cmdᵀΔq_m`` is exactly their sum:

        - ``delay``, ``lag``, ``ripple``, ``torque_quantization``: Σ (τ_out − τ_in)ᵀΔq of each
          actuation stage in turn, against the true motion of each substep;
        - ``encoder``: −Σ τ_cmd,kᵀ(e_{k+1} − e_k), with e = q_encoded − q the encoder's error;
        - ``position_noise``: −Σ τ_cmd,kᵀ(n_{k+1} − n_k), with n = q_m − q_encoded.

        The sensing terms of a sample are settled by the next
        [`measure`][pvfc.simulation.hardware.HardwarePlant.measure] (the simulator measures once more after
        its last step). The velocity estimate and its noise change only the torque the controller computes,
        which it pays for: they have no entry.
        """
        return dict(zip(EFFECTS, self._state["work"].tolist(), strict=True))

    # ---------------------------------------------------------------- sensing
    def _noise(self) -> tuple[np.ndarray, np.ndarray]:
        """The (position, velocity) noise of the coming sample, empty where off, drawn a block at a time."""
        state = self._state
        row = state["noise_row"]
        if row == _NOISE_BLOCK:
            # the generator's normals come one after another, so a (k, n) block read row by row is
            # the stream of k calls of size n, and σ·z is normal(0, σ)'s 0 + σ·z: the same numbers;
            # with both on each row is [position; velocity], the order the per-sample calls had
            sensing, n = self.sensing, self.robot.nv
            position, velocity = sensing.position_noise, sensing.velocity_noise
            block = state["rng"].standard_normal((_NOISE_BLOCK, n * (bool(position) + bool(velocity))))
            state["noise"] = (
                position * block[:, :n] if position else None,
                velocity * block[:, -n:] if velocity else None,
            )
            row = 0
        state["noise_row"] = row + 1
        position_rows, velocity_rows = state["noise"]
        return (
            _NONE if position_rows is None else position_rows[row],
            _NONE if velocity_rows is None else velocity_rows[row],
        )

    def measure(self, q: np.ndarray, v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The positions and velocities the controller sees at this sample (one call per sample).

        It also settles the sensing terms of the last [`step`][pvfc.simulation.hardware.HardwarePlant.step]'s
        torque ([`effect_work`][pvfc.simulation.hardware.HardwarePlant.effect_work]).
        """
        state = self._state
        sense, resolution, estimate, noisy, parameters, memory, work = state["sensing"]
        if dt != state["period"]:  # a Python float: comparing with the array's entry costs more
            period = finite_number("dt", dt, positive=True, unit="s")  # the difference divides by it
            state["period"] = dt
            cutoff = self.sensing.velocity_cutoff
            parameters[_DT] = period
            if estimate == _FILTERED and cutoff is not None:
                parameters[_ALPHA] = 1.0 - math.exp(-2.0 * math.pi * cutoff * period)
        # the kernel indexes the estimator's memory by the robot's size: checked first
        robot = self.robot
        q, v = robot.check_vector(q, "measure: q"), robot.check_vector(v, "measure: v")
        if sense is None:  # nothing sensed: the true state
            return q, v
        position_noise, velocity_noise = self._noise() if noisy else (_NONE, _NONE)
        q_encoded = np.empty_like(q) if resolution.size else q
        q_measured = np.empty_like(q) if position_noise.size else q_encoded
        v_measured = v if estimate == _EXACT and not velocity_noise.size else np.empty_like(q)
        pending, state["pending"] = state["pending"], None
        tau, commanded_work = (_NONE, 0.0) if pending is None else pending
        sense(
            q,
            v,
            resolution,
            position_noise,
            velocity_noise,
            parameters,
            memory,
            tau,
            commanded_work,
            pending is not None,
            q_encoded,
            q_measured,
            v_measured,
            work,
        )
        return q_measured, v_measured

    # ---------------------------------------------------------------- actuation
    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, substeps: int = 1) -> PlantStep:
        """Apply the commanded ``tau`` through the actuators for ``dt``; the work they did is reported.

        Each substep holds the actuators' torque (the lag's exact mean over the substep, or over
        the sample: `Actuation.lag_hold`; quantized; with ripple at the substep's start) and steps the
        wrapped plant; ``PlantStep.actuator_work`` = Σ τ_appliedᵀΔq. Without lag and ripple the
        torque is the same over the sample, and the wrapped plant takes all the substeps in one
        call. Each stage's work is added to
        [`effect_work`][pvfc.simulation.hardware.HardwarePlant.effect_work].
        """
        state, plant = self._state, self.plant
        assert plant is not None  # __post_init__ refuses a HardwarePlant without one
        plan = state["actuators"]
        if plan is None or plan[0] != dt or plan[1] != substeps:
            plan = self._plan(dt, substeps)
        _, _, rippled, quantized, delay, h, periods, torque_step, first, rest, kernels = plan
        q, v, tau = _step_inputs(self.robot, q, v, tau)
        work = state["work"]
        if delay:
            ring, slot = state["ring"], state["slot"]
            command = ring[slot]  # the command of d samples ago
            ring[slot] = tau.copy()
            state["slot"] = slot + 1 if slot + 1 < delay else 0
        else:
            command = tau
        if kernels is None:  # one torque over the sample: a few numpy calls
            torque = (command / torque_step).round() * torque_step if quantized else command
            q_next, v, friction_work, plant_work = plant.step(q, v, torque, dt, substeps)
            moved = q_next - q
            # the wrapped plant's own τᵀΔq where it reports one: with every effect off, the same bits
            actuator_work = commanded_work = float(torque.dot(moved)) if plant_work is None else plant_work
            if quantized:
                commanded_work = float(command.dot(moved))
                work[5] += actuator_work - commanded_work
            if delay:
                delayed_work, commanded_work = commanded_work, float(tau.dot(moved))
                work[2] += delayed_work - commanded_work
            if state["senses"]:
                state["pending"] = (tau, commanded_work)
            return PlantStep(q_next, v, friction_work, actuator_work)
        actuate, account = kernels
        stages = state["stages"]
        friction_work = actuator_work = commanded_work = 0.0
        parameters = first
        for _ in range(substeps):
            actuate(tau, command, q, periods if rippled else _NONE, parameters, stages)
            parameters = rest
            torque = stages[_APPLIED].copy()  # the wrapped plant's own
            q_next, v, piece, _ = plant.step(q, v, torque, h, 1)
            friction_work += piece
            commanded, applied_work = account(q, q_next, stages, parameters, work)
            commanded_work += commanded
            actuator_work += applied_work
            q = q_next
        if state["senses"]:
            state["pending"] = (tau, commanded_work)
        return PlantStep(q, v, friction_work, actuator_work)

    def _plan(self, dt: float, substeps: int) -> tuple[Any, ...]:
        """What `step` needs at this period and substeps, found once: the effects on, the lag's coefficients.

        The lag's first substep advances it over h = dt/substeps (``Actuation.lag_hold = "substep"``)
        or over the whole sample (``"sample"``), and the later ones by h again or not at all.
        """
        actuation, state = self.actuation, self._state
        period = finite_number("dt", dt, positive=True, unit="s")
        substeps = positive_integer("substeps", substeps)
        n = self.robot.nv
        h = period / substeps
        lagged, rippled, quantized = bool(actuation.lag), bool(actuation.ripple), bool(actuation.torque_step)
        per_sample = actuation.lag_hold == "sample"
        decay, mean = lag_response(actuation.lag, period if per_sample else h) if lagged else (0.0, 1.0)
        first = np.array(
            [decay, mean, actuation.ripple, actuation.torque_step, lagged, quantized, 1.0], dtype=float
        )
        rest = first.copy()
        if per_sample:
            rest[_ADVANCE] = 0.0  # the sample's mean, held
        # without lag and ripple the torque is held over the sample, and numpy does it in a few calls
        kernels = (compiled(_actuate_kernel), compiled(_account_kernel)) if lagged or rippled else None
        plan = (
            dt,
            substeps,
            rippled,
            quantized,
            actuation.delay_samples,
            h,
            np.full(n, float(actuation.ripple_periods)),
            np.full(n, actuation.torque_step),  # array ∘ array costs less than array ∘ float, same bits
            first,
            rest,
            kernels,
        )
        state["actuators"] = plan
        return plan

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """The wrapped plant's kinetic energy [J]."""
        return self.plant.kinetic_energy(q, v) if self.plant is not None else 0.0

    def scene_work(self) -> float:
        """The wrapped plant's scene's work on the robot since `reset` [J]."""
        return self.plant.scene_work() if self.plant is not None else 0.0

    def potential_energy(self, q: np.ndarray) -> float:
        """The wrapped plant's potential energy [J]."""
        return self.plant.potential_energy(q) if self.plant is not None else 0.0
