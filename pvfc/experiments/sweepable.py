"""Every ``pvfc run`` scenario as a function of named settings, for sweeps.

A setting has a dotted name (``plant.inertia_scale``, ``controller.gamma``, ``desired_speed``,
``initial.q``…) and a default; a scenario's [`Sweepable`][pvfc.experiments.registry.Sweepable] (built by the
function its `pvfc.experiments.registry.REGISTRY` entry names;
[`sweepable`][pvfc.experiments.sweepable.sweepable], and `SWEEPABLE` for the scenarios that need no file)
gives the names it knows and a runner that takes a complete ``{name: value}`` mapping and returns the
scenario's metrics (the numbers ``pvfc run`` prints for it). Per-joint settings (``plant.coulomb``,
``plant.inertia_scale``) accept one number for every joint.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..control import PiecewiseConstant
from ..errors import InvalidParameterError
from . import registry
from .registry import Sweepable
from .scenario_file import (
    ARRAY_TABLES,
    MAX_CONTROL_RATE,
    MAX_DURATION,
    TABLES,
    check_scenario,
    choice,
    flag,
    nearest,
    number,
    numbers,
    per_joint,
)

__all__ = [
    "SWEEPABLE",
    "Sweepable",
    "contour_push_study",
    "contour_speed_study",
    "custom_study",
    "lasa_study",
    "outage_study",
    "panda_circle_study",
    "sweepable",
    "two_task_study",
    "ur5_circle_study",
]

SWEEPABLE: dict[str, Sweepable]  # scenario name → its settings and runner (module __getattr__, below)


# ---------------------------------------------------------------------------- Section VI
#: dotted name → field of :class:`~pvfc.experiments.section_vi.SectionVISetting`
_SECTION_VI_FIELDS = {
    "controller.energy": "energy",
    "controller.flywheel_inertia": "flywheel_inertia",
    "controller.gamma": "gamma",
    "controller.speed_gain": "speed_gain",
    "controller.compensation_fraction": "compensation_fraction",
    "field.normal_gain": "normal_gain",
    "plant.coulomb": "coulomb",
    "plant.viscous": "viscous",
    "plant.friction_smoothing": "friction_smoothing",
    "plant.inertia_scale": "inertia_scale",
    "simulation.control_rate": "control_rate",
    "simulation.duration": "duration",
    "simulation.settle": "settle",
    "dccl.position_gain": "position_gain",
    "dccl.velocity_gain": "velocity_gain",
    "dccl.sliding_gain": "sliding_gain",
    "dccl.nonlinear_gain": "nonlinear_gain",
    "controller.delay_aware": "delay_aware",
}
_PER_JOINT = ("coulomb", "viscous", "inertia_scale")
#: dotted name → field of the setting's Sensing or Actuation (pvfc.simulation.hardware)
_HARDWARE_FIELDS = {
    "sensing.counts_per_revolution": ("sensing", "counts_per_revolution"),
    "sensing.velocity_cutoff": ("sensing", "velocity_cutoff"),
    "sensing.position_noise": ("sensing", "position_noise"),
    "sensing.velocity_noise": ("sensing", "velocity_noise"),
    "actuation.delay_samples": ("actuation", "delay_samples"),
    "actuation.lag": ("actuation", "lag"),
    "actuation.torque_step": ("actuation", "torque_step"),
    "actuation.ripple": ("actuation", "ripple"),
}


def _section_vi_defaults(desired_speed: float | None) -> dict[str, Any]:
    from .section_vi import SECTION_VI

    defaults: dict[str, Any] = {name: getattr(SECTION_VI, key) for name, key in _SECTION_VI_FIELDS.items()}
    defaults.update({name: None for name in _HARDWARE_FIELDS})  # None: the base setting's own
    defaults.update(
        {"setting": "paper", "plant.kind": "arm", "simulation.mode": "sampled", "dccl.match_speed": False}
    )
    if desired_speed is not None:
        defaults["desired_speed"] = desired_speed
    return defaults


_DURATION = number(0.0, above=True, high=MAX_DURATION, unit="s")
_RATE = number(0.0, above=True, high=MAX_CONTROL_RATE, unit="Hz")
_SECTION_VI_CHECKS: dict[str, Callable[[Any], None]] = {
    "desired_speed": number(0.0, above=True, unit="rad/s"),  # the circle run counter-clockwise
    "controller.energy": number(0.0, above=True, unit="J"),
    "controller.flywheel_inertia": number(0.0, above=True, unit="kg·m²"),
    "controller.gamma": number(),
    "controller.speed_gain": number(0.0),
    "controller.compensation_fraction": number(0.0),
    "controller.delay_aware": flag,
    "field.normal_gain": number(0.0),
    "plant.coulomb": per_joint(2, 0.0),
    "plant.viscous": per_joint(2, 0.0),
    "plant.friction_smoothing": number(0.0, unit="rad/s"),
    "plant.inertia_scale": per_joint(2, 0.0, above=True),
    "plant.kind": choice("arm", "exact"),
    "simulation.control_rate": _RATE,
    "simulation.duration": _DURATION,
    "simulation.settle": number(0.0, high=MAX_DURATION, unit="s"),
    "simulation.mode": choice("adaptive", "sampled"),
    "dccl.position_gain": number(0.0),
    "dccl.velocity_gain": number(0.0),
    "dccl.sliding_gain": number(0.0),
    "dccl.nonlinear_gain": number(0.0),
    "dccl.match_speed": flag,
}


def _section_vi_checks() -> dict[str, Callable[[Any], None]]:
    from .section_vi import SETTINGS

    return {**_SECTION_VI_CHECKS, "setting": choice(*SETTINGS)}


def _section_vi_setting(settings: Mapping[str, Any]) -> Any:
    from .section_vi import SECTION_VI, SETTINGS

    if settings["setting"] not in SETTINGS:
        raise InvalidParameterError(
            f"setting = {settings['setting']!r}{nearest(str(settings['setting']), SETTINGS)}"
        )
    base = SETTINGS[settings["setting"]]
    fields: dict[str, Any] = {}
    for name, key in _SECTION_VI_FIELDS.items():
        value = settings[name]
        if value == getattr(SECTION_VI, key):
            continue  # the default: the base setting keeps its own
        if key in _PER_JOINT:
            value = tuple(value) if isinstance(value, list | tuple) else (value, value)
        fields[key] = value
    hardware: dict[str, dict[str, Any]] = {"sensing": {}, "actuation": {}}
    for name, (part, key) in _HARDWARE_FIELDS.items():
        if settings[name] is not None:
            hardware[part][key] = settings[name]
    return replace(
        base,
        **fields,
        sensing=replace(base.sensing, **hardware["sensing"]),
        actuation=replace(base.actuation, **hardware["actuation"]),
    )


def _section_vi_validate(pushed: bool) -> Callable[[Mapping[str, Any], str], None]:
    """A Section VI scenario's settings checked as its run will check them, before any case runs.

    The setting is built (the sensing's and actuation's own checks: a delay of 2.5 samples, a
    cutoff of 0 Hz); a pushed scenario refuses the hardware effects (its pushes are force windows,
    which they would delay); a settle time given explicitly must be at most half the duration (a
    run takes its metrics after min(settle, duration/2), so a longer one would be cut silently).
    """

    def validate(settings: Mapping[str, Any], scenario: str) -> None:
        from .section_vi import SECTION_VI, SETTINGS

        try:
            setting = _section_vi_setting(settings)
        except InvalidParameterError as err:
            raise InvalidParameterError(f"scenario {scenario!r}: {err}") from None
        if pushed and (setting.sensing != SECTION_VI.sensing or setting.actuation != SECTION_VI.actuation):
            raise InvalidParameterError(
                f"scenario {scenario!r}: setting = {settings['setting']!r} (sensing and actuation effects) cannot be "
                "pushed: the pushes are force windows, which the effects' plant would delay and lag; expected "
                "setting 'paper' (outage and contour-speed take 'hardware')"
            )
        settle, duration = settings["simulation.settle"], settings["simulation.duration"]
        base = SETTINGS[settings["setting"]]  # known: the setting was built above
        if (
            settle not in (SECTION_VI.settle, base.settle)
            and duration is not None
            and settle > 0.5 * duration
        ):
            raise InvalidParameterError(
                f"scenario {scenario!r}: simulation.settle = {settle:g} s with simulation.duration = {duration:g} s; "
                f"the metrics are taken after min(settle, duration/2): expected settle ≤ {0.5 * duration:g} s"
            )

    return validate


def _contour_speed(settings: Mapping[str, Any]) -> dict[str, float]:
    """PVFC and DCCL at ω_d, and DCCL again at PVFC's achieved speed (``dccl_matched_*``).

    Under friction PVFC falls short of ω_d, so comparing at the commanded speed alone favours it.
    Beside each contour error, ``{controller}_torque_limit_fraction``, ``_oscillation_hz`` and
    ``_oscillation_rms`` ([`servo_metrics`][pvfc.experiments.section_vi.servo_metrics]) say whether the run
    sat at its torque limit or oscillated: then its contour error is not a tracking error.
    """
    from pvfc.robots import scara

    from .section_vi import ContourRig, contour_speed

    speed = float(settings["desired_speed"])
    setting = _section_vi_setting(settings)
    output = contour_speed(
        speeds=(speed,),
        plant=settings["plant.kind"],
        mode=settings["simulation.mode"],
        setting=setting,
        progress=False,
    )
    metrics: dict[str, float] = {}
    for controller in ("pvfc", "dccl"):  # pvfc_w2_rms_contour_error → pvfc_rms_contour_error
        prefix = f"{controller}_w{speed:g}_"
        for key, value in output.metrics.items():
            if key.startswith(prefix):
                metrics[f"{controller}_{key[len(prefix) :]}"] = value
        metrics[f"{controller}_speed_shortfall"] = speed - metrics[f"{controller}_mean_speed"]
    if settings["dccl.match_speed"]:
        achieved = metrics["pvfc_mean_speed"]
        rig = ContourRig(
            scara(), settings["plant.kind"], settings["simulation.mode"], setting.duration, setting
        )
        matched = rig.regulated_run("dccl", achieved, progress=False)
        since = min(setting.settle, 0.5 * setting.duration)
        metrics.update(
            {f"dccl_matched_{key}": value for key, value in rig.metrics(matched, achieved, since).items()}
        )
    return metrics


def _outage(settings: Mapping[str, Any]) -> dict[str, float]:
    from .section_vi import outage

    output = outage(
        speed=float(settings["desired_speed"]),
        plant=settings["plant.kind"],
        mode=settings["simulation.mode"],
        setting=_section_vi_setting(settings),
        progress=False,
    )
    return dict(output.metrics)


def _contour_push(settings: Mapping[str, Any]) -> dict[str, float]:
    from .section_vi import contour_push

    output = contour_push(
        plant=settings["plant.kind"],
        mode=settings["simulation.mode"],
        setting=_section_vi_setting(settings),
        progress=False,
    )
    return dict(output.metrics)


# ---------------------------------------------------------------------------- Section V
_TWO_TASK_CHECKS: dict[str, Callable[[Any], None]] = {
    "initial.q": numbers(2, "rad"),
    "initial.v": numbers(2, "rad/s"),
    "controller.energy": number(0.0, above=True, unit="J"),
    "controller.gamma": number(),
    "controller.flywheel_inertia": number(0.0, above=True, unit="kg·m²"),
    "controller.flywheel_update": choice("energy-consistent", "explicit"),
    "simulation.duration": _DURATION,
    "simulation.mode": choice("adaptive", "sampled"),
    "simulation.control_rate": _RATE,
    "plant.kind": choice("pinocchio", "mujoco"),
}


def _two_task_defaults() -> dict[str, Any]:
    from .two_task import TWO_TASK

    return {
        "initial.q": list(TWO_TASK.q0),
        "initial.v": list(TWO_TASK.v0),
        "controller.energy": TWO_TASK.energy,
        "controller.gamma": TWO_TASK.gamma.values[0],  # γ before the switch; −γ after it
        "controller.flywheel_inertia": TWO_TASK.flywheel_inertia,
        "controller.flywheel_update": "energy-consistent",
        "simulation.duration": TWO_TASK.duration,
        "simulation.mode": "adaptive",
        "simulation.control_rate": 1000.0,
        "plant.kind": "pinocchio",
    }


def _two_task(settings: Mapping[str, Any]) -> dict[str, float]:
    from .two_task import TWO_TASK, two_task

    gamma = float(settings["controller.gamma"])
    setting = replace(
        TWO_TASK,
        q0=tuple(settings["initial.q"]),
        v0=tuple(settings["initial.v"]),
        energy=float(settings["controller.energy"]),
        flywheel_inertia=float(settings["controller.flywheel_inertia"]),
        gamma=PiecewiseConstant(values=(gamma, -gamma), switch_times=TWO_TASK.gamma.switch_times),
        duration=float(settings["simulation.duration"]),
    )
    output = two_task(
        mode=settings["simulation.mode"],
        control_rate=float(settings["simulation.control_rate"]),
        flywheel_update=settings["controller.flywheel_update"],
        plant=settings["plant.kind"],
        setting=setting,
        progress=False,
    )
    return dict(output.metrics)


# ---------------------------------------------------------------------------- task space
_TASK_CHECKS: dict[str, Callable[[Any], None]] = {
    "desired_speed": number(0.0, above=True, unit="rad/s"),
    "controller.energy": number(0.0, above=True, unit="J"),  # or None: suggest_energy
    "simulation.duration": _DURATION,
    "simulation.mode": choice("adaptive", "sampled"),
    "simulation.control_rate": _RATE,
}
_TASK_DEFAULTS = {
    "desired_speed": 2.0,
    "controller.energy": None,  # None: suggest_energy over the working region
    "simulation.duration": 10.0,
    "simulation.mode": "adaptive",
    "simulation.control_rate": 1000.0,
}


def _task_circle(arm: str) -> Callable[[Mapping[str, Any]], dict[str, float]]:
    def run(settings: Mapping[str, Any]) -> dict[str, float]:
        from .task_circle import task_circle

        output = task_circle(
            arm,
            desired_speed=float(settings["desired_speed"]),
            duration=float(settings["simulation.duration"]),
            mode=settings["simulation.mode"],
            control_rate=float(settings["simulation.control_rate"]),
            energy=settings["controller.energy"],
            progress=False,
        )
        return dict(output.metrics)

    return run


# ---------------------------------------------------------------------------- LASA
#: dotted name → field of :class:`~pvfc.experiments.lasa.LasaSetting`
_LASA_FIELDS = {
    "field.components": "components",
    "controller.convergence_rate": "convergence_rate",
    "push.starts": "pushed",
    "push.fraction": "push_fraction",
    "push.duration": "push_duration",
    "push.speed": "push_speed",
    "push.direction": "push_direction",
}


def _lasa_defaults() -> dict[str, Any]:
    from .lasa import LASA

    defaults: dict[str, Any] = {
        "shape": "Angle",
        "robot": "scara",
        "simulation.duration": None,  # None: LASA.duration_factor × the shape's longest demonstration
        "simulation.control_rate": 1000.0,
    }
    defaults.update({name: getattr(LASA, key) for name, key in _LASA_FIELDS.items()})
    return defaults


def _lasa_checks() -> dict[str, Callable[[Any], None]]:
    from .lasa_data import lasa_names
    from .lasa_rig import ROBOTS

    return {
        "shape": choice(*lasa_names()),
        "robot": choice(*ROBOTS),
        "simulation.duration": _DURATION,
        "simulation.control_rate": _RATE,
        "field.components": number(1.0),
        "controller.convergence_rate": number(0.0, above=True, unit="1/s"),
        "push.starts": number(0.0, high=7.0),
        "push.fraction": number(0.0, high=1.0),
        "push.duration": number(0.0, above=True, unit="s"),
        "push.speed": number(0.0),
        "push.direction": choice("across", "against"),
    }


def _lasa(settings: Mapping[str, Any]) -> dict[str, float]:
    from .lasa import LASA, lasa

    fields = {key: settings[name] for name, key in _LASA_FIELDS.items()}
    fields["components"], fields["pushed"] = int(fields["components"]), int(fields["pushed"])
    output = lasa(
        shape=settings["shape"],
        robot=settings["robot"],
        duration=settings["simulation.duration"],
        control_rate=float(settings["simulation.control_rate"]),
        setting=replace(LASA, **fields),
        progress=False,
    )
    return dict(output.metrics)


# ---------------------------------------------------------------------------- custom
def _custom(config: str | Path) -> Sweepable:
    """A custom scenario file: any ``table.key`` of the file's tables, defaults from the file."""
    from .scenario_file import read_scenario_file

    spec = read_scenario_file(config)
    defaults = {
        f"{table}.{key}": spec.get(table, {}).get(key)
        for table, keys in TABLES.items()
        if table not in ARRAY_TABLES
        for key in keys
    }

    def run(settings: Mapping[str, Any]) -> dict[str, float]:
        from .custom import custom

        given = {name: value for name, value in settings.items() if value is not None}
        return dict(custom(config, settings=given, progress=False).metrics)

    def validate(settings: Mapping[str, Any], scenario: str) -> None:
        """The file with the settings in, checked as the run will check it (types, ranges, pairs)."""
        merged = {table: dict(content) for table, content in spec.items() if table not in ARRAY_TABLES}
        for name, value in settings.items():
            if value is not None:
                table, _, key = name.partition(".")
                merged.setdefault(table, {})[key] = value
        check_scenario({**spec, **merged}, str(config))

    return Sweepable(defaults, run, validate=validate)


