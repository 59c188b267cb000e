"""PVFC on any robot from a TOML scenario file or a bare URDF: ``pvfc run custom``."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from pvfc.fields import JointCircleField, RegulationField, VelocityField

from ..control import PVFC, gamma_for_rate, suggest_energy
from ..errors import (
    DimensionError,
    InvalidParameterError,
    MissingDependencyError,
    NonFiniteError,
    ResourceNotFoundError,
    URDFError,
)
from ..model.loading import (
    ExampleRobotDescription,
    LoadOptions,
    MJCFDescription,
    URDFDescription,
    XacroDescription,
)
from ..model.robot import Robot
from ..simulation import ForceWindow, Outage, SimulationResult, format_energy_report, push, simulate
from ..viz.plotting import run_figures
from .output import ScenarioOutput, run_scene
from .scenario_file import (
    ARRAY_TABLES,
    ROBOT_SOURCES,
    SIMULATION_DEFAULTS,
    TABLES,
    check_scenario,
    read_scenario_file,
)

__all__ = ["DEFAULT_CONVERGENCE_RATE", "custom", "custom_name"]

#: 2γĒ [1/s] when the file gives neither gamma nor convergence_rate: ē_β decays as e^(−4βt) near the field
DEFAULT_CONVERGENCE_RATE = 4.0


def custom(
    config: str | Path | None = None,
    *,
    urdf: str | None = None,
    settings: Mapping[str, Any] | None = None,
    progress: bool | None = None,
    visuals: bool = False,
    **overrides: Any,
) -> ScenarioOutput:
    """PVFC on any robot, from a TOML scenario file (its keys: docs/scenarios.md, "A scenario file") or just a URDF.

    With only ``urdf``, the field is a joint-space circle of radius 0.5 rad on the first two joints
    around the middle of their range, the other joints held there, with gravity compensation, Ē
    from [`suggest_energy`][pvfc.suggest_energy], γ from the convergence rate 2γĒ =
    `DEFAULT_CONVERGENCE_RATE` (Theorem 1: the rate ē_β decays at near the field, whatever the
    robot's scale), and a small push at t = 2 s. ``urdf`` may name a ``.xacro`` or an MJCF ``.xml``
    too: its suffix says which. ``visuals`` checks the
    robot's visual meshes before the run (``pvfc run custom --html`` asks it: the animation will load
    them), so a missing mesh is refused by name before the run, not after it.
    """
    unknown = sorted(set(overrides) - set(SIMULATION_DEFAULTS))
    if unknown:
        raise InvalidParameterError(
            f"custom takes no option {', '.join(repr(name) for name in unknown)}; its options are "
            f"{', '.join(SIMULATION_DEFAULTS)} (the rest is the scenario file's)"
        )
    if urdf is not None and (
        not isinstance(urdf, str | os.PathLike) or isinstance(urdf, bytes) or not str(urdf)
    ):
        raise InvalidParameterError(f"urdf = {urdf!r}; expected a path to a URDF file")
    spec = read_scenario_file(config) if config is not None else {}
    for name, value in (settings or {}).items():  # "table.key" = value, as a sweep sets them
        table, dot, key = name.partition(".")
        if not dot or table in ARRAY_TABLES:
            raise InvalidParameterError(
                f"custom setting {name!r}; expected 'table.key' of the tables {', '.join(t for t in TABLES if t not in ARRAY_TABLES)}"
            )
        entry = spec.setdefault(table, {})
        if not isinstance(entry, dict):
            raise InvalidParameterError(f"{config}: {table} must be a table, [{table}]")
        entry[key] = value
    given = {
        key: value for key, value in overrides.items() if value is not None
    }  # --duration, --mode, --rate
    if given:
        spec["simulation"] = {**spec.get("simulation", {}), **given}
    check_scenario(spec, str(config) if config else "custom")
    try:
        return _run_spec(spec, config, urdf, progress, visuals)
    except (InvalidParameterError, NonFiniteError, DimensionError) as err:
        if (
            config is None
            or type(err) not in (InvalidParameterError, NonFiniteError, DimensionError)
            or str(err).startswith(f"{config}:")
        ):
            raise  # URDF and energy errors name their own source, the robot's its key
        raise type(err)(f"{config}: {err}") from None


def _run_spec(
    spec: dict[str, Any],
    config: str | Path | None,
    urdf: str | None,
    progress: bool | None,
    visuals: bool = False,
) -> ScenarioOutput:
    robot_spec = spec.get("robot", {})
    if urdf:  # the flag's description replaces the file's, of whichever kind its suffix says
        robot_spec = {key: value for key, value in robot_spec.items() if key not in ROBOT_SOURCES}
        robot_spec[_kind_of(urdf)] = urdf
    robot = _robot_from_spec(robot_spec, config, "--urdf" if urdf else "[robot] urdf")
    if visuals:
        try:
            robot.visuals.check_meshes()  # a missing or confined-out mesh: URDFError naming link and file
        except URDFError as err:
            raise type(err)(err.source, err.element, _in_file_terms(err.problem)) from None
    _check_lengths(spec, robot)
    middle = _middle(robot)
    field_ = _field_from_spec(spec.get("field", {}), robot, middle)
    ctrl = spec.get("controller", {})
    initial = spec.get("initial", {})
    q0 = np.array(initial.get("q", middle + _circle_offset(field_, robot)), dtype=float)
    v0 = np.array(initial.get("v", np.zeros(robot.nv)), dtype=float)
    sim = {**SIMULATION_DEFAULTS, **spec.get("simulation", {})}
    energy = _energy(ctrl.get("energy", "auto"), robot, field_, middle)
    controller = PVFC(
        robot,
        field_,
        energy=float(energy),
        # γ from the rate ē_β decays at near the field, 2γβĒ at β = 1 (Theorem 1): a fixed γ would
        # make a light arm (Ē of a tenth of a joule) converge over minutes, a Panda's in 20 ms
        gamma=ctrl.get(
            "gamma", gamma_for_rate(ctrl.get("convergence_rate", DEFAULT_CONVERGENCE_RATE), float(energy))
        ),
        flywheel_inertia=ctrl.get("flywheel_inertia", 1.0),
        speed_gain=ctrl.get("speed_gain", 0.0),
        desired_speed=ctrl.get("desired_speed", 1.0),
        gravity_compensation=ctrl.get("gravity_compensation"),
    )
    forces = [ForceWindow(f["start"], f["end"], f["torque"]) for f in spec.get("force", [])]
    if not spec.get("force") and not config and float(sim["duration"]) > 2.0:  # the default push, if reached
        forces = [push(2.0, np.r_[0.5, np.zeros(robot.nv - 1)])]
    outages = [Outage(o["start"], o["end"]) for o in spec.get("outage", [])]
    flywheel0 = float(initial.get("flywheel_velocity", controller.flywheel_velocity_on_field(q0)))
    result = simulate(
        controller,
        q0,
        v0,
        float(sim["duration"]),
        flywheel_velocity=flywheel0,
        forces=forces,
        outages=outages,
        mode=sim["mode"],
        control_rate=float(sim["control_rate"]),
        progress=progress,
        meta={"scenario": "custom", "robot": robot.name, "energy": float(energy)},
    )
    metrics, summary = _report(result, robot, field_, energy, controller.flywheel_update)
    return ScenarioOutput(
        name=custom_name(config, urdf),
        result=result,
        metrics=metrics,
        summary=summary,
        plot=lambda folder: run_figures(
            result, folder, title=f"PVFC on {robot.name}", joint_names=robot.joint_names
        ),
        scene=run_scene(robot, result),
    )


def _energy(energy: Any, robot: Robot, field_: VelocityField, middle: np.ndarray) -> float:
    """Ē [J] of ``[controller] energy``: the number given, or for ``"auto"`` the suggested one.

    ``"auto"``: [`suggest_energy`][pvfc.suggest_energy] over the joints' ranges (2π wide where unlimited
    or unset).
    """
    if energy != "auto":
        return float(energy)
    width = robot.upper - robot.lower  # 2π where unbounded, or where the limits are unset ([0, 0])
    span = np.where(np.isfinite(width) & (width > 0.0), width, 2 * math.pi)
    return suggest_energy(
        robot, field_, middle - 0.5 * span, middle + 0.5 * span, margin=2.0, samples=500
    ).energy


def _report(
    result: SimulationResult, robot: Robot, field_: VelocityField, energy: float, flywheel_update: str
) -> tuple[dict[str, float], list[str]]:
    """The run's metrics and summary lines: the energy balance (eq. 25), |β| (eq. 34), the contour error."""
    residual = np.abs(result.energy - result.energy[0] - result.external_work - result.control_work)
    metrics = {
        "energy": float(energy),
        "final_kinetic_energy": float(result.energy[-1]),
        "external_work": float(result.external_work[-1]),
        "control_work": float(result.control_work[-1]),
        "integration_residual": float(residual.max()),
    }
    summary = [
        f"custom: PVFC on '{robot.name}' ({robot.nv} joints), field {type(field_).__name__}, Ē = {energy:.4g} J",
        f"  energy k̄: {result.energy[0]:.6g} J → {result.energy[-1]:.6g} J; external work {metrics['external_work']:.6g} J;"
        f" work of the controller's non-coupling terms {metrics['control_work']:.3e} J",
        f"  |β|: {result.beta[0]:.4f} → {result.beta[-1]:.4f}",
    ]
    if "energy_report" in result.meta:
        summary += format_energy_report(result.meta["energy_report"], flywheel_update)
    if result.contour_error is not None:
        tail = result.t > 0.8 * result.t[-1]
        metrics["final_contour_error"] = float(np.abs(result.contour_error[tail]).max())
        summary.append(f"  contour error over the last 20 %: {metrics['final_contour_error']:.3e} rad")
    if isinstance(field_, RegulationField):
        metrics["final_target_distance"] = float(np.linalg.norm(result.q[-1] - field_.target))
        summary.append(
            f"  distance to the target at the end |q − q*|: {metrics['final_target_distance']:.3e} rad"
        )
    return metrics, summary


