r"""The wall task (issue 27, item 2): a field drives the SCARA's tip into a wall, which goes away mid-contact.

The task: Section VI's joint-space circle (`JointCircleField`, 1 rad/s on the unit circle in
(q₁, q₂), normal gain 3), started on the circle at θ₀ = 1.4 rad with q̇ = V. The tip (a 2 cm
sphere on the tool frame) draws a closed curve in the horizontal plane whose largest x is
0.678 m; the wall's face is the plane x = 0.62 m (the default [`Wall`][pvfc.experiments.wall_scene.Wall]),
so the path runs [`path_depth`][pvfc.experiments.wall.path_depth] = 7.8 cm past it, and the tip
meets it about 0.2 s into the run. At ``remove_at`` the wall is gone (the plant's hook,
[`WallPlant`][pvfc.experiments.wall_scene.WallPlant]); the contact is lost and the robot is free.

Any [`Controller`][pvfc.control.Controller] runs it: [`wall_field`][pvfc.experiments.wall.wall_field]
and [`wall_robot`][pvfc.experiments.wall.wall_robot] give what to build it on;
[`wall_pvfc`][pvfc.experiments.wall.wall_pvfc] and [`wall_tracker`][pvfc.experiments.wall.wall_tracker]
are this module's two (PVFC, and computed torque on the circle's timed reference at the same
speed, ``q_d = [cos(t + θ₀), sin(t + θ₀)]``, which runs through the wall).

**The bound on PVFC's contact force.** Take the soft wall: a plate of mass m_p on a spring k and a
damper b. Along the closed loop on the true states, the robot's and the controller's storage
change by the environment's work and by what the controller creates, W_c (``control_work``,
≈ 0 for PVFC: its flywheel pays every torque's work, Theorem 1 in sampled form):

    k̄(t) − k̄(0) = W_contact(t) + W_c(t),

and the wall's energy E_w = ½kx² + ½m_p ẋ² grows by the work the contact does on it, less the
damper's and MuJoCo's contact dissipation: E_w(t) ≤ −W_contact(t), up to what the stiff tip–plate
contact holds in its own compliance (at most F·δ_c, its force times its penetration: 1e-5 J at the
impact here). With k̄ ≥ 0,

    ½ k x² ≤ E_w ≤ k̄(0) + W_c(t) = Ē + W_c(t)    (PVFC started on the field, β = 1: k̄(0) = Ē, eq. 34),

so the spring's force is bounded by what Ē allows:

    k x ≤ √(2 k (Ē + max W_c)) ≈ √(2 k Ē).

The contact force is the spring's plus the plate's inertia and damping, F = kx + bẋ + m_p ẍ; with
a light plate (0.05 kg, b = 20 N·s/m) that excess is small against the bound, and the tests hold
PVFC's peak contact force under √(2kĒ) ([`force_bound`][pvfc.experiments.wall.force_bound]). The
same inequality holds for any controller, with its own k̄(0) + max W_c: a tracker creates energy
(W_c > 0 as it pushes towards a reference inside the wall), and its force grows with its gains
and with how far inside the wall its reference is; PVFC's cannot grow past what Ē allows.

**The rigid wall.** A rigid wall stores no energy (k → ∞), so the inequality bounds its
*penetration*, √(2Ē/k) → 0, not its force: the impact's peak is set by the approach momentum
and the contact's stiffness (MuJoCo's, time constant 2 ms here), for PVFC and the tracker alike
at the same speed. What Ē still bounds is the impulse and the push that follows: the impact
impulse is at most 2 m_n v_n ≤ 2√(2 m_n Ē) (m_n the arm's effective mass along the normal,
½m_n v_n² ≤ k̄ ≤ Ē), and once the tip rests on the wall (q̇ → 0), PVFC's torque reduces to its
γ term, τ = γ(P̄p̄ᵀ − p̄P̄ᵀ)q̄̇ = 2γk̄ M(q)V(q) (the coupling term vanishes with q̇), a push of at most
2γĒ‖M V‖ at the joints, whatever the penetration the field asks for; the tracker's push,
M K_p e, grows with its error e without bound.

**On contact loss** PVFC goes on along its field, at the speed its energy gives (k̄ ≤ Ē + W_c),
and past the plane no further than the path does; the tracker jumps to where its reference is
by then, faster than the path's speed. [`WallRun`][pvfc.experiments.wall.WallRun] reports the
overshoot past the plane, the path's own depth beside it, and the peak tip speed after the loss.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from pvfc.fields import CircleTrajectory, JointCircleField

from ..arguments import finite_number, positive_integer
from ..control import PVFC, ComputedTorque, Controller
from ..errors import InvalidParameterError
from ..model.robot import Robot
from ..simulation import ForceWindow, SimulationResult, simulate
from .wall_scene import WALLS, ContactRecord, Wall, WallPlant

if TYPE_CHECKING:
    from .output import ScenarioOutput

__all__ = [
    "REMOVE_AT",
    "START_ANGLE",
    "WALL_DURATION",
    "WallRun",
    "contact_figures",
    "force_bound",
    "path_depth",
    "run_wall",
    "state_start",
    "wall_field",
    "wall_pvfc",
    "wall_robot",
    "wall_scenario",
    "wall_start",
    "wall_tracker",
]

START_ANGLE = 1.4  # θ₀: where on the unit circle the run starts [rad]
REMOVE_AT = 0.8  # when the wall goes away [s]
WALL_DURATION = 1.4  # [s]
ENERGY = 5.0  # PVFC's Ē [J], Section VI's
FLYWHEEL_INERTIA = 1.0  # M_F [kg·m²]
GAMMA = 1.0  # γ [1/(J·s)]


def wall_robot() -> Robot:
    """The robot of the wall task: the shipped SCARA (`pvfc.robots.scara()`)."""
    from pvfc.robots import scara

    return scara()


def wall_field(robot: Robot) -> JointCircleField:
    """The wall task's field: the unit circle in (q₁, q₂) at 1 rad/s, normal gain 3 (Section VI's)."""
    _check_robot(robot)
    return JointCircleField(dimension=robot.nv, speed=1.0, normal_gain=3.0)


def wall_start(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Where the run starts: q₀ = [cos θ₀, sin θ₀] on the circle, q̇₀ = V(q₀) (1 rad/s along it)."""
    q0 = np.array([math.cos(START_ANGLE), math.sin(START_ANGLE)])
    return q0, wall_field(robot).value(q0)


