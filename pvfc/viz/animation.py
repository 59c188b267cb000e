"""A recorded run as meshcat keyframes: the robot's poses, its flywheel's angle, a moving target.

Each function writes one kind of track into a ``meshcat.animation.Animation`` at the frames'
times; `pvfc.viz.Viewer.animate` calls them and sends the animation once.
"""

from __future__ import annotations

from collections.abc import Callable

import meshcat
import meshcat.transformations as tf
import numpy as np
from meshcat.animation import Animation

from ..arguments import finite_number
from ..errors import DimensionError, InvalidParameterError, NonFiniteError
from ..model.robot import Robot
from ..simulation.result import SimulationResult

__all__ = [
    "POSES",
    "Placements",
    "check_result",
    "flywheel_angle",
    "frame_times",
    "has_flywheel",
    "key_flywheel",
    "key_robot",
    "key_target",
    "poses",
    "resample",
]

POSES = 60  # poses of a run the framing bounds

#: (node, 4 × 4 pose) of every visual of a robot at a configuration q: :meth:`RobotView.placements`.
Placements = Callable[[np.ndarray], list[tuple[str, np.ndarray]]]


def check_result(result: object, where: str, robot: Robot | None = None) -> SimulationResult:
    """``result`` itself when it is a `SimulationResult` of ``robot``'s joints, finite, else an error naming ``where``.

    A run of another robot reached Pinocchio (a raw IndexError or a kinematics error) and a
    diverged one meshcat (its NaN poses: "Eigenvalues did not converge").
    """
    if not isinstance(result, SimulationResult):
        raise InvalidParameterError(
            f"{where}: got a {type(result).__name__}; expected a SimulationResult "
            "(from pvfc.simulation.simulate, or SimulationResult.load)"
        )
    q = np.asarray(result.q)
    if robot is not None and (q.ndim != 2 or q.shape[1] != robot.nv):
        raise DimensionError(
            f"{where}: the run's q has shape {q.shape}; expected (T, {robot.nv}) for robot '{robot.name}' "
            "(a run of another robot?)"
        )
    bad = np.flatnonzero(~np.all(np.isfinite(q.reshape(len(q), -1)), axis=1))
    if bad.size:
        raise NonFiniteError(
            f"{where}: the run's q is not finite from t = {float(result.t[bad[0]]):g} s (sample {bad[0]} of "
            f"{len(q)}); expected a run that did not diverge"
        )
    return result


def checked_rate(name: str, value: object) -> float:
    """A frame rate or playback speed: a finite number > 0, refused by ``name`` (0 divided, < 0 drew nothing)."""
    return finite_number(name, value, positive=True)


def has_flywheel(result: SimulationResult) -> bool:
    """True for a run whose flywheel turned (a controller with a flywheel, not all at rest)."""
    velocity = result.flywheel_velocity
    return velocity is not None and bool(np.any(velocity != 0.0))


def poses(q: np.ndarray, count: int = POSES) -> np.ndarray:
    """At most ``count`` rows of a run's q, evenly spread, the first and last included."""
    q = np.atleast_2d(q)
    rows: np.ndarray = q[np.unique(np.linspace(0, len(q) - 1, min(count, len(q))).round().astype(int))]
    return rows


def resample(t: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """``values`` (T × m) sampled at ``t`` (T), interpolated at ``times`` (k × m)."""
    return np.stack([np.interp(times, t, values[:, k]) for k in range(values.shape[1])], axis=1)


def frame_times(end: float, speed: float, fps: int) -> np.ndarray:
    """The times [s] of an animation's frames over [0, ``end``], at ``fps`` played ``speed`` × real time."""
    return np.arange(0.0, end + 1e-9, speed / fps)


def flywheel_angle(result: SimulationResult) -> np.ndarray:
    """x_F(t) = ∫ẋ_F dt by the trapezoid rule [rad]."""
    v = result.flywheel_velocity
    if v is None:
        raise InvalidParameterError("flywheel_angle: the run has no flywheel (a controller without one)")
    return np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(result.t))))


def key_robot(
    animation: Animation,
    visualizer: meshcat.Visualizer,
    placements: Placements,
    result: SimulationResult,
    times: np.ndarray,
) -> int:
    """Key every visual's pose at the run's q interpolated at ``times``; returns the frame count."""
    q = resample(result.t, result.q, times)
    for frame, qk in enumerate(q):
        with animation.at_frame(visualizer, frame) as at:
            for node, transform in placements(qk):
                at[node].set_transform(transform)
    return len(q)


def key_flywheel(
    animation: Animation,
    visualizer: meshcat.Visualizer,
    node: str,
    centre: np.ndarray,
    result: SimulationResult,
    times: np.ndarray,
) -> None:
    """Key the disc at ``node`` (centred at ``centre`` [m]) turned about z by ∫ẋ_F dt at ``times``."""
    angles = np.interp(times, result.t, flywheel_angle(result))
    at_centre = tf.translation_matrix(centre)
    for frame, angle in enumerate(angles):
        with animation.at_frame(visualizer, frame) as at:
            at[node].set_transform(at_centre @ tf.rotation_matrix(angle, [0, 0, 1]))


def key_target(
    animation: Animation,
    visualizer: meshcat.Visualizer,
    node: str,
    path: tuple[np.ndarray, np.ndarray],
    times: np.ndarray,
) -> None:
    """Key the marker at ``node`` along ``path`` = (times [s], positions (T × 3) [m]) at ``times``."""
    at_frames = resample(np.asarray(path[0]), np.asarray(path[1]), times)
    for frame, position in enumerate(at_frames):
        with animation.at_frame(visualizer, frame) as at:
            at[node].set_transform(tf.translation_matrix(position))