@functools.cache
def two_task_study() -> Sweepable:
    """Section V's settings (`pvfc.experiments.two_task.TWO_TASK`) and runner."""
    return Sweepable(_two_task_defaults(), _two_task, _TWO_TASK_CHECKS)


@functools.cache
def contour_push_study() -> Sweepable:
    """Section VI's settings, for Figs. 9–10's pushes."""
    return Sweepable(
        _section_vi_defaults(None), _contour_push, _section_vi_checks(), _section_vi_validate(True)
    )


@functools.cache
def contour_speed_study() -> Sweepable:
    """Section VI's settings at one ω_d (default 2 rad/s), PVFC against DCCL."""
    return Sweepable(
        _section_vi_defaults(2.0), _contour_speed, _section_vi_checks(), _section_vi_validate(False)
    )


@functools.cache
def outage_study() -> Sweepable:
    """Section VI's settings at ω_d (default 1 rad/s), the torques cut for 1 s."""
    return Sweepable(_section_vi_defaults(1.0), _outage, _section_vi_checks(), _section_vi_validate(False))


@functools.cache
def panda_circle_study() -> Sweepable:
    """The Panda's circle: ω_d, Ē, the run's length and mode."""
    return Sweepable(_TASK_DEFAULTS, _task_circle("panda"), _TASK_CHECKS)