def wall_pvfc(robot: Robot, *, energy: float = ENERGY, gamma: float = GAMMA) -> PVFC:
    """PVFC on the wall field: Ē = 5 J, M_F = 1 kg·m², γ = 1/(J·s), no speed regulation (δ = 0)."""
    return PVFC(robot, wall_field(robot), energy=energy, flywheel_inertia=FLYWHEEL_INERTIA, gamma=gamma)


def wall_tracker(
    robot: Robot, *, position_gain: float = 400.0, velocity_gain: float = 40.0
) -> ComputedTorque:
    """Computed torque on the circle's timed reference at the field's speed, from the run's start.

    ``q_d(t) = [cos(t + θ₀), sin(t + θ₀)]``: the path the field follows, timed; it runs through
    the wall, and the tracker is asked to follow it there.
    """
    _check_robot(robot)
    reference = CircleTrajectory(speed=1.0, phase=START_ANGLE)
    return ComputedTorque(robot, reference, position_gain=position_gain, velocity_gain=velocity_gain)


def force_bound(wall: Wall, energy: float) -> float:
    """√(2kE): the most force a spring of stiffness k can push with when it holds at most E [N].

    The soft wall's bound on a passive controller's contact force with E = Ē (see the module
    docstring); infinite for the rigid wall, whose stiffness no energy bounds.
    """
    if wall.kind == "rigid":
        return math.inf
    return math.sqrt(2.0 * wall.stiffness * max(energy, 0.0))


def path_depth(robot: Robot, wall: Wall, samples: int = 2000) -> float:
    """How far the task's own path (the circle's tip curve) goes past the wall's plane [m]."""
    angles = np.linspace(0.0, 2.0 * math.pi, samples, endpoint=False)
    x = [robot.frame_position(np.array([math.cos(a), math.sin(a)]), wall.tip_frame)[0] for a in angles]
    return float(max(x)) + wall.tip_radius - wall.plane


