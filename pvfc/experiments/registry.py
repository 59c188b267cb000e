"""Every ``pvfc run`` scenario, declared once: name, summary, function, command-line options, sweep.

``pvfc list``, the flags of ``pvfc run`` (and which scenario takes which), the call of the
scenario's function and [`sweepable`][pvfc.experiments.sweepable.sweepable] are all read from
`REGISTRY`; a new scenario is one `Scenario` here (plus, to sweep it, its
[`Sweepable`][pvfc.experiments.registry.Sweepable] builder). Importing this module imports no
scenario: a scenario's module (and matplotlib with it) is imported when it runs.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InvalidParameterError
from .scenario_file import check_value, nearest

if TYPE_CHECKING:
    from .output import ScenarioOutput

__all__ = ["OPTIONS", "REGISTRY", "Option", "Scenario", "Sweepable", "scenario", "swept"]


@dataclass(frozen=True)
class Option:
    """A flag of ``pvfc run`` and where its value goes.

    Attributes:
        flag: the flag (``--rate``).
        keyword: the scenario function's keyword that takes the value (``control_rate``).
        help: what it sets; ``pvfc run --help`` adds the scenarios that take it.
        type: turns the command line's text into the value (``float``, ``Path``; ``str`` with ``choices``).
        choices: the values it takes, if it takes a fixed few.
        metavar: the value's name in the help and in messages.
        setting: the sweep setting (dotted name) it sets the same way, if any: ``pvfc run two-task
            --rate 500`` and a sweep's ``"simulation.control_rate" = 500`` are one setting.
        convert: turns the parsed value into the function's argument (``--setting hardware`` →
            the setting's value), if it is not the value itself.
    """

    flag: str
    keyword: str
    help: str
    type: Callable[[str], Any] = str
    choices: tuple[str, ...] | None = None
    metavar: str | None = None
    setting: str | None = None
    convert: Callable[[Any], Any] | None = None

    def argument(self, value: Any) -> Any:
        """The scenario function's argument for the parsed ``value``."""
        return value if self.convert is None else self.convert(value)


def _section_vi_setting(name: str) -> object:
    """``--setting NAME``: Section VI's plant by name (`pvfc.experiments.section_vi.SETTINGS`)."""
    from .section_vi import SETTINGS

    return SETTINGS[name]


DURATION = Option("--duration", "duration", "simulated time [s]", float, setting="simulation.duration")
MODE = Option(
    "--mode",
    "mode",
    "integration mode (default: the scenario's, adaptive or sampled)",
    choices=("adaptive", "sampled"),
    setting="simulation.mode",
)
RATE = Option(
    "--rate",
    "control_rate",
    "sampled mode's controller rate [Hz]",
    float,
    metavar="CONTROL_RATE",
    setting="simulation.control_rate",
)
ENERGY = Option("--energy", "energy", "Ē [J]", float, setting="controller.energy")
FLYWHEEL_UPDATE = Option(
    "--flywheel-update",
    "flywheel_update",
    "sampled mode: how the flywheel is advanced between samples (default energy-consistent)",
    choices=("energy-consistent", "explicit"),
    setting="controller.flywheel_update",
)
PLANT = Option(
    "--plant",
    "plant",
    "two-task: pinocchio (default) or mujoco (sampled mode); Section VI: arm (default: friction, "
    "mismatch, limits) or exact",
    choices=("pinocchio", "mujoco", "arm", "exact"),
    setting="plant.kind",
)
SPEED = Option(
    "--speed", "speed", "the commanded contouring speed ω_d [rad/s]", float, setting="desired_speed"
)
SETTING = Option(
    "--setting",
    "setting",
    "the paper's plant (default) or with a direct-drive arm's sensing, delay and actuators",
    choices=("paper", "hardware"),
    setting="setting",
    convert=_section_vi_setting,
)
DESIRED_SPEED = Option(
    "--desired-speed",
    "desired_speed",
    "the commanded contouring speed ω_d [rad/s]",
    float,
    setting="desired_speed",
)
SHAPE = Option(
    "--shape",
    "shape",
    "the LASA handwriting shape (e.g. Angle, GShape, Sshape)",
    metavar="NAME",
    setting="shape",
)
ROBOT = Option(
    "--robot",
    "robot",
    "scara (the field in joint space) or panda (the hand in a horizontal square)",
    choices=("scara", "panda"),
    setting="robot",
)
TASK = Option(
    "--task",
    "task",
    "compare: the task (circle, lasa, figure-eight or wall)",
    choices=("circle", "lasa", "figure-eight", "wall"),
    setting="task",
)
CONTROLLER = Option(
    "--controller",
    "controller",
    "compare: one controller (default: all four)",
    choices=("pvfc", "passive-ds", "tank-impedance", "dccl"),
    setting="controller",
)
CONDITION = Option(
    "--condition",
    "condition",
    "compare: the plant's condition (default nominal)",
    choices=("nominal", "pushes", "inertia-0.8", "inertia-1.2", "payload", "hardware"),
    setting="condition",
)
CONFIG = Option("--config", "config", "a TOML scenario file", Path, metavar="FILE.toml")
URDF = Option("--urdf", "urdf", "a robot description to drive: a URDF, a .xacro or an MJCF .xml", metavar="PATH")