#: the loaders' hints in Python's words, and the same in a scenario file's
_FILE_TERMS = (
    ("fixed_base=True", "[robot] fixed_base = true in a scenario file (--config)"),
    ("pass package_dirs=[...]", "set [robot] package_dirs = [...] in a scenario file (--config)"),
    ("package_dirs=[...]", "[robot] package_dirs"),
)


def _in_file_terms(message: str) -> str:
    """A loader's message with its keyword hints as the scenario file's keys (the file has no keywords)."""
    for python, in_file in _FILE_TERMS:
        message = message.replace(python, in_file)
    return message


def _kind_of(path: str) -> str:
    """The ``[robot]`` key a description file is read as: ``xacro`` (.xacro), else its root element's.

    ``<mujoco>`` is MJCF, ``<robot>`` a URDF, whatever the suffix (a URDF is often saved as .xml);
    a file that cannot be read is left to the URDF loader, which says why.
    """
    if Path(path).suffix.lower() == ".xacro":
        return "xacro"
    if not Path(path).is_file():  # a FIFO would block the peek: the loader refuses it, by name
        return "urdf"
    try:
        with open(path, "rb") as stream:  # the root is in the first lines (after a declaration, comments)
            head = stream.read(1 << 16)
    except OSError:
        return "urdf"
    mujoco, robot = head.find(b"<mujoco"), head.find(b"<robot")
    return "mjcf" if mujoco >= 0 and (robot < 0 or mujoco < robot) else "urdf"


