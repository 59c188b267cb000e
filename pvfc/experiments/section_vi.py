"""Section VI in simulation: the SCARA following the unit circle in joint space, PVFC vs DCCL.

Three scenarios, all with the same gains, the same plant and the same friction compensation:

- ``contour-push`` (Figs. 9–10): PVFC alone, the flywheel given a small speed, two pushes by hand.
- ``contour-speed`` (Figs. 11–13): PVFC with speed regulation vs DCCL at ω_d = 1, 2, 3 rad/s.
- ``outage`` (Figs. 14–15): both with the torques cut for 1 s mid-run.

The paper's arm (Berkeley/NSK direct drive) is not available; the plant here is the shipped SCARA
with its link inertias off by +10 % / −10 % from the controllers' model, Coulomb + viscous joint
friction of a direct-drive arm's size, and the URDF's effort limits. Friction compensation (44)
uses estimates at 70 % of the true Coulomb friction, for both controllers, as in the paper
("not set to a sufficiently high value to overcome the actual joint friction").
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
from tqdm import tqdm

from pvfc.fields import CircleTrajectory, JointCircleField

from ..arguments import finite_number
from ..control import DCCL, PVFC, Controller
from ..errors import InvalidParameterError
from ..model.robot import Robot
from ..simulation import (
    Actuation,
    HardwarePlant,
    JointFriction,
    MotionPush,
    Outage,
    PinocchioPlant,
    Plant,
    Sensing,
    SimulationResult,
    format_energy_report,
    simulate,
)
from .output import ScenarioOutput, comparison_scene, drawn_by, prefixed
from .scenario_file import MAX_CONTROL_RATE, MAX_DURATION, check_value, flag, number, per_joint

__all__ = [
    "HARDWARE",
    "SECTION_VI",
    "SETTINGS",
    "ContourRig",
    "SectionVISetting",
    "contour_arrays",
    "contour_metrics",
    "contour_push",
    "contour_speed",
    "dccl",
    "outage",
    "outage_metrics",
    "make_plant",
    "pvfc_controller",
    "servo_metrics",
    "speed_table",
]


@dataclass(frozen=True)
class SectionVISetting:
    """Every number of the Section VI experiments, in one place.

    The paper gives δ = 0.5, the unit circle at the origin and ω on it of 1 rad/s for q̇ = V; the
    rest is not printed and is chosen here (and stated): Ē so that V̄ needs a flywheel share on the
    whole disc |q| ≤ 1.5, γ for a convergence rate 2γβĒ = 10/s at β = 1, DCCL gains of a stiff
    direct-drive servo.
    """

    energy: float = 5.0  # Ē [J]; field energy ½VᵀMV ≤ 4.6 J on |q| ≤ 1.5 for |V| ≤ √2
    flywheel_inertia: float = 1.0  # M_F [kg·m²]
    gamma: float = 1.0  # γ [1/(J·s)]
    speed_gain: float = 0.5  # δ of eq. (45), as in the paper
    normal_gain: float = 3.0  # k of the circle field: pull onto the contour
    coulomb: tuple[float, float] = (3.0, 1.0)  # plant Coulomb friction [N·m]
    viscous: tuple[float, float] = (0.5, 0.2)  # plant viscous friction [N·m·s/rad]
    friction_smoothing: float = 0.02  # ε of tanh(q̇/ε), plant and compensation [rad/s]
    compensation_fraction: float = 0.7  # c of eq. (44) = 0.7 × the true Coulomb friction
    inertia_scale: tuple[float, float] = (1.1, 0.9)  # plant link inertias / model's
    control_rate: float = 1000.0  # [Hz], sampled-data loop as on the arm
    duration: float = 12.0  # [s]
    settle: float = 6.0  # metrics are taken on t > settle [s]
    position_gain: float = 100.0  # DCCL K_p [N·m/rad]
    velocity_gain: float = 20.0  # DCCL K_v [N·m·s/rad]
    sliding_gain: float = 5.0  # DCCL λ [1/s]
    nonlinear_gain: float = 10.0  # DCCL σ [N·m·s/rad³]
    sensing: Sensing = Sensing()  # what the controllers measure (exact here)
    actuation: Actuation = Actuation()  # what the actuators apply (the command here)
    delay_aware: bool = False  # PVFC's flywheel pays for the delayed, lagged torque actually applied

    def __post_init__(self) -> None:
        """Every number checked by name: finite, in its range, two per-joint values, booleans as such."""
        positive, nonnegative = number(0.0, above=True), number(0.0)
        checks = {
            "energy": positive,
            "flywheel_inertia": positive,
            "gamma": number(),
            "speed_gain": nonnegative,
            "normal_gain": nonnegative,
            "coulomb": per_joint(2, 0.0),
            "viscous": per_joint(2, 0.0),
            "friction_smoothing": nonnegative,
            "compensation_fraction": nonnegative,
            "inertia_scale": per_joint(2, 0.0, above=True),
            "control_rate": number(0.0, above=True, high=MAX_CONTROL_RATE, unit="Hz"),
            "duration": number(0.0, above=True, high=MAX_DURATION, unit="s"),
            "settle": number(0.0, high=MAX_DURATION, unit="s"),
            "position_gain": nonnegative,
            "velocity_gain": nonnegative,
            "sliding_gain": nonnegative,
            "nonlinear_gain": nonnegative,
            "delay_aware": flag,
        }
        for name, check in checks.items():
            check_value(name, getattr(self, name), check, "SectionVISetting")
        for name in _PER_JOINT_FIELDS:  # one number means every joint
            value = getattr(self, name)
            if not isinstance(value, tuple | list):
                object.__setattr__(self, name, (float(value), float(value)))
            else:
                object.__setattr__(self, name, tuple(float(x) for x in value))
        if not isinstance(self.sensing, Sensing) or not isinstance(self.actuation, Actuation):
            raise InvalidParameterError(
                f"SectionVISetting: sensing = {self.sensing!r}, actuation = {self.actuation!r}; expected a "
                "pvfc.simulation.Sensing and an Actuation"
            )

    @property
    def compensation(self) -> tuple[float, float]:
        """C of eq. (44) [N·m]."""
        return tuple(self.compensation_fraction * c for c in self.coulomb)  # type: ignore[return-value]


_PER_JOINT_FIELDS = ("coulomb", "viscous", "inertia_scale")
SECTION_VI = SectionVISetting()


#: Section VI with the hardware effects of a direct-drive research arm of the paper's era. The paper
#: gives none of these numbers; each is of the order such an arm had, and stated here:
#: - a resolver or encoder of 2¹⁷ counts per revolution (direct-drive motors of the NSK
#:   Megatorque class resolve about 1e5 counts per revolution);
#: - velocity from the backward difference of the measured positions, low-passed at 50 Hz, as a
#:   1 kHz loop without tachometers does;
#: - one sample of computation delay at 1 kHz;
#: - the current loop as a first-order lag of 0.5 ms (a bandwidth of about 300 Hz);
#: - a 12-bit torque command over ±50 N·m (0.025 N·m steps);
#: - a torque ripple of 0.3 N·m at 32 periods per revolution (about 1 % of the rated torque).
HARDWARE = replace(
    SECTION_VI,
    sensing=Sensing(counts_per_revolution=2**17, velocity_cutoff=50.0),
    actuation=Actuation(delay_samples=1, lag=5e-4, torque_step=100.0 / 4096, ripple=0.3, ripple_periods=32),
)
#: the settings ``pvfc run contour-speed --setting NAME`` (and outage, contour-push) take
SETTINGS = {"paper": SECTION_VI, "hardware": HARDWARE}
START = (1.0, 0.0)  # on the contour, at rest


def _effects_label(setting: SectionVISetting) -> str:
    """How a summary's header says the plant has hardware effects ("" when it has none)."""
    if setting.sensing == Sensing() and setting.actuation == Actuation():
        return ""
    sensing, actuation = setting.sensing, setting.actuation
    parts = [
        f"{sensing.counts_per_revolution} counts/rev" if sensing.counts_per_revolution else "",
        f"{sensing.velocity_cutoff:g} Hz velocity filter" if sensing.velocity_cutoff is not None else "",
        f"delay {actuation.delay_samples} sample(s)" if actuation.delay_samples else "",
        f"lag {actuation.lag * 1e3:g} ms" if actuation.lag else "",
        f"torque step {actuation.torque_step:.3g} N·m" if actuation.torque_step else "",
        f"ripple {actuation.ripple:g} N·m" if actuation.ripple else "",
        "noise" if sensing.position_noise or sensing.velocity_noise else "",
    ]
    payment = ", delay-aware payment" if setting.delay_aware else ""
    return f"; hardware effects: {', '.join(part for part in parts if part)}{payment}"


