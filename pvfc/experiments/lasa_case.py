"""The LASA experiment's pieces: its setting, a shape fitted on a robot, its runs and their scores.

`pvfc.experiments.lasa` puts them together as the ``lasa`` scenario (its docstring says how).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from pvfc.fields import DemonstrationField, VelocityField

from ..control import DCCL, PVFC, ComputedTorque, SampledTrajectory, gamma_for_rate, suggest_energy
from ..errors import InvalidParameterError
from ..simulation import ForceWindow, SimulationResult, simulate, simulate_batch
from .lasa_metrics import Reproduction, score
from .lasa_rig import LasaRig, rig, shape_demonstrations

__all__ = [
    "CONTROLLERS",
    "EnergyFigures",
    "LASA",
    "LasaCase",
    "LasaSetting",
    "closed_loop",
    "dccl_gains",
    "deviation_after",
    "energy_figures",
    "prepare",
    "push_window",
    "pushed_runs",
    "rollout_scores",
    "rollouts",
    "run_scores",
]

#: the pushed comparison's controllers, in the order they are reported
CONTROLLERS = ("pvfc", "tracker", "dccl")


@dataclass(frozen=True)
class LasaSetting:
    """The experiment's numbers.

    Attributes:
        duration_factor: each run lasts this × the shape's longest demonstration [-].
        output_rate: the runs' recording rate [Hz].
        rollout_step: the kinematic rollout's RK4 step [s].
        convergence_rate: 2γĒ [1/s], the rate ē_β decays at near the field (Theorem 1).
        energy_margin: Ē = this × the peak ½VᵀMV over the region the runs pass through.
        energy_region: that region: the box of the demonstrations' configurations widened by this [rad].
        flywheel_inertia: M_F [kg·m²].
        components: the field's Gaussians; seed: its EM's seed.
        push_fraction: the push starts this fraction of the demonstration's duration along it.
        push_duration: its length [s].
        push_speed: the velocity change it would give the free robot, × the demonstrations'
            peak speed [-].
        push_direction: ``"across"`` the demonstration's direction of motion there (to its left:
            a knock sideways, no work as it starts) or ``"against"`` it (held back).
        pushed: how many demonstrations (from the first) get the pushed comparison.
        tracker_bandwidth: ω of the computed-torque tracker: K_p = ω², K_v = 2ω [rad/s].
        shape_tolerance: a path draws the shape after the push when it stays within this
            fraction of the shape's extent of the demonstrations from ``recovery`` after the
            push's end on [-].
        recovery: that time [s].
    """

    duration_factor: float = 2.0
    output_rate: float = 200.0
    rollout_step: float = 0.005
    convergence_rate: float = 20.0
    energy_margin: float = 2.0
    energy_region: float = 0.2
    flywheel_inertia: float = 1.0
    components: int = 6
    seed: int = 0
    push_fraction: float = 0.3
    push_duration: float = 0.2
    push_speed: float = 1.0
    push_direction: str = "across"
    pushed: int = 1
    tracker_bandwidth: float = 20.0
    shape_tolerance: float = 0.1
    recovery: float = 0.5


LASA = LasaSetting()


@dataclass(frozen=True, eq=False)
class LasaCase:
    """One shape on one robot, fitted: what every run of it shares.

    Attributes:
        shape: the shape's name.
        rig: the robot and the placement of the data on it.
        demos: the demonstrations (t [s], x (T, 2) [mm]).
        planar: the field learned on the robot's plane (rad or m).
        field: the joint-space field PVFC drives.
        energy: Ē [J]; peak: the largest ½VᵀMV found where the runs go [J].
        starts: each demonstration's start as a configuration (D, n).
        duration: each run's length [s].
    """

    shape: str
    rig: LasaRig
    demos: tuple[tuple[np.ndarray, np.ndarray], ...]
    planar: DemonstrationField
    field: VelocityField
    energy: float
    peak: float
    starts: np.ndarray
    duration: float

    @property
    def extent(self) -> float:
        """The longest side of the demonstrations' bounding box [mm]."""
        points = np.vstack([x for _, x in self.demos])
        return float(np.max(points.max(axis=0) - points.min(axis=0)))

    @property
    def tolerance_mm(self) -> float:
        """The reach tolerance in the data's millimetres."""
        return self.rig.tolerance / self.rig.placement.scale

    def controller(self, setting: LasaSetting) -> PVFC:
        """PVFC on the field: Ē, M_F, and γ from 2γĒ = ``convergence_rate``."""
        return PVFC(
            self.rig.robot,
            self.field,
            energy=self.energy,
            gamma=gamma_for_rate(setting.convergence_rate, self.energy),
            flywheel_inertia=setting.flywheel_inertia,
        )

    def full_flywheel(self, setting: LasaSetting) -> float:
        """ẋ_F holding all of Ē with the robot at rest: √(2Ē/M_F), so β = 1 [rad/s]."""
        return math.sqrt(2.0 * self.energy / setting.flywheel_inertia)