def _robot_from_spec(spec: dict[str, Any], config: str | Path | None, origin: str) -> Robot:
    """The robot of ``[robot]``; a loading error is re-raised naming the key (``origin``) and its value."""
    folder = Path(config).parent if config else Path()
    options = LoadOptions(
        locked_joints=spec.get("locked_joints"),
        package_dirs=None
        if "package_dirs" not in spec
        else [str(folder / directory) for directory in spec["package_dirs"]],
        fixed_base=spec.get("fixed_base", False),
    )
    kind = next((key for key in ROBOT_SOURCES if key in spec), None)
    path = Path()
    if kind in ("urdf", "xacro", "mjcf"):
        path = Path(spec[kind])
        if config and not path.is_absolute() and origin != "--urdf":
            path = folder / path
        key = origin if origin == "--urdf" else f"[robot] {kind}"
        where = f"{config}: {key} = {str(path)!r}" if config and origin != "--urdf" else f"{origin} {path}"
        description = {"urdf": URDFDescription, "xacro": XacroDescription, "mjcf": MJCFDescription}[kind]
        load: Callable[[], Robot] = partial(Robot.load, description(path), options)
    elif kind == "example_robot_data":
        where = f"{config or 'custom'}: [robot] example_robot_data = {spec['example_robot_data']!r}"
        load = partial(Robot.load, ExampleRobotDescription(spec["example_robot_data"]), options)
    else:
        raise InvalidParameterError(
            "the scenario needs [robot] urdf, xacro or mjcf = PATH, or example_robot_data = NAME (or --urdf PATH)"
        )
    try:
        return load()
    except URDFError as err:  # the loader's own message names the file and the element
        problem = _in_file_terms(err.problem)
        if origin == "--urdf" and err.source == str(path):
            raise type(err)(err.source, err.element, problem) from None  # it names the flag's file already
        source = where if err.source == str(path) else f"{where}: {err.source}"  # the path once
        raise type(err)(source, err.element, problem) from None
    except (InvalidParameterError, ResourceNotFoundError, MissingDependencyError) as err:
        raise type(err)(f"{where}: {_in_file_terms(str(err))}") from None
    except OSError as err:  # a file the loader could open but not read (a FIFO, a vanished mount)
        raise InvalidParameterError(f"{where}: cannot be read: {err}") from None


