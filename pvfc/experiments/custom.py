"""PVFC on any robot from a TOML scenario file or a bare URDF: ``pvfc run custom``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pvfc.fields import JointCircleField, RegulationField, VelocityField

from ..control import PVFC, suggest_energy
from ..errors import DimensionError, InvalidParameterError, NonFiniteError
from ..model.robot import Robot
from ..simulation import ForceWindow, Outage, format_energy_report, push, simulate
from ..viz.plotting import run_figures
from .output import ScenarioOutput, run_scene
from .scenario_file import check_scenario, read_scenario_file

__all__ = ["custom", "custom_name"]


def custom(
    config: str | Path | None = None,
    *,
    urdf: str | None = None,
    settings: Mapping[str, Any] | None = None,
    progress: bool | None = None,
    **overrides: Any,
) -> ScenarioOutput:
    """PVFC on any robot, from a TOML scenario file (its keys: the README's "A scenario file") or just a URDF.

    With only ``urdf``, the field is a joint-space circle of radius 0.5 rad on the first two joints
    around the middle of their range, the other joints held there, with gravity compensation, Ē
    from :func:`~pvfc.suggest_energy` and a small push at t = 2 s.
    """
    spec = read_scenario_file(config) if config else {}
    for name, value in (settings or {}).items():  # "table.key" = value, as a sweep sets them
        table, _, key = name.partition(".")
        spec.setdefault(table, {})[key] = value
    check_scenario(spec, str(config) if config else "settings")
    try:
        return _run_spec(spec, config, urdf, progress, overrides)
    except (InvalidParameterError, NonFiniteError, DimensionError) as err:
        if config is None or type(err) not in (InvalidParameterError, NonFiniteError, DimensionError):
            raise  # URDF and energy errors name their own source
        raise type(err)(f"{config}: {err}") from None


def _run_spec(
    spec: dict[str, Any],
    config: str | Path | None,
    urdf: str | None,
    progress: bool | None,
    overrides: dict[str, Any],
) -> ScenarioOutput:
    robot_spec = spec.get("robot", {})
    if urdf:
        robot_spec = {**robot_spec, "urdf": urdf}
    robot = _robot_from_spec(robot_spec, config)
    middle = _middle(robot)
    field_ = _field_from_spec(spec.get("field", {}), robot, middle)
    ctrl = spec.get("controller", {})
    initial = spec.get("initial", {})
    q0 = np.array(initial.get("q", middle + _circle_offset(field_, robot)), dtype=float)
    v0 = np.array(initial.get("v", np.zeros(robot.nv)), dtype=float)
    sim = {**spec.get("simulation", {}), **{k: v for k, v in overrides.items() if v is not None}}
    energy = ctrl.get("energy", "auto")
    if energy == "auto":
        span = np.where(np.isfinite(robot.upper - robot.lower), robot.upper - robot.lower, 2 * math.pi)
        energy = suggest_energy(
            robot, field_, middle - 0.5 * span, middle + 0.5 * span, margin=2.0, samples=500
        ).energy
    controller = PVFC(
        robot,
        field_,
        energy=float(energy),
        gamma=ctrl.get("gamma", 1.0),
        flywheel_inertia=ctrl.get("flywheel_inertia", 1.0),
        speed_gain=ctrl.get("speed_gain", 0.0),
        desired_speed=ctrl.get("desired_speed", 1.0),
        gravity_compensation=ctrl.get("gravity_compensation"),
    )
    forces = [ForceWindow(f["start"], f["end"], f["torque"]) for f in spec.get("force", [])]
    if not spec.get("force") and not config:
        forces = [push(2.0, np.r_[0.5, np.zeros(robot.nv - 1)])]
    outages = [Outage(o["start"], o["end"]) for o in spec.get("outage", [])]
    flywheel0 = float(initial.get("flywheel_velocity", controller.flywheel_velocity_on_field(q0)))
    result = simulate(
        controller,
        q0,
        v0,
        float(sim.get("duration", 10.0)),
        flywheel_velocity=flywheel0,
        forces=forces,
        outages=outages,
        mode=sim.get("mode", "adaptive"),
        control_rate=float(sim.get("control_rate", 1000.0)),
        progress=progress,
        meta={"scenario": "custom", "robot": robot.name, "energy": float(energy)},
    )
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
        summary += format_energy_report(result.meta["energy_report"], controller.flywheel_update)
    if result.contour_error is not None:
        tail = result.t > 0.8 * result.t[-1]
        metrics["final_contour_error"] = float(np.abs(result.contour_error[tail]).max())
        summary.append(f"  contour error over the last 20 %: {metrics['final_contour_error']:.3e} rad")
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


def _robot_from_spec(spec: dict[str, Any], config: str | Path | None) -> Robot:
    locked = spec.get("locked_joints")
    if "urdf" in spec:
        path = Path(spec["urdf"])
        if config and not path.is_absolute():
            path = Path(config).parent / path
        return Robot.from_urdf(path, locked_joints=locked)
    if "example_robot_data" in spec:
        return Robot.from_example_robot_data(spec["example_robot_data"], locked_joints=locked)
    raise InvalidParameterError(
        "the scenario needs [robot] urdf = PATH or example_robot_data = NAME (or --urdf PATH)"
    )


def _middle(robot: Robot) -> np.ndarray:
    finite = np.isfinite(robot.lower) & np.isfinite(robot.upper)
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