#: every option, in the order ``pvfc run --help`` lists them
OPTIONS: tuple[Option, ...] = (
    DURATION,
    MODE,
    RATE,
    ENERGY,
    FLYWHEEL_UPDATE,
    PLANT,
    SPEED,
    SETTING,
    DESIRED_SPEED,
    SHAPE,
    ROBOT,
    TASK,
    CONTROLLER,
    CONDITION,
    CONFIG,
    URDF,
)


@dataclass(frozen=True)
class Sweepable:
    """A scenario's settings (name → default) and how to run it at a complete set of them.

    ``checks`` gives, per setting, what its value must be (a finite number ≥ 0, one of some
    names…; [`pvfc.experiments.scenario_file`][pvfc.experiments.scenario_file]'s checks); ``validate`` checks
    a complete set as a whole (two settings that must agree). Both run in
    [`complete`][pvfc.experiments.registry.Sweepable.complete], so a sweep refuses a bad value by name before
    any case runs.
    """

    defaults: Mapping[str, Any]
    run: Callable[[Mapping[str, Any]], dict[str, float]]
    checks: Mapping[str, Callable[[Any], None]] = field(default_factory=dict)
    validate: Callable[[Mapping[str, Any], str], None] | None = None

    def complete(self, settings: Mapping[str, Any], scenario: str) -> dict[str, Any]:
        """The defaults overridden by ``settings``, checked; an unknown name gets the nearest valid one."""
        for name in settings:
            if name not in self.defaults:
                raise InvalidParameterError(
                    f"scenario {scenario!r} has no setting {name!r}{nearest(name, self.defaults)}"
                )
        complete = {**self.defaults, **settings}
        for name, value in complete.items():
            if name in self.checks and not (value is None and self.defaults[name] is None):
                check_value(name, value, self.checks[name], f"scenario {scenario!r}")
        if self.validate is not None:
            self.validate(complete, scenario)
        return complete


@dataclass(frozen=True)
class Scenario:
    """One ``pvfc run`` scenario.

    Attributes:
        name: its name on the command line.
        summary: its line in ``pvfc list`` (the first line of its function's docstring).
        target: its function, ``module:name`` within [`pvfc.experiments`][pvfc.experiments] (imported when
            run); it takes the options' keywords and ``progress`` and returns a ScenarioOutput.
        options: the flags it takes; any other is refused by name.
        mode: its integration mode without ``--mode`` (``--rate`` is refused in adaptive mode);
            None when its own input decides (``custom``'s file).
        study: the builder of its sweep settings and runner, a
            [`Sweepable`][pvfc.experiments.registry.Sweepable] (``module:name`` as ``target``), or
            None when it cannot be swept.
        study_file: the builder takes the scenario's file (``custom``: ``config = PATH``).
        needs_one_of: it needs at least one of these options.
        file_name: the name of its files for the given options (default: its name).
        checks_visuals: its function takes ``visuals=True`` to check the robot's meshes before the
            run (``custom``: a user's URDF; the shipped robots' meshes are there).
    """

    name: str
    summary: str
    target: str
    options: tuple[Option, ...]
    mode: str | None = None
    study: str | None = None
    study_file: bool = False
    needs_one_of: tuple[Option, ...] = ()
    file_name: Callable[[Mapping[str, Any]], str] | None = None
    checks_visuals: bool = False

    def function(self) -> Callable[..., ScenarioOutput]:
        """The scenario's function (its module imported now)."""
        return _resolve(self.target)

    def run(
        self, values: Mapping[str, Any], progress: bool | None = None, visuals: bool = False
    ) -> ScenarioOutput:
        """Run it with ``values`` (keyword → parsed value) of the options it takes.

        ``visuals``: an animation will be drawn, so a scenario that can check its robot's meshes
        before the run does.
        """
        taken = {option.keyword: option for option in self.options}
        unknown = sorted(set(values) - set(taken))
        if unknown:
            raise InvalidParameterError(f"scenario {self.name!r} does not take {', '.join(unknown)}")
        arguments = {keyword: taken[keyword].argument(value) for keyword, value in values.items()}
        if visuals and self.checks_visuals:
            arguments["visuals"] = True
        return self.function()(progress=progress, **arguments)

    def output_name(self, values: Mapping[str, Any]) -> str:
        """The name of the files it writes for these option values."""
        return self.name if self.file_name is None else self.file_name(values)

    def sweepable(self, config: str | Path | None = None) -> Sweepable:
        """Its sweep settings and runner; a file-built one (``custom``) needs ``config``."""
        if self.study is None:
            raise InvalidParameterError(
                f"scenario {self.name!r} cannot be swept (the scenarios a sweep runs: "
                f"{', '.join(sorted(swept()))})"
            )
        build = _resolve(self.study)
        if not self.study_file:
            return build()
        if config is None:
            raise InvalidParameterError(
                f"a sweep of the {self.name} scenario needs its scenario file: config = PATH"
            )
        return build(config)