def _contour(setting: SectionVISetting = SECTION_VI) -> JointCircleField:
    return JointCircleField(normal_gain=setting.normal_gain)


def make_plant(model: Robot, kind: str = "arm", setting: SectionVISetting = SECTION_VI) -> Plant:
    """The robot driven: ``"arm"`` (the setting's mismatch, friction, limits, hardware) or ``"exact"``."""
    if kind == "exact":
        return PinocchioPlant(model)
    if kind != "arm":
        raise InvalidParameterError(f"plant {kind!r}; expected 'arm' or 'exact'")
    friction = JointFriction(setting.coulomb, setting.viscous, setting.friction_smoothing)
    arm = PinocchioPlant(
        model.with_scaled_inertia(setting.inertia_scale), friction, torque_limit=tuple(model.effort_limit)
    )
    if setting.sensing == Sensing() and setting.actuation == Actuation():
        return arm
    return HardwarePlant.around(arm, setting.sensing, setting.actuation)


def pvfc_controller(
    model: Robot, desired_speed: float | None, plant_kind: str = "arm", setting: SectionVISetting = SECTION_VI
) -> PVFC:
    """PVFC on the unit circle; ``desired_speed`` None leaves the speed to the energy (no regulation)."""
    compensate = plant_kind == "arm"
    return PVFC(
        model,
        _contour(setting),
        energy=setting.energy,
        flywheel_inertia=setting.flywheel_inertia,
        gamma=setting.gamma,
        speed_gain=0.0 if desired_speed is None else setting.speed_gain,
        desired_speed=1.0 if desired_speed is None else desired_speed,
        friction_compensation=setting.compensation if compensate else None,
        friction_smoothing=setting.friction_smoothing,
        torque_limit="urdf" if compensate else None,  # saturate by scaling: passivity kept
        actuation_delay=setting.actuation.delay_samples if setting.delay_aware else 0,
        actuation_lag=setting.actuation.lag if setting.delay_aware else 0.0,
    )