@dataclass
class WallRun:
    """One controller's run against the wall, and its contact figures.

    Attributes:
        result: the run ([`SimulationResult`][pvfc.simulation.SimulationResult], recorded at
            every control period).
        contacts: MuJoCo's contact, one row per substep
            ([`ContactRecord`][pvfc.experiments.wall_scene.ContactRecord]).
        wall: the wall.
        remove_at: when the wall went away [s], or None.
        peak_contact_force: the largest normal force MuJoCo reported [N].
        mean_contact_force: its mean from the first touch to the last, ∫F dt over that interval
            divided by its length [N]: the average push, the gaps of a tip that chatters on the
            rigid wall (it touches down again and again) counted as the zeros they are.
        contact_time: how long the tip touched the wall, the substeps with a force [s].
        injected_energy: Σ τᵀΔq over the substeps in contact, the work the controller's torques
            did on the robot while it touched (true states) [J].
        created_energy: the change of ``result.control_work`` over the contact, what the
            controller put in beyond what its own storage paid (≈ 0 for PVFC) [J].
        loss_time: the end of the last substep in contact [s] (NaN without contact, or when the
            tip still touches at the run's end).
        overshoot: the furthest the tip's surface went past the wall's plane after ``loss_time``
            [m] (NaN without a loss).
        path_depth: how far the task's own path goes past the plane [m], for comparison.
        peak_speed_after_loss: the tip's largest speed after ``loss_time`` [m/s] (NaN without a loss).
        energy_bound: √(2k(k̄(0) + max W_c)), the soft wall's force bound for this run's own
            energy budget [N] (inf for the rigid wall).
    """

    result: SimulationResult
    contacts: ContactRecord
    wall: Wall
    remove_at: float | None
    peak_contact_force: float
    mean_contact_force: float
    contact_time: float
    injected_energy: float
    created_energy: float
    loss_time: float
    overshoot: float
    path_depth: float
    peak_speed_after_loss: float
    energy_bound: float
    tip: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))

    def figures(self) -> dict[str, float]:
        """The contact figures by name, for a table (forces [N], energies [J], lengths [m], times [s])."""
        names = (
            "peak_contact_force", "mean_contact_force", "contact_time", "injected_energy", "created_energy",
            "loss_time", "overshoot", "path_depth", "peak_speed_after_loss", "energy_bound",
        )  # fmt: skip
        return {name: float(getattr(self, name)) for name in names}


def run_wall(
    controller: Controller,
    robot: Robot,
    *,
    wall: str | Wall = "rigid",
    remove_at: float | None = REMOVE_AT,
    duration: float = WALL_DURATION,
    dt: float = 1e-3,
    substeps: int = 4,
    at_rest: bool = False,
    state_velocity: float | ArrayLike | None = None,
    forces: Sequence[ForceWindow] = (),
    progress: bool | None = False,
) -> WallRun:
    """Run ``controller`` on the wall task in MuJoCo, sampled at 1/dt, and take its contact figures.

    Args:
        controller: any [`Controller`][pvfc.control.Controller] for ``robot`` (built on
            [`wall_field`][pvfc.experiments.wall.wall_field] or a reference of your own).
        robot: the plant's robot, the SCARA ([`wall_robot`][pvfc.experiments.wall.wall_robot]).
        wall: ``"rigid"``, ``"soft"`` or a [`Wall`][pvfc.experiments.wall_scene.Wall].
        remove_at: when the wall goes away [s], or None to keep it.
        duration: the run's length [s].
        dt: the control period [s] (the loop's zero-order hold; recorded at every period).
        substeps: MuJoCo steps per control period (each dt / substeps long).
        at_rest: start at rest at q₀ (q̇₀ = 0) instead of on the field (q̇₀ = V(q₀)).
        state_velocity: the controller state's initial velocity (``simulate``'s
            ``flywheel_velocity``); None: a PVFC-like flywheel (a state named ``"flywheel"`` and
            an ``energy`` Ē) holds what the robot does not, k̄(0) = Ē (on the field: β = 1); any
            other state starts at the controller's ``start_state(q₀)`` or ``initial_state``
            where it has one (a tank's level: [`EnergyTankImpedance`][pvfc.control.energy_tank.EnergyTankImpedance],
            [`PassiveDS`][pvfc.control.passive_ds.PassiveDS]), else at 0.
        progress: show a progress bar (None: on a terminal).

    Raises:
        InvalidParameterError: a bad wall, time, period or substep count, named.
    """
    wall = _wall(wall)
    duration = finite_number("duration", duration, positive=True, unit="s")
    dt = finite_number("dt", dt, positive=True, unit="s")
    substeps = positive_integer("substeps", substeps)
    if dt > duration:
        raise InvalidParameterError(f"dt = {dt:g} s; expected at most the duration, {duration:g} s")
    if remove_at is not None:
        remove_at = finite_number("remove_at", remove_at, unit="s")
    plant = WallPlant(robot, wall=wall, remove_at=remove_at)
    q0, v0 = wall_start(robot)
    if at_rest:
        v0 = np.zeros_like(v0)
    if state_velocity is None:
        state_velocity = state_start(controller, q0, v0)
    rate = 1.0 / dt
    result = simulate(
        controller, q0, v0, duration, flywheel_velocity=state_velocity, plant=plant, mode="sampled",
        control_rate=rate, output_rate=rate, plant_substeps=substeps, forces=forces, progress=progress,
        meta={"task": "wall", "wall": wall.kind, "remove_at": remove_at},
    )  # fmt: skip
    return contact_figures(result, plant.record(), wall, remove_at, robot)