def prepare(shape: str, robot: str, duration: float | None, setting: LasaSetting = LASA) -> LasaCase:
    """Load, place and fit the shape; find Ē over where the runs go (the box of the demos' configurations)."""
    demos = shape_demonstrations(shape)
    placed = rig(robot, np.vstack([x for _, x in demos]))
    on_robot = [(t, placed.placement.to_robot(x)) for t, x in demos]
    planar = DemonstrationField.fit(on_robot, components=setting.components, random_state=setting.seed)
    field = placed.field(planar)
    configurations = np.vstack([placed.configurations(x[:: max(1, len(x) // 50)]) for _, x in on_robot])
    lower, upper = placed.energy_box(configurations, setting.energy_region)
    suggestion = suggest_energy(placed.robot, field, lower, upper, margin=setting.energy_margin, samples=300)
    starts = placed.configurations(np.array([x[0] for _, x in on_robot]))
    longest = max(float(t[-1] - t[0]) for t, _ in demos)
    return LasaCase(
        shape,
        placed,
        demos,
        planar,
        field,
        suggestion.energy,
        suggestion.peak,
        starts,
        setting.duration_factor * longest if duration is None else duration,
    )


def closed_loop(
    case: LasaCase, setting: LasaSetting, control_rate: float, progress: bool | None
) -> list[SimulationResult]:
    """PVFC from every demonstration's start, at rest, the flywheel holding Ē: one batch, sampled."""
    return simulate_batch(
        case.controller(setting),
        case.starts,
        np.zeros_like(case.starts),
        case.duration,
        flywheel_velocities=case.full_flywheel(setting),
        control_rate=control_rate,
        output_rate=setting.output_rate,
        progress=progress,
    )


def rollouts(case: LasaCase, setting: LasaSetting) -> tuple[np.ndarray, np.ndarray]:
    """The field's kinematic rollouts from every start: times (M,) [s] and points (M, D, 2) on the robot's plane."""
    times = np.arange(0.0, case.duration + 0.5 * setting.rollout_step, setting.rollout_step)
    starts = np.array([case.rig.placement.to_robot(x[0]) for _, x in case.demos])
    return times, case.planar.rollout(starts, times)


def _scored(case: LasaCase, index: int, t: np.ndarray, P: np.ndarray, P_dot: np.ndarray) -> Reproduction:
    """A path on the robot's plane (P, Ṗ on times t) scored against demonstration ``index`` in mm."""
    placement = case.rig.placement
    demo_t, demo_x = case.demos[index]
    return score(
        demo_t,
        demo_x,
        t,
        placement.to_data(P),
        P_dot / placement.scale,
        placement.to_data(placement.to_robot(demo_x[-1])),
        case.tolerance_mm,
    )


def run_scores(case: LasaCase, result: SimulationResult, index: int) -> Reproduction:
    """A run scored against demonstration ``index``."""
    return _scored(
        case, index, result.t, case.rig.plane(result.q), case.rig.plane_velocity(result.q, result.v)
    )


def rollout_scores(case: LasaCase, times: np.ndarray, points: np.ndarray, index: int) -> Reproduction:
    """Rollout ``index`` scored against its demonstration (its velocity is the field's at its points)."""
    P = points[:, index]
    return _scored(case, index, times, P, case.planar.evaluate(P)[0])


class EnergyFigures(NamedTuple):
    """A PVFC run's energy balance (eq. 25) and the flywheel's share, relative to the largest k̄.

    Attributes:
        balance: max over the run of |k̄ − k̄(0) − ∫τ_eᵀq̇ − W_c| / max k̄, W_c the controller's
            work Σ τᵀΔq + ΔE_F − ΔU (the loop's ``control_work``): what the integration created.
        gravity: max |W_c| / max k̄: the coupling does no work (q̄̇ᵀτ̄ = 0), so W_c is the held
            gravity compensation's work against the plant's potential, a first-order effect of
            sampling g(q) (0 on the SCARA, on which gravity does no work).
        flywheel_share: min over the run of ½M_Fẋ_F² / k̄, the most of k̄ the robot drew.
    """

    balance: float
    gravity: float
    flywheel_share: float


def energy_figures(result: SimulationResult, flywheel_inertia: float) -> EnergyFigures:
    """The run's `EnergyFigures` (``flywheel_inertia`` is M_F [kg·m²])."""
    largest = float(np.abs(result.energy).max())
    residual = result.balance_residual - result.control_work
    flywheel = result.flywheel_velocity
    share = (
        math.nan if flywheel is None else float(np.min(0.5 * flywheel_inertia * flywheel**2 / result.energy))
    )
    return EnergyFigures(
        float(np.abs(residual).max()) / largest, float(np.abs(result.control_work).max()) / largest, share
    )


def push_window(case: LasaCase, setting: LasaSetting, index: int) -> ForceWindow:
    """The push on demonstration ``index``: ``push_fraction`` of the way along, across or against its motion."""
    if setting.push_direction not in ("across", "against"):
        raise InvalidParameterError(
            f"lasa: push_direction = {setting.push_direction!r}; expected 'across' or 'against'"
        )
    t, x = case.demos[index]
    start = float(t[0] + setting.push_fraction * (t[-1] - t[0]))
    k = min(int(np.searchsorted(t, start)), len(t) - 1)
    velocity = np.gradient(x, t, axis=0)
    across = np.array([-velocity[k, 1], velocity[k, 0]])
    direction = across if setting.push_direction == "across" else -velocity[k]
    if not float(np.linalg.norm(direction)) > 0.0:
        direction = np.array([0.0, 1.0])  # at rest there: push along the plane's second axis
    scale = case.rig.placement.scale
    peak = float(np.linalg.norm(velocity, axis=1).max()) * scale  # [rad/s or m/s]
    q = case.rig.configurations(case.rig.placement.to_robot(x[k])[None])[0]
    torque = case.rig.push_torque(q, direction, setting.push_speed * peak / setting.push_duration)
    return ForceWindow(start, start + setting.push_duration, tuple(torque))


def pushed_runs(
    case: LasaCase,
    setting: LasaSetting,
    index: int,
    rollout: tuple[np.ndarray, np.ndarray],
    control_rate: float,
    progress: bool | None,
) -> tuple[ForceWindow, dict[str, SimulationResult]]:
    """PVFC, the computed-torque tracker of the demonstration and DCCL on the field's rollout, each pushed alike."""
    robot, t_demo = case.rig.robot, case.demos[index][0]
    window = push_window(case, setting, index)
    demo_q = case.rig.configurations(case.rig.placement.to_robot(case.demos[index][1]))
    times, points = rollout
    omega = setting.tracker_bandwidth
    controllers = {
        "pvfc": case.controller(setting),
        "tracker": ComputedTorque(
            robot,
            SampledTrajectory(t_demo - t_demo[0], demo_q),
            position_gain=omega**2,
            velocity_gain=2 * omega,
        ),
        "dccl": DCCL(
            robot,
            SampledTrajectory(times, case.rig.configurations(points[:, index])),
            **dccl_gains(case, omega),
        ),
    }
    runs = {
        name: simulate(
            controller,
            case.starts[index],
            np.zeros(robot.nv),
            case.duration,
            flywheel_velocity=case.full_flywheel(setting),
            forces=[window],
            mode="sampled",
            control_rate=control_rate,
            output_rate=setting.output_rate,
            progress=progress,
            meta={"scenario": "lasa", "shape": case.shape, "controller_label": name},
        )
        for name, controller in controllers.items()
    }
    return window, runs


def dccl_gains(case: LasaCase, omega: float) -> dict[str, Any]:
    """DCCL's gains for the bandwidth ω of the tracker, joint by joint: K_v = 2ωmᵢ, K_p = (ω² − 2ωλ)mᵢ, σ = 0.

    mᵢ = Mᵢᵢ at the first start: the linearized error dynamics mᵢë + K_v ė + (K_p + λK_v)e = 0 are
    then critically damped at ω, as the tracker's are (λ = 5/s, DCCL's default; ω ≥ 2λ).
    """
    sliding = 5.0
    m = np.diag(case.rig.robot.mass_matrix(case.starts[0]))
    return {
        "position_gain": (omega**2 - 2.0 * omega * sliding) * m,
        "velocity_gain": 2.0 * omega * m,
        "sliding_gain": sliding,
        "nonlinear_gain": 0.0,
    }


def deviation_after(case: LasaCase, result: SimulationResult, since: float) -> float:
    """The largest distance from the path after ``since`` [s] to the demonstrations [mm].

    The distance to the nearest sample of any of them (the field's `pvfc.fields.DemonstrationField.error`):
    the shape is what the demonstrations draw together.
    """
    late = result.t >= since
    if not np.any(late):
        return math.nan
    distance = case.planar.error(case.rig.plane(result.q[late])) / case.rig.placement.scale
    return float(np.max(distance))