def dccl(model: Robot, speed: float, plant_kind: str = "arm", setting: SectionVISetting = SECTION_VI) -> DCCL:
    """DCCL on the timed circle ``q_d = [cos ωt, sin ωt]``."""
    compensate = plant_kind == "arm"
    return DCCL(
        model,
        CircleTrajectory(speed=speed),
        position_gain=setting.position_gain,
        velocity_gain=setting.velocity_gain,
        sliding_gain=setting.sliding_gain,
        nonlinear_gain=setting.nonlinear_gain,
        friction_compensation=setting.compensation if compensate else None,
        friction_smoothing=setting.friction_smoothing,
        contour=_contour(setting),
    )


def run(
    controller: Controller,
    plant_: Plant,
    *,
    duration: float,
    flywheel_velocity: float = 0.0,
    mode: str = "sampled",
    setting: SectionVISetting = SECTION_VI,
    **options: Any,
) -> SimulationResult:
    """One Section VI run from rest on the contour at q = (1, 0)."""
    return simulate(
        controller,
        START,
        (0.0, 0.0),
        duration,
        flywheel_velocity=flywheel_velocity,
        plant=plant_,
        mode=mode,
        control_rate=setting.control_rate,
        **options,
    )


def contour_arrays(result: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    """A run's contour error [rad] and contouring speed [rad/s]; an error if it has none."""
    if result.contour_error is None or result.contouring_speed is None:
        raise InvalidParameterError("this run recorded no contour: its controller has no contour field")
    return result.contour_error, result.contouring_speed


def contour_metrics(result: SimulationResult, since: float, until: float = math.inf) -> dict[str, float]:
    """RMS and maximum radial (contour) error [rad] and mean contouring speed [rad/s] on since < t ≤ until."""
    window = (result.t > since) & (result.t <= until)
    error, speed = contour_arrays(result)
    if not window.any():
        raise InvalidParameterError(
            f"the run recorded no sample on {since:g} < t <= {until:g} s (it lasts {result.t[-1]:g} s); "
            "expected a longer duration"
        )
    return {
        "rms_contour_error": float(np.sqrt(np.mean(error[window] ** 2))),
        "max_contour_error": float(np.abs(error[window]).max()),
        "mean_speed": float(np.mean(speed[window])),
    }


#: the oscillation band's lower edge [Hz]: ten laps' frequency at the fastest speed of the maps (3 rad/s,
#: a lap in 2.1 s: 0.48 Hz), so that the error's variation along the contour (the lap's low harmonics,
#: 2–3 Hz at most in every run of ``sweeps/hardware_map.toml``) stays below it while a servo loop's
#: limit cycle (tens of Hz, set by its delay and filter) lies above it. Faster laps move it up.
OSCILLATION_BAND = 5.0
#: oscillating: the band holds more than this share of the contour error's variance, i.e. the
#: oscillation, not the path, is most of the error (≤ 3 % in every steady run of the hardware map,
#: 67–87 % in the ones that oscillate) …
OSCILLATION_SHARE = 0.5
#: … and its RMS exceeds this [rad]: about two counts of a 2¹⁷ encoder, a thirtieth of the smallest RMS
#: contour error of the maps, so that a near-perfect run's rounding is never called an oscillation
OSCILLATION_FLOOR = 1e-4
#: a joint is at its limit when |τᵢ| ≥ (1 − this) · limitᵢ: clipping and PVFC's scaling put it there
#: to rounding
LIMIT_TOLERANCE = 1e-9


def servo_metrics(
    result: SimulationResult,
    since: float,
    torque_limit: tuple[float, ...] | None,
    speed: float = 0.0,
    until: float = math.inf,
) -> dict[str, float]:
    """Whether a contour run saturates or oscillates on since < t ≤ until, so its error is read as what it is.

    - ``torque_limit_fraction``: the share of the recorded samples at which any joint's recorded
      torque (the command after the plant's saturation) is at its limit, |τᵢ| ≥ (1 − 10⁻⁹) limitᵢ
      [N·m] (0 without a limit).
    - ``oscillation_rms``: the RMS [rad] of the contour error's part above the band edge
      f_b = max(`OSCILLATION_BAND`, 10 ω_d / 2π) Hz (ω_d = ``speed``), from the discrete
      Fourier transform of the error less its mean under a Hann window (Parseval, the window's
      power divided out).
    - ``oscillation_hz``: where that part holds more than `OSCILLATION_SHARE` of the error's
      variance and its RMS exceeds `OSCILLATION_FLOOR`, the frequency [Hz] of its largest
      peak; else 0. Frequencies above half the recording rate (``output_rate``, 100 Hz by
      default: 50 Hz) alias below it, still flagged, at the wrong frequency.
    """
    window = (result.t > since) & (result.t <= until)
    error = contour_arrays(result)[0][window]
    tau = result.tau[window]
    at_limit = 0.0
    if torque_limit is not None and len(tau):
        limit = (1.0 - LIMIT_TOLERANCE) * np.asarray(torque_limit, dtype=float)
        at_limit = float(np.mean(np.any(np.abs(tau) >= limit, axis=1)))
    metrics = {"torque_limit_fraction": at_limit, "oscillation_hz": 0.0, "oscillation_rms": 0.0}
    if len(error) < 4:
        return metrics
    dt = float(np.mean(np.diff(result.t[window])))
    n = len(error)
    hann = np.hanning(n)  # its side lobes fall as 1/f³: a slow error does not leak into the band
    frequency = np.fft.rfftfreq(n, dt)
    power = np.abs(np.fft.rfft((error - error.mean()) * hann)) ** 2
    power[1 : (n + 1) // 2] *= 2.0  # one-sided spectrum: every bin but DC and Nyquist twice
    band = frequency > max(OSCILLATION_BAND, 10.0 * abs(speed) / (2 * math.pi))
    total, in_band = float(np.sum(power)), float(np.sum(power[band]))
    metrics["oscillation_rms"] = math.sqrt(in_band / np.sum(hann**2) / n)  # Parseval, window's power out
    if total > 0 and in_band > OSCILLATION_SHARE * total and metrics["oscillation_rms"] > OSCILLATION_FLOOR:
        metrics["oscillation_hz"] = float(frequency[band][np.argmax(power[band])])
    return metrics


@dataclass(frozen=True)
class ContourRig:
    """One Section VI set-up shared by its runs: the model, the plant kind, the mode, the length, the setting."""

    model: Robot
    plant: str
    mode: str
    duration: float
    setting: SectionVISetting

    @property
    def torque_limit(self) -> tuple[float, ...] | None:
        """The plant's torque limits [N·m], as `make_plant` sets them: the URDF's on the arm."""
        return tuple(float(x) for x in self.model.effort_limit) if self.plant == "arm" else None

    def metrics(self, result: SimulationResult, speed: float, since: float) -> dict[str, float]:
        """`contour_metrics` and `servo_metrics` of a run at ``speed`` on t > since."""
        return {
            **contour_metrics(result, since),
            **servo_metrics(result, since, self.torque_limit, speed),
        }

    def regulated_run(self, name: str, speed: float, **options: Any) -> SimulationResult:
        """PVFC regulated at ``speed`` (its flywheel on ``speed · V̄`` at the start), or DCCL at ``speed``."""
        model, plant, setting = self.model, self.plant, self.setting
        controller: Controller
        flywheel = 0.0
        if name == "pvfc":
            controller = pvfc_controller(model, speed, plant, setting)
            flywheel = speed * controller.flywheel_velocity_on_field(np.array(START))
        else:
            controller = dccl(model, speed, plant, setting)
        return run(
            controller,
            make_plant(model, plant, setting),
            duration=self.duration,
            flywheel_velocity=flywheel,
            mode=self.mode,
            setting=setting,
            **options,
        )


def _mean_speed(result: SimulationResult, start: float, end: float) -> float:
    window = (result.t >= start) & (result.t < end)
    return float(np.mean(contour_arrays(result)[1][window]))


# ---------------------------------------------------------------------------- the scenarios
#: contour-push: the flywheel's small start (2 J of Ē = 5 J) and the two pushes (start [s], rad/s²).
PUSHES = ((2.0, 12.0), (6.0, 12.0))
PUSH_LENGTH = 0.5  # [s]
PUSH_FLYWHEEL_VELOCITY = 2.0  # [rad/s]


def contour_push(
    *,
    duration: float | None = None,
    plant: str = "arm",
    mode: str = "sampled",
    control_rate: float | None = None,
    setting: SectionVISetting = SECTION_VI,
    progress: bool | None = None,
) -> ScenarioOutput:
    """Section VI, Figs. 9–10: PVFC without speed regulation, pushed twice by hand; ω steps up."""
    from pvfc.robots import scara

    setting = _with_rate(setting, control_rate)
    duration = _duration(setting.duration if duration is None else duration)
    last = PUSHES[-1][0] + PUSH_LENGTH + 1.0
    if duration < last:
        raise InvalidParameterError(
            f"contour-push: duration = {duration:g} s; the pushes need at least {last:g} s"
        )
    _check_plant(plant)
    if setting.sensing != Sensing() or setting.actuation != Actuation():
        raise InvalidParameterError(
            "contour-push: setting 'hardware' (sensing and actuation effects) cannot be pushed: the pushes are "
            "force windows, which the effects' plant would delay and lag as if they were the controller's "
            "torque; expected setting 'paper' (outage and contour-speed take 'hardware')"
        )
    model = scara()
    controller = pvfc_controller(model, None, plant, setting)
    pushes = [MotionPush(t, t + PUSH_LENGTH, magnitude=a, robot=model) for t, a in PUSHES]
    result = run(
        controller,
        make_plant(model, plant, setting),
        duration=duration,
        flywheel_velocity=PUSH_FLYWHEEL_VELOCITY,
        mode=mode,
        setting=setting,
        forces=pushes,
        progress=progress,
        meta={"scenario": "contour-push", "plant": plant, "pushes": PUSHES, "setting": _as_dict(setting)},
    )
    metrics: dict[str, float] = {}
    lines = [
        f"contour-push (Section VI, Figs. 9–10): PVFC, no speed regulation, {plant} plant, {mode} mode"
        f"{_effects_label(setting)}",
        f"  flywheel starts at {PUSH_FLYWHEEL_VELOCITY:g} rad/s (k̄ = {result.energy[0]:.2f} J, Ē = "
        f"{setting.energy:g} J); pushes of {PUSH_LENGTH:g} s along the motion",
    ]
    for k, (t_push, accel) in enumerate(PUSHES, start=1):
        before = _mean_speed(result, t_push - 1.0, t_push)
        after = _mean_speed(result, t_push + PUSH_LENGTH, t_push + PUSH_LENGTH + 1.0)
        metrics[f"speed_before_push{k}"], metrics[f"speed_after_push{k}"] = before, after
        lines.append(
            f"  push {k} at t = {t_push:g} s ({accel:g} rad/s²): mean ω {before:.3f} → {after:.3f} rad/s"
        )
    metrics["external_work"] = float(result.external_work[-1])
    metrics["friction_work"] = float(result.friction_work[-1])
    lines.append(
        f"  work of the pushes {metrics['external_work']:.3f} J, of friction {metrics['friction_work']:.3f} J; "
        f"k̄ {result.energy[0]:.3f} → {result.energy[-1]:.3f} J"
    )
    if "energy_report" in result.meta:
        lines += format_energy_report(result.meta["energy_report"], controller.flywheel_update)
    return ScenarioOutput(
        name="contour-push",
        result=result,
        metrics=metrics,
        summary=lines,
        plot=lambda folder: drawn_by("section_vi_figures", "push_figures")(
            result, PUSHES, PUSH_LENGTH, folder
        ),
        scene=comparison_scene(model, {"PVFC": result}, contour=controller.field),
    )


SPEEDS = (1.0, 2.0, 3.0)


def contour_speed(
    *,
    speeds: tuple[float, ...] = SPEEDS,
    duration: float | None = None,
    plant: str = "arm",
    mode: str = "sampled",
    control_rate: float | None = None,
    setting: SectionVISetting = SECTION_VI,
    progress: bool | None = None,
) -> ScenarioOutput:
    """Section VI, Figs. 11–13: PVFC with speed regulation vs DCCL at ω_d = 1, 2, 3 rad/s."""
    from pvfc.robots import scara

    _check_plant(plant)
    speeds = _speeds(speeds)
    setting = _with_rate(setting, control_rate)
    duration = _duration(setting.duration if duration is None else duration)
    since = min(setting.settle, 0.5 * duration)  # short runs: the second half
    model = scara()
    rig = ContourRig(model, plant, mode, duration, setting)
    runs: dict[str, SimulationResult] = {}
    metrics: dict[str, float] = {}
    rows = []
    bar = tqdm(
        total=2 * len(speeds),
        desc="contour-speed runs",
        disable=None if progress is None else not progress,
        leave=False,
    )
    for speed in speeds:
        for name in ("pvfc", "dccl"):
            label = f"{name}_w{speed:g}"
            meta = {"scenario": "contour-speed", "run": label, "plant": plant}
            runs[label] = rig.regulated_run(name, speed, progress=False, meta=meta)
            bar.update()
            numbers = rig.metrics(runs[label], speed, since)
            metrics.update({f"{label}_{key}": value for key, value in numbers.items()})
            rows.append((name.upper(), speed, numbers))
    bar.close()
    table = speed_table(rows, since)
    main = runs[f"pvfc_w{speeds[0]:g}"]
    main.meta.update({"speeds": list(speeds), "plant": plant, "setting": _as_dict(setting), "table": table})
    lines = [
        f"contour-speed (Section VI, Figs. 11–13): PVFC (δ = {setting.speed_gain:g}) vs DCCL, {plant} plant, "
        f"{mode} mode at {setting.control_rate:g} Hz{_effects_label(setting)}",
        *table.splitlines(),
    ]
    extras = {key: value for label, r in runs.items() for key, value in prefixed(label, r).items()}
    return ScenarioOutput(
        name="contour-speed",
        result=main,
        metrics=metrics,
        summary=lines,
        extras=extras,
        plot=lambda folder: drawn_by("section_vi_figures", "speed_figures")(runs, speeds, folder, table),
        text={"table.txt": table},
        scene=comparison_scene(  # the table of Figs. 11–13 animated: the controllers down, the speeds across
            model,
            {
                f"{name.upper()}, {speed:g} rad/s": runs[f"{name}_w{speed:g}"]
                for name in ("pvfc", "dccl")
                for speed in speeds
            },
            contour=_contour(setting),
            columns=len(speeds),
        ),
    )


def speed_table(rows, since: float) -> str:
    """The table of Figs. 11–13 in numbers: radial error, speed, time at the torque limit, oscillation.

    A run that oscillates (``oscillation_hz`` > 0,
    [`servo_metrics`][pvfc.experiments.section_vi.servo_metrics]) or sits at its torque limit has a contour
    error that is not a tracking error: the last two columns say so.
    """
    head = (
        f"  {'controller':10s} {'ω_d':>5s} {'RMS |q|−1':>10s} {'max ||q|−1|':>12s} {'mean ω':>8s}"
        f" {'at limit':>9s} {'osc. Hz':>8s}  (t > {since:g} s)"
    )
    body = [
        f"  {name:10s} {speed:5.1f} {m['rms_contour_error']:10.4f} {m['max_contour_error']:12.4f} {m['mean_speed']:8.3f}"
        f" {100 * m.get('torque_limit_fraction', 0.0):8.1f}% {m.get('oscillation_hz', 0.0):8.1f}"
        for name, speed, m in rows
    ]
    return "\n".join([head, *body])


OUTAGE_START, OUTAGE_LENGTH = 6.0, 1.0  # [s]


def outage(
    *,
    speed: float = 1.0,
    duration: float | None = None,
    plant: str = "arm",
    mode: str = "sampled",
    control_rate: float | None = None,
    setting: SectionVISetting = SECTION_VI,
    progress: bool | None = None,
) -> ScenarioOutput:
    """Section VI, Figs. 14–15: torques cut for 1 s mid-run; DCCL catches up, PVFC returns naturally."""
    from pvfc.robots import scara

    speed = finite_number("speed", speed, positive=True, unit="rad/s")

    setting = _with_rate(setting, control_rate)
    duration = _duration(setting.duration if duration is None else duration)
    cut = Outage(OUTAGE_START, OUTAGE_START + OUTAGE_LENGTH)
    if duration < cut.end + OUTAGE_LENGTH:
        raise InvalidParameterError(
            f"outage: duration = {duration:g} s; the outage on [{cut.start:g}, {cut.end:g}) s and the second "
            f"after it need at least {cut.end + OUTAGE_LENGTH:g} s"
        )
    _check_plant(plant)
    model = scara()
    rig = ContourRig(model, plant, mode, duration, setting)
    runs: dict[str, SimulationResult] = {}
    for name in ("pvfc", "dccl"):
        meta = {"scenario": "outage", "run": name, "plant": plant, "speed": speed}
        runs[name] = rig.regulated_run(name, speed, outages=[cut], progress=progress, meta=meta)
    metrics: dict[str, float] = {}
    lines = [
        f"outage (Section VI, Figs. 14–15): torques cut on [{cut.start:g}, {cut.end:g}) s, ω_d = {speed:g} rad/s, "
        f"{plant} plant{_effects_label(setting)}",
        "  contour deviation ||q| − 1| [rad]:   at the cut   at restore   max in 1 s after   max after   "
        "steady band (before the cut)",
    ]
    for name, result in runs.items():
        numbers = outage_metrics(result, cut)
        metrics.update({f"{name}_{key}": value for key, value in numbers.items()})
        lines.append(
            f"  {name.upper():34s} {numbers['deviation_at_cut']:10.4f} {numbers['deviation_at_restore']:11.4f} "
            f"{numbers['max_deviation_recovery']:16.4f} {numbers['max_deviation_after']:11.4f} "
            f"{numbers['steady_band']:12.4f}"
        )
    for name in runs:
        grew = metrics[f"{name}_max_deviation_recovery"] > metrics[f"{name}_deviation_at_restore"]
        lines.append(
            f"  {name.upper()} {'moved further from the contour' if grew else 'only closed in on the contour'} "
            "in the second after power returned"
        )
    main = runs["pvfc"]
    main.meta.update({"outage": [cut.start, cut.end], "setting": _as_dict(setting)})
    return ScenarioOutput(
        name="outage",
        result=main,
        metrics=metrics,
        summary=lines,
        extras=prefixed("dccl", runs["dccl"]),
        plot=lambda folder: drawn_by("section_vi_figures", "outage_figures")(runs, cut, folder),
        text={"table.txt": "\n".join(lines)},
        scene=comparison_scene(
            model, {"PVFC": runs["pvfc"], "DCCL": runs["dccl"]}, contour=_contour(setting)
        ),
    )


def outage_metrics(result: SimulationResult, cut: Outage) -> dict[str, float]:
    """How far from the contour the outage left the arm, and where it went once power returned [rad].

    The recovery window is as long as the outage. ``steady_band`` is the largest deviation over the
    2 s before the cut: the contour error the controller has anyway on this plant, to read the
    others against.
    """
    t = result.t
    error, speed = contour_arrays(result)
    deviation = np.abs(error)
    restore = int(np.searchsorted(t, cut.end))
    recovery = (t >= cut.end) & (t < cut.end + (cut.end - cut.start))
    band = (t >= cut.start - 2.0) & (t < cut.start)
    return {
        "deviation_at_cut": float(deviation[int(np.searchsorted(t, cut.start))]),
        "deviation_at_restore": float(deviation[restore]),
        "max_deviation_recovery": float(deviation[recovery].max()),
        "max_deviation_after": float(deviation[restore:].max()),
        "steady_band": float(deviation[band].max()),
        "speed_at_cut": float(speed[int(np.searchsorted(t, cut.start))]),
    }


def _check_plant(kind: str) -> None:
    if kind not in ("arm", "exact"):
        raise InvalidParameterError(f"Section VI plant {kind!r}; expected 'arm' or 'exact'")


def _duration(duration: float) -> float:
    """A run's length [s]: finite, > 0 and at most an hour (`pvfc.experiments.scenario_file.MAX_DURATION`)."""
    duration = finite_number("duration", duration, positive=True, unit="s")
    if duration > MAX_DURATION:
        raise InvalidParameterError(
            f"duration = {duration:g} s; expected at most {MAX_DURATION:g} s (a longer run would not end in "
            "any useful time)"
        )
    return duration


def _speeds(speeds: Any) -> tuple[float, ...]:
    """The commanded contouring speeds ω_d [rad/s]: at least one, each finite and > 0, none twice."""
    if isinstance(speeds, str) or not isinstance(speeds, tuple | list) or not speeds:
        raise InvalidParameterError(f"speeds = {speeds!r}; expected one or more speeds ω_d > 0 [rad/s]")
    checked = tuple(finite_number("speed ω_d", x, positive=True, unit="rad/s") for x in speeds)
    if len({f"{x:g}" for x in checked}) != len(checked):  # the runs are labelled pvfc_w{ω:g}
        raise InvalidParameterError(f"speeds = {list(speeds)}; expected each speed once")
    return checked


def _with_rate(setting: SectionVISetting, control_rate: float | None) -> SectionVISetting:
    return setting if control_rate is None else replace(setting, control_rate=float(control_rate))


def _as_dict(setting: SectionVISetting) -> dict[str, Any]:
    return asdict(setting)  # nested: the sensing and actuation settings as tables too
