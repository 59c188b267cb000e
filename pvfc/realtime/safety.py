"""The safety layer between a controller and a robot: what it limits, what stops a run, how it stops.

Every cycle, in this order ([`Guards`][pvfc.realtime.safety.Guards]):

- **position and velocity guards**: a measured joint within ``position_margin`` of its limit, or
  faster than its velocity limit less ``velocity_margin``, stops the run;
- **watchdog**: ``watchdog_cycles`` consecutive late cycles (the loop's own time past
  ``deadline``) or commands the robot reports lost stop the run, before the robot's own reflex
  (Franka's, after 20);
- **torque limits** (the description's ``effort`` by default) clip the command, joint by joint;
- **torque-rate limit**: the command moves at most ``torque_rate`` · dt from the torque the robot
  holds (its report; the last one written where it gives none): Franka's 1000 N·m/s by default,
  1 N·m a cycle at 1 kHz, less a margin for rounding (`TORQUE_RATE_MARGIN`).

The two limits change the torque the robot gets; the change is paid for in the controller's
ledger ([`pvfc.control.Controller.amend`][pvfc.control.controller.Controller.amend]: PVFC's flywheel pays its
work, as it pays a saturated torque), so a limited torque creates no energy. A stop, whatever its cause (the
run's end, a guard, the watchdog, Ctrl-C, an exception), ramps down smoothly to rest through the same
limits ([`pvfc.realtime.stopping`][pvfc.realtime.stopping]), onto a brake
``g(q) − diag M(q) q̇ / stop_time_constant``: at the end and on Ctrl-C the controller's torque is blended out
over ``ramp_time``, on a guard the brake takes over at once. Size ``position_margin`` for the stopping
distance, about q̇ · stop_time_constant plus what the rate limit's ramp to the brake takes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..arguments import brief, finite_number, positive_integer
from ..errors import InvalidParameterError
from ..jit import compiled
from ..model.robot import Robot
from .backend import FRANKA_TORQUE_RATE

__all__ = ["CLIPPED", "RATE_LIMITED", "TORQUE_RATE_MARGIN", "Guards", "Safety"]

#: what :meth:`Guards.limit` reports it did, as bits
CLIPPED, RATE_LIMITED = 1, 2
#: how far inside Franka's torque rate the default stays [N·m/s]: 1e-5 N·m a cycle, more than single
#: precision's rounding of a torque up to 87 N·m (the robot differentiates what came over the wire;
#: libfranka's own limiter stays 1e-3 N·m/s inside, which rounding beats above 32 N·m)
TORQUE_RATE_MARGIN = 1e-2


@dataclass(frozen=True)
class Safety:
    """The safety layer's settings (module docstring); each guard is off with None.

    Attributes:
        torque_rate: the largest rate of change of the torque written [N·m/s]; by default
            Franka's 1000 N·m/s less `TORQUE_RATE_MARGIN` (a torque moving exactly 1 N·m a
            cycle is judged past the limit by the rounding of Δτ/dt).
        torque_limit: ``"urdf"`` (the description's ``effort``; joints without one unlimited) or
            one limit per joint [N·m or N].
        position_limit: ``"urdf"`` (the description's, ±inf for continuous joints) or
            ``(lower, upper)``, one pair of sequences [rad or m].
        position_margin: how close to a position limit a joint may come [rad or m].
        velocity_limit: ``"urdf"`` (the description's ``velocity``; 0 reads as unlimited) or one
            per joint [rad/s or m/s].
        velocity_margin: how close to a velocity limit a joint may come [rad/s or m/s].
        watchdog_cycles: consecutive late or lost cycles that stop the run.
        deadline: the loop's own time per cycle (read to write) past which a cycle is late [s];
            None: one period.
        ramp_time: how long a stop blends the controller's torque out [s].
        stop_time_constant: the brake's time constant T: ``−diag M(q) q̇ / T`` [s].
        rest_speed: the speed under which the robot is at rest, and the ramp-down ends [rad/s].
        stop_timeout: the longest a ramp-down lasts [s].
    """

    torque_rate: float | None = FRANKA_TORQUE_RATE - TORQUE_RATE_MARGIN
    torque_limit: str | tuple[float, ...] | None = "urdf"
    position_limit: str | tuple[tuple[float, ...], tuple[float, ...]] | None = "urdf"
    position_margin: float = 0.05
    velocity_limit: str | tuple[float, ...] | None = "urdf"
    velocity_margin: float = 0.1
    watchdog_cycles: int | None = 10
    deadline: float | None = None
    ramp_time: float = 0.2
    stop_time_constant: float = 0.1
    rest_speed: float = 0.01
    stop_timeout: float = 2.0

    def __post_init__(self) -> None:
        """Every number checked by name; the limits' shapes are checked against a robot by `guards`."""
        for name in ("torque_rate", "deadline"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, finite_number(name, value, positive=True))
        for name in ("position_margin", "velocity_margin", "ramp_time"):
            object.__setattr__(self, name, finite_number(name, getattr(self, name), nonnegative=True))
        for name in ("stop_time_constant", "rest_speed", "stop_timeout"):
            object.__setattr__(self, name, finite_number(name, getattr(self, name), positive=True))
        if self.watchdog_cycles is not None:
            object.__setattr__(
                self, "watchdog_cycles", positive_integer("watchdog_cycles", self.watchdog_cycles)
            )
        for name in ("torque_limit", "velocity_limit"):
            value = getattr(self, name)
            if isinstance(value, str) and value != "urdf":
                raise InvalidParameterError(
                    f"Safety.{name} = {value!r}; expected 'urdf', one limit per joint or None"
                )
            if value is not None and not isinstance(value, str):
                try:
                    limits = tuple(float(x) for x in np.asarray(value, dtype=float).ravel())
                except (TypeError, ValueError):
                    raise InvalidParameterError(
                        f"Safety.{name} = {value!r}; expected 'urdf', one limit per joint (numbers > 0) or None"
                    ) from None
                object.__setattr__(self, name, limits)
        if isinstance(self.position_limit, str) and self.position_limit != "urdf":
            raise InvalidParameterError(
                f"Safety.position_limit = {self.position_limit!r}; expected 'urdf', (lower, upper) or None"
            )

    def describe(self) -> dict[str, Any]:
        """The settings, as a record's ``meta`` holds them."""
        return {
            key: (list(value) if isinstance(value, tuple) else value) for key, value in asdict(self).items()
        }

    def guards(self, robot: Robot, rate: float) -> Guards:
        """The guards of a run of ``robot`` at ``rate`` [Hz]: every limit resolved to arrays."""
        return Guards(self, robot, rate)


def _per_joint(robot: Robot, name: str, value: object, urdf: np.ndarray) -> np.ndarray:
    """A limit per joint (inf: none), from ``"urdf"`` (where 0 or less reads as none), one per joint, or None."""
    n = robot.nv
    if value is None:
        return np.full(n, math.inf)
    if isinstance(value, str):
        return np.where(urdf > 0.0, urdf, math.inf)
    limit = np.asarray(value, dtype=float)
    if limit.shape != (n,) or not np.all(limit > 0.0) or np.any(np.isnan(limit)):
        raise InvalidParameterError(
            f"Safety.{name} = {brief(value)}; expected {n} limits > 0, one per joint of '{robot.name}'"
        )
    return limit


class Guards:
    """A run's safety layer: the `Safety` settings resolved for one robot and rate, and its state.

    Attributes:
        torque_limit, torque_step: per joint, |τᵢ| ≤ limitᵢ and |τᵢ − τᵢ,prev| ≤ stepᵢ (inf: off).
        lower, upper: the positions a joint may reach, its limits less the margin.
        speed: the speed a joint may reach, its limit less the margin (inf: off).
        deadline: the loop's own time per cycle past which a cycle is late [s].
    """

    def __init__(self, safety: Safety, robot: Robot, rate: float):
        self.safety, self.robot = safety, robot
        n = robot.nv
        period = 1.0 / rate
        if safety.stop_time_constant <= period:  # the discrete brake q̇ ← q̇(1 − dt/T) overshoots at T ≤ dt
            raise InvalidParameterError(
                f"Safety.stop_time_constant = {safety.stop_time_constant:g} s at {rate:g} Hz; expected more than "
                f"the period {period:g} s (at T ≤ dt the discrete brake q̇ ← q̇(1 − dt/T) stops or reverses the joints in one cycle; several periods for a smooth stop)"
            )
        self.torque_limit = _per_joint(robot, "torque_limit", safety.torque_limit, robot.effort_limit)
        rate_limit = math.inf if safety.torque_rate is None else safety.torque_rate * period
        self.torque_step = np.full(n, rate_limit)
        self.lower, self.upper = self._positions(safety, robot)
        self.speed = _per_joint(robot, "velocity_limit", safety.velocity_limit, robot.velocity_limit)
        self.speed = self.speed - safety.velocity_margin
        if np.any(self.speed <= 0.0):
            raise InvalidParameterError(
                f"Safety.velocity_margin = {safety.velocity_margin:g} leaves no speed to joints "
                f"{[robot.joint_names[i] for i in np.flatnonzero(self.speed <= 0.0)]}; expected a smaller margin"
            )
        self.deadline = period if safety.deadline is None else safety.deadline
        self.watchdog_cycles = safety.watchdog_cycles or 0
        self.troubled = 0  # consecutive late or lost cycles

    @staticmethod
    def _positions(safety: Safety, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
        n = robot.nv
        if safety.position_limit is None:
            return np.full(n, -math.inf), np.full(n, math.inf)
        if isinstance(safety.position_limit, str):
            lower, upper = robot.lower.copy(), robot.upper.copy()
            unset = lower >= upper  # a URDF's unset <limit> reads as lower = upper = 0
            lower[unset], upper[unset] = -math.inf, math.inf
        else:
            try:
                lower, upper = (np.asarray(side, dtype=float) for side in safety.position_limit)
            except (TypeError, ValueError):
                lower = upper = np.zeros(0)
            if lower.shape != (n,) or upper.shape != (n,) or not np.all(lower < upper):
                raise InvalidParameterError(
                    f"Safety.position_limit = {brief(safety.position_limit)}; expected (lower, upper), "
                    f"{n} numbers each with lower < upper, for '{robot.name}'"
                )
        margin = safety.position_margin
        lower, upper = lower + margin, upper - margin
        if np.any(lower >= upper):
            raise InvalidParameterError(
                f"Safety.position_margin = {margin:g} closes the range of joints "
                f"{[robot.joint_names[i] for i in np.flatnonzero(lower >= upper)]}; expected a smaller margin"
            )
        return lower, upper

    def limit(self, command: np.ndarray, previous: np.ndarray, out: np.ndarray) -> int:
        """``out`` ← ``command`` clipped to the torque limits, then moved at most one step from ``previous``.

        Returns what was done, as bits (`CLIPPED`, `RATE_LIMITED`; 0: ``out`` is ``command``).
        Clipping first keeps the result within the limits whenever ``previous`` is.
        """
        flags: int = compiled(_limit_kernel)(command, previous, self.torque_limit, self.torque_step, out)
        return flags

    def violation(self, q: np.ndarray, v: np.ndarray) -> str | None:
        """What a measured state violates (the joint, its value and the bound), or None."""
        code: int = compiled(_check_kernel)(q, v, self.lower, self.upper, self.speed)
        if code == 0:
            return None
        n = self.robot.nv
        i = (code - 1) % n
        joint = self.robot.joint_names[i]
        if code <= n:
            return (
                f"position_limit: joint '{joint}' at q = {q[i]:.6g}, outside [{self.lower[i]:.6g}, "
                f"{self.upper[i]:.6g}] (its limits less the margin of {self.safety.position_margin:g})"
            )
        return (
            f"velocity_limit: joint '{joint}' at q̇ = {v[i]:.6g}, faster than {self.speed[i]:.6g} (its "
            f"limit less the margin of {self.safety.velocity_margin:g})"
        )

    def watch(self, late: bool, lost_commands: int) -> str | None:
        """The watchdog: a message once ``watchdog_cycles`` consecutive cycles were late or lost, else None."""
        self.troubled = self.troubled + 1 if (late or lost_commands > 0) else 0
        if self.watchdog_cycles and self.troubled >= self.watchdog_cycles:
            return (
                f"watchdog: {self.troubled} consecutive cycles late (the loop's own time past "
                f"{self.deadline * 1e3:.3g} ms) or lost (the robot reports {lost_commands} lost in a row)"
            )
        return None


def _limit_kernel(
    command: np.ndarray, previous: np.ndarray, limit: np.ndarray, step: np.ndarray, out: np.ndarray
) -> int:
    """The torque and rate limits, joint by joint (`Guards.limit`). A kernel (`pvfc.jit.compiled`)."""
    flags = 0
    for i in range(command.shape[0]):
        x = command[i]
        if x > limit[i]:
            x, flags = limit[i], flags | CLIPPED
        elif x < -limit[i]:
            x, flags = -limit[i], flags | CLIPPED
        if x > previous[i] + step[i]:
            x, flags = previous[i] + step[i], flags | RATE_LIMITED
        elif x < previous[i] - step[i]:
            x, flags = previous[i] - step[i], flags | RATE_LIMITED
        out[i] = x
    return flags


def _check_kernel(
    q: np.ndarray, v: np.ndarray, lower: np.ndarray, upper: np.ndarray, speed: np.ndarray
) -> int:
    """0, or 1 + i for joint i outside its positions, or 1 + n + i for joint i too fast (NaN counts as outside). A kernel."""
    n = q.shape[0]
    for i in range(n):
        if not (lower[i] <= q[i] <= upper[i]):
            return 1 + i
    for i in range(n):
        if not (abs(v[i]) <= speed[i]):
            return 1 + n + i
    return 0