def _resolve(target: str) -> Any:
    """``module:name`` within `pvfc.experiments`, imported now (named, so this module imports none)."""
    module, _, attribute = target.partition(":")
    return getattr(importlib.import_module(f"{__package__}.{module}"), attribute)


def _custom_name(values: Mapping[str, Any]) -> str:
    from .custom import custom_name

    return custom_name(values.get("config"), values.get("urdf"))


_SECTION_VI = (DURATION, MODE, RATE, PLANT, SETTING)
_TASK = (DESIRED_SPEED, DURATION, MODE, RATE, ENERGY)
_EIGHT = (DURATION, MODE, RATE, ENERGY)

#: scenario name → its declaration
REGISTRY: dict[str, Scenario] = {
    entry.name: entry
    for entry in (
        Scenario(
            "two-task",
            "Section V: one field, two tasks, the sign of γ choosing between them (Figs. 5–8).",
            "two_task:two_task",
            (DURATION, MODE, RATE, ENERGY, FLYWHEEL_UPDATE, PLANT),
            mode="adaptive",
            study="sweepable:two_task_study",
        ),
        Scenario(
            "contour-push",
            "Section VI, Figs. 9–10: PVFC without speed regulation, pushed twice by hand; ω steps up.",
            "section_vi:contour_push",
            _SECTION_VI,
            mode="sampled",
            study="sweepable:contour_push_study",
        ),
        Scenario(
            "contour-speed",
            "Section VI, Figs. 11–13: PVFC with speed regulation vs DCCL at ω_d = 1, 2, 3 rad/s.",
            "section_vi:contour_speed",
            _SECTION_VI,
            mode="sampled",
            study="sweepable:contour_speed_study",
        ),
        Scenario(
            "outage",
            "Section VI, Figs. 14–15: torques cut for 1 s mid-run; DCCL catches up, PVFC returns naturally.",
            "section_vi:outage",
            (SPEED, *_SECTION_VI),
            mode="sampled",
            study="sweepable:outage_study",
        ),
        Scenario(
            "panda-circle",
            "The Panda's hand on a horizontal circle: task-space PVFC, gravity compensation, speed regulation.",
            "task_circle:panda_circle",
            _TASK,
            mode="adaptive",
            study="sweepable:panda_circle_study",
        ),
        Scenario(
            "ur5-circle",
            "A UR5's tool0 on a horizontal circle: task-space PVFC, gravity compensation, speed regulation.",
            "task_circle:ur5_circle",
            _TASK,
            mode="adaptive",
            study="sweepable:ur5_circle_study",
        ),
        Scenario(
            "figure-eight",
            "The SCARA on a joint-space figure eight: suspended PVFC against the plain nearest-point field.",
            "figure_eight:figure_eight",
            _EIGHT,
            mode="sampled",
        ),
        Scenario(
            "panda-figure-eight",
            "The Panda's hand on a horizontal figure eight (12 × 6 cm half-extents), suspended PVFC.",
            "figure_eight:panda_figure_eight",
            _EIGHT,
            mode="sampled",
        ),
        Scenario(
            "lasa",
            "A LASA shape learned as a field and driven by PVFC, against a replayed clock and DCCL, each pushed.",
            "lasa:lasa",
            (SHAPE, ROBOT, DURATION, RATE),
            mode="sampled",
            study="sweepable:lasa_study",
        ),
        Scenario(
            "compare",
            "PVFC, PassiveDS, the tank impedance tracker and DCCL on one task under one condition, same plant and speed.",
            "compare:compare",
            (TASK, CONTROLLER, CONDITION, DURATION),
            mode="sampled",
            study="compare_sweep:compare_study",
        ),
        Scenario(
            "custom",
            'PVFC on any robot, from a TOML scenario file (its keys: docs/scenarios.md, "A scenario file") or just a URDF.',
            "custom:custom",
            (CONFIG, URDF, DURATION, MODE, RATE),
            study="sweepable:custom_study",
            study_file=True,
            needs_one_of=(URDF, CONFIG),
            file_name=_custom_name,
            checks_visuals=True,
        ),
    )
}


def swept() -> list[str]:
    """The scenarios a sweep can run."""
    return [name for name, entry in REGISTRY.items() if entry.study is not None]


def scenario(name: str, choices: Iterable[str] | None = None) -> Scenario:
    """The scenario called ``name``; an unknown name gets the nearest of ``choices`` (default: all)."""
    if name not in REGISTRY:
        raise InvalidParameterError(
            f"unknown scenario {name!r}{nearest(name, REGISTRY if choices is None else choices)}"
        )
    return REGISTRY[name]