def state_start(controller: Controller, q0: np.ndarray, v0: np.ndarray) -> float | np.ndarray:
    """The controller state's velocities at the start of a run from (q₀, q̇₀) (``simulate``'s ``flywheel_velocity``).

    A PVFC-like flywheel (a state named ``"flywheel"`` and an ``energy`` Ē) holds what the robot
    does not, k̄(0) = Ē; any other controller starts where its own
    [`start_state`][pvfc.control.controller.Controller.start_state] says (a tank at its level).
    """
    if "flywheel" in controller.state_names and controller.energy is not None:
        return _flywheel_velocity(controller, q0, v0)
    return controller.start_state(q0)[len(controller.state_position_names) :]


def _flywheel_velocity(controller: Controller, q0: np.ndarray, v0: np.ndarray) -> float:
    """The flywheel's velocity for k̄(0) = Ē, √(2(Ē − ½q̇₀ᵀMq̇₀)/M_F); 0 for a controller without one."""
    energy = controller.energy
    if "flywheel" not in controller.state_names or energy is None:
        return 0.0
    inertia = float(controller.state_inertia[controller.state_names.index("flywheel")])
    stored = energy - controller.robot.kinetic_energy(q0, v0)
    if stored < 0.0:
        raise InvalidParameterError(
            f"run_wall: the robot's start holds {energy - stored:.4g} J, more than the controller's Ē = {energy:g} J"
        )
    return math.sqrt(2.0 * stored / inertia)


def _wall(wall: str | Wall) -> Wall:
    if isinstance(wall, Wall):
        return wall
    if not isinstance(wall, str) or wall not in WALLS:
        raise InvalidParameterError(f"run_wall: wall = {wall!r}; expected one of {WALLS} or a Wall")
    return Wall(kind=wall)


def _check_robot(robot: Robot) -> None:
    if robot.nv != 2:
        raise InvalidParameterError(
            f"the wall task is written for the planar SCARA (2 joints); robot '{robot.name}' has {robot.nv}"
        )


def contact_figures(
    result: SimulationResult, contacts: ContactRecord, wall: Wall, remove_at: float | None, robot: Robot
) -> WallRun:
    """The contact figures of one run on a [`WallPlant`][pvfc.experiments.wall_scene.WallPlant] (see [`WallRun`][pvfc.experiments.wall.WallRun]).

    For a run made with ``simulate`` on a wall plant of your own (another plant around it, other
    forces): ``result`` recorded at every control period, ``contacts`` the plant's
    ``record()``, ``robot`` the plant's robot.
    """
    touching = contacts.force > 0.0
    tip = np.array([robot.frame_position(q, wall.tip_frame) for q in result.q])
    depth = path_depth(robot, wall)
    budget = float(result.energy[0] + max(0.0, float(np.max(result.control_work))))
    if not touching.any():
        nan = math.nan
        return WallRun(
            result, contacts, wall, remove_at, 0.0, 0.0, 0.0, 0.0, 0.0, nan, nan, depth, nan,
            force_bound(wall, budget), tip,
        )  # fmt: skip
    first, last = int(np.argmax(touching)), int(touching.size - 1 - np.argmax(touching[::-1]))
    held = bool(touching[-1])  # still touching at the run's end: no loss to judge
    loss = math.nan if held else float(contacts.t[last] + contacts.dt[last])
    dq = contacts.q_next[touching] - contacts.q[touching]
    injected = float(np.sum(contacts.tau[touching] * dq))
    end = float(contacts.t[last] + contacts.dt[last])
    work = np.interp([contacts.t[first], end], result.t, result.control_work)
    after = result.t >= loss  # all False where loss is NaN
    surface = tip[after, 0] + wall.tip_radius - wall.plane
    speed = np.linalg.norm(np.diff(tip, axis=0), axis=1) / np.diff(result.t)
    return WallRun(
        result=result,
        contacts=contacts,
        wall=wall,
        remove_at=remove_at,
        peak_contact_force=float(contacts.force.max()),
        mean_contact_force=float(
            contacts.force[first : last + 1] @ contacts.dt[first : last + 1] / (end - contacts.t[first])
        ),
        contact_time=float(contacts.dt[touching].sum()),
        injected_energy=injected,
        created_energy=float(work[1] - work[0]),
        loss_time=loss,
        overshoot=float(surface.max()) if surface.size else math.nan,
        path_depth=depth,
        peak_speed_after_loss=float(speed[after[1:]].max()) if after[1:].any() else math.nan,
        energy_bound=force_bound(wall, budget),
        tip=tip,
    )