def _check_within_limits(q: np.ndarray, robot: Robot, key: str) -> None:
    """Refuse a configuration outside the robot's joint limits (a start or a target), naming the joint.

    Outside them the run would carry on with the robot where it cannot be (a telescope at 5 m of
    0.3), or blame the energy for what the field asks there.
    """
    bounded = (
        robot.lower < robot.upper
    )  # an unset limit reads as [0, 0]: unbounded, as Safety and sampling_box take it
    outside = np.flatnonzero(bounded & ((q < robot.lower - 1e-9) | (q > robot.upper + 1e-9)))
    if outside.size:
        i = int(outside[0])
        raise InvalidParameterError(
            f"{key} = {q.tolist()}: joint '{robot.joint_names[i]}' at {q[i]:g} is outside its limits "
            f"[{robot.lower[i]:g}, {robot.upper[i]:g}]; expected a configuration within the robot's limits"
        )


def _check_lengths(spec: dict[str, Any], robot: Robot) -> None:
    """The arrays whose length is the robot's: one number per joint (``rest``: per joint off the circle)."""
    n = robot.nv
    wanted = {
        ("initial", "q"): (n, "one per joint"),
        ("initial", "v"): (n, "one per joint"),
        ("field", "target"): (n, "one per joint"),
        ("field", "rest"): (n - 2, "one per joint off the circle"),
    }
    for (table, key), (length, each) in wanted.items():
        value = spec.get(table, {}).get(key)
        if value is not None and len(value) != length and length == 0:
            raise InvalidParameterError(
                f"[{table}] {key} = {value!r}; expected none: every joint of '{robot.name}' is on the circle"
            )
        if value is not None and len(value) != length:
            raise InvalidParameterError(
                f"[{table}] {key} = {value!r}; expected {length} numbers, {each} of '{robot.name}' "
                f"({n} joints: {', '.join(robot.joint_names)})"
            )
    for table, key in (("initial", "q"), ("field", "target")):
        value = spec.get(table, {}).get(key)
        if value is not None:
            _check_within_limits(np.asarray(value, dtype=float), robot, f"[{table}] {key}")
    duration = float({**SIMULATION_DEFAULTS, **spec.get("simulation", {})}["duration"])
    for index, window in enumerate(spec.get("force", []), start=1):
        if window["start"] >= duration:
            raise InvalidParameterError(
                f"[[force]] #{index} start = {window['start']:g} s is not before the run's end ({duration:g} s): the run "
                "would never reach it; expected start < [simulation] duration"
            )
    for index, window in enumerate(spec.get("force", []), start=1):
        if len(window["torque"]) != n:
            raise InvalidParameterError(
                f"[[force]] #{index} torque = {window['torque']!r}; expected {n} numbers [N·m], one per "
                f"joint of '{robot.name}'"
            )