@functools.cache
def ur5_circle_study() -> Sweepable:
    """The UR5's circle: ω_d, Ē, the run's length and mode."""
    return Sweepable(_TASK_DEFAULTS, _task_circle("ur5"), _TASK_CHECKS)


@functools.cache
def lasa_study() -> Sweepable:
    """The LASA experiment: the shape, the robot, the runs' length and rate, the field's size, the push."""
    return Sweepable(_lasa_defaults(), _lasa, _lasa_checks())


def custom_study(config: str | Path) -> Sweepable:
    """A custom scenario file's settings: any ``table.key`` of its tables, defaults from the file."""
    return _custom(config)


def sweepable(scenario: str, config: str | Path | None = None) -> Sweepable:
    """The scenario's settings and runner; ``custom`` needs ``config``, its TOML scenario file.

    Read from the scenario's `pvfc.experiments.registry.REGISTRY` entry (its ``study``).
    """
    return registry.scenario(scenario, choices=registry.swept()).sweepable(config)


def __getattr__(name: str) -> Any:
    """`SWEEPABLE`, built when first read (building imports the scenarios' modules)."""
    if name == "SWEEPABLE":
        return {
            scenario: entry.sweepable()
            for scenario, entry in registry.REGISTRY.items()
            if entry.study is not None and not entry.study_file
        }
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