#: the scenario's controllers: label → how to build it on the wall robot
SCENARIO_CONTROLLERS: dict[str, Callable[[Robot], Controller]] = {
    "pvfc": wall_pvfc,
    "tracker": wall_tracker,
    "stiff_tracker": lambda robot: wall_tracker(robot, position_gain=1600.0, velocity_gain=80.0),
}


def wall_scenario(*, duration: float = WALL_DURATION, progress: bool | None = None) -> ScenarioOutput:
    """The SCARA's tip driven into a rigid and a soft wall in MuJoCo, the wall gone mid-contact: PVFC vs computed torque.

    PVFC and computed torque at K_p = 400/s² and 1600/s² (``tracker``, ``stiff_tracker``), each
    against both walls. Metrics ``{wall}_{controller}_{figure}`` for each figure of
    [`WallRun.figures`][pvfc.experiments.wall.WallRun.figures]; the main result is PVFC against
    the soft wall, the others' arrays are extras prefixed ``{wall}_{controller}``.
    """
    from .output import ScenarioOutput, prefixed
    from .wall_figures import wall_figures

    duration = finite_number("duration", duration, positive=True, unit="s")
    robot = wall_robot()
    runs = {
        (wall, label): run_wall(make(robot), robot, wall=wall, duration=duration, progress=progress)
        for wall in WALLS
        for label, make in SCENARIO_CONTROLLERS.items()
    }
    metrics = {
        f"{wall}_{label}_{key}": value
        for (wall, label), run in runs.items()
        for key, value in run.figures().items()
    }
    main = runs[("soft", "pvfc")]
    extras = {
        key: value
        for (wall, label), run in runs.items()
        if (wall, label) != ("soft", "pvfc")
        for key, value in prefixed(f"{wall}_{label}", run.result).items()
    }
    bound = force_bound(main.wall, ENERGY)
    lines = [
        f"wall: the tip into a wall at x = {main.wall.plane:g} m (the path {100 * main.path_depth:.1f} cm past it), "
        f"removed at {REMOVE_AT:g} s; soft wall k = {main.wall.stiffness:g} N/m, PVFC's bound √(2kĒ) = {bound:.1f} N",
        f"  {'wall':6s} {'controller':14s} {'peak F':>9s} {'mean F':>9s} {'created':>9s} {'overshoot':>10s} {'v after':>8s}",
        f"  {'':6s} {'':14s} {'[N]':>9s} {'[N]':>9s} {'[J]':>9s} {'[m]':>10s} {'[m/s]':>8s}",
        *(
            f"  {wall:6s} {label:14s} {run.peak_contact_force:9.2f} {run.mean_contact_force:9.2f} "
            f"{run.created_energy:9.3g} {run.overshoot:10.4f} {run.peak_speed_after_loss:8.3f}"
            for (wall, label), run in runs.items()
        ),
    ]
    return ScenarioOutput(
        name="wall",
        result=main.result,
        metrics=metrics,
        summary=lines,
        plot=lambda folder: wall_figures(runs, folder),
        extras=extras,
    )