def _middle(robot: Robot) -> np.ndarray:
    """The middle of the joints' ranges (0 where a joint is unbounded, or its limits unset: [0, 0])."""
    finite = np.isfinite(robot.lower) & np.isfinite(robot.upper) & (robot.lower < robot.upper)
    middle = np.zeros(robot.nv)
    middle[finite] = 0.5 * (robot.lower[finite] + robot.upper[finite])
    return middle


def custom_name(config: str | Path | None, urdf: str | Path | None) -> str:
    """``custom-STEM``, after the scenario file or the URDF, so two custom runs do not share files."""
    source = config if config is not None else urdf
    stem = Path(source).name.split(".")[0] if source is not None else ""
    return f"custom-{stem}" if stem else "custom"


def _joints(spec: dict[str, Any], robot: Robot) -> tuple[int, int]:
    joints = spec.get("joints", (0, 1))
    valid = (
        isinstance(joints, list | tuple)
        and len(joints) == 2
        and all(isinstance(j, int) and not isinstance(j, bool) and 0 <= j < robot.nv for j in joints)
        and joints[0] != joints[1]
    )
    if not valid:
        raise InvalidParameterError(
            f"[field] joints = {joints!r}; expected two different coordinates of 0..{robot.nv - 1} "
            f"('{robot.name}' has {robot.nv})"
        )
    return int(joints[0]), int(joints[1])


def _field_from_spec(spec: dict[str, Any], robot: Robot, middle: np.ndarray) -> VelocityField:
    kind = spec.get("kind", "circle")
    if kind == "circle":
        joints = _joints(spec, robot)
        others = [k for k in range(robot.nv) if k not in joints]
        return JointCircleField(
            dimension=robot.nv,
            joints=joints,
            centre=spec.get("center", spec.get("centre", middle[list(joints)])),
            radius=spec.get("radius", 0.5),
            speed=spec.get("speed", 1.0),
            normal_gain=spec.get("normal_gain", 1.0),
            rest=spec.get("rest", middle[others]),
        )
    if kind == "regulation":
        return RegulationField(
            spec.get("target", middle), gain=spec.get("gain", 1.0), max_speed=spec.get("max_speed", 1.0)
        )
    raise InvalidParameterError(f"[field] kind = {kind!r}; expected 'circle' or 'regulation'")


def _circle_offset(field_: VelocityField, robot: Robot) -> np.ndarray:
    offset = np.zeros(robot.nv)
    if isinstance(field_, JointCircleField):
        offset[field_.joints[0]] = field_.radius
    return offset
