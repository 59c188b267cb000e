"""A velocity field learned from demonstrations: stable at their common target by construction, and bounded.

[`DemonstrationField.fit`][pvfc.fields.demonstration.DemonstrationField.fit] takes demonstrations (t, x) — in
joint space, or in a frame's task space — and builds, in coordinates y = (x − x*)/L centred on their target x*
and scaled by
their extent L:

1. f, the Gaussian mixture regression of ẏ on y (`pvfc.fields.demonstration_gmr`);
2. V = yᵀPy, a quadratic Lyapunov function learned from the same samples, and the smooth
   correction and bound of `pvfc.fields.demonstration_lyapunov`, which make
   ∇Vᵀf̂ ≤ −σρ < 0 away from the target and |f̂| < s everywhere.

V is positive definite and radially unbounded and V̇ is negative definite, so x* is globally
asymptotically stable (Lyapunov's theorem); the speed bound s gives PVFC a finite Ē. The field is
C¹ (its Jacobian is exact, so [`rate`][pvfc.fields.demonstration.DemonstrationField.rate] is exact) and equals
−k(x − x*) to first order at the target. ``docs/demonstrations.md`` derives each step and cites the methods.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from pvfc.arguments import finite_number, positive_integer, whole_number
from pvfc.errors import DimensionError, InvalidParameterError, NonFiniteError

from .batch import value_and_rate_batch
from .demonstration_data import Demonstrations, checked_demonstrations
from .demonstration_energy import SMOOTHING, LyapunovFunction, fit_lyapunov_function
from .demonstration_file import SCALARS, load_arrays, save_arrays
from .demonstration_gmr import MixtureRegression, fit_mixture_regression
from .demonstration_kernel import field_rows, rows_kernel
from .demonstration_lyapunov import anchored, bounded, corrected, restored
from .demonstration_rollout import rollout
from .field import ContourField

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

__all__ = ["DemonstrationField"]


class DemonstrationField(ContourField):
    """A learned, globally stable, bounded velocity field (module docstring); build it with `fit`.

    Args:
        regression: the mixture regression f of ẏ on y.
        lyapunov: P of V = yᵀPy (d × d, positive definite).
        target: x* (d,) [data units].
        length: L [data units]: y = (x − x*)/L.
        anchor_radius: ℓ, the radius about x* inside which f gives way to −k(x − x*) [data units].
        anchor_rate: k [1/s].
        decrease: ρ₀ of ρ(y) = ρ₀r_ρ²(1 − exp(−V(y)/r_ρ²)), the least rate V must fall at [1/s].
        decrease_radius: r_ρ (a value of √V): ρ ≈ ρ₀V where V ≪ r_ρ², ρ₀r_ρ² beyond.
        max_speed: s, the bound on |V| [data units/s].
        speed_floor: ε of the speed restoration [data units/s].
        least_rate: κ [1/s]: the restored speed is at least κ|x − x*| (0: none).
        points: the demonstrations' samples (S, d) [data units], for
            [`error`][pvfc.fields.demonstration.DemonstrationField.error].
        lengths: each demonstration's number of samples in ``points``.
    """

    def __init__(
        self,
        regression: MixtureRegression,
        lyapunov: LyapunovFunction,
        target: np.ndarray,
        length: float,
        *,
        anchor_radius: float,
        anchor_rate: float,
        decrease: float,
        decrease_radius: float,
        max_speed: float,
        speed_floor: float,
        least_rate: float = 0.0,
        points: np.ndarray,
        lengths: np.ndarray,
    ) -> None:
        self.regression = regression
        self.lyapunov = lyapunov
        self.target = np.asarray(target, dtype=float)
        self.dimension = int(self.target.size)
        self.length = float(length)
        self.anchor_radius = float(anchor_radius)
        self.anchor_rate = float(anchor_rate)
        self.decrease = float(decrease)
        self.decrease_radius = float(decrease_radius)
        self.max_speed = float(max_speed)
        self.speed_floor = float(speed_floor)
        self.least_rate = float(least_rate)
        self.points = np.asarray(points, dtype=float)
        self.lengths = np.asarray(lengths, dtype=int)

    # ---- fitting
    @classmethod
    def fit(
        cls,
        demos: Sequence[tuple[ArrayLike, ArrayLike]],
        *,
        components: int = 6,
        random_state: int = 0,
        reg_covar: float = 1e-4,
        stride: int = 2,
        lyapunov: str = "learned",
        target_tolerance: float | None = None,
        max_speed: float | None = None,
        anchor_radius: float | None = None,
        decrease: float = 1.0,
        decrease_radius: float = 0.1,
        asymmetric: int = 3,
        speed_floor: float = 0.001,
        least_rate: float = 0.03,
    ) -> DemonstrationField:
        """Fit the field to demonstrations ``demos``: a sequence of (t, x), t (T,) [s], x (T, d).

        Args:
            demos: the demonstrations, all ending at one target (within ``target_tolerance``).
            components: K, the mixture's Gaussians.
            random_state: the EM's seed: a fixed seed gives the same field, bit for bit.
            reg_covar: added to each covariance's diagonal, in units of (x/L)² (keeps components
                on a run of samples along an axis from becoming singular).
            stride: fit on every ``stride``-th sample of each demonstration (the EM's cost is linear in it).
            lyapunov: ``"learned"`` (P fitted to the data, CLF-DM's cost) or ``"euclidean"`` (P = I).
            target_tolerance: how far a demonstration's last point may be from their mean
                [data units]; default 1 % of the data's extent.
            max_speed: s [data units/s]; default twice the demonstrations' peak speed.
            anchor_radius: ℓ [data units]; default 2 % of the data's extent.
            decrease: ρ₀ as a fraction of k, in (0, 4/3) (from 4/3 on the correction
                would act at the target itself).
            decrease_radius: r_ρ: where V ≪ r_ρ² (near the target) V must fall at least at ρ₀V,
                an exponential approach; beyond, at ρ₀r_ρ² (a light touch on the data).
            asymmetric: the learned V's asymmetric terms (``lyapunov="learned"``).
            speed_floor: ε of the speed restoration, as a fraction of the demonstrations' median speed.
            least_rate: κ as a fraction of k: the field moves at least at κ|x − x*| (where the
                regression is slow, about the demonstrations' starts, which are at rest); 0: no floor.

        Set ``OPENBLAS_NUM_THREADS=1`` on machines of few cores: the EM is several times faster.
        """
        if not 0.0 < finite_number("decrease", decrease) < 4.0 / 3.0:
            raise InvalidParameterError(f"decrease = {decrease:g}; expected a number in (0, 4/3)")
        if lyapunov not in ("learned", "quadratic", "euclidean"):
            raise InvalidParameterError(
                f"lyapunov = {lyapunov!r}; expected 'learned', 'quadratic' or 'euclidean'"
            )
        settings = _Settings(
            components=positive_integer("components", components),
            random_state=whole_number("random_state", random_state),
            reg_covar=finite_number("reg_covar", reg_covar, positive=True),
            stride=positive_integer("stride", stride),
            lyapunov=lyapunov,
            asymmetric=whole_number("asymmetric", asymmetric),
            max_speed=None if max_speed is None else finite_number("max_speed", max_speed, positive=True),
            anchor_radius=None
            if anchor_radius is None
            else finite_number("anchor_radius", anchor_radius, positive=True),
            decrease=decrease,
            decrease_radius=finite_number("decrease_radius", decrease_radius, positive=True),
            speed_floor=finite_number("speed_floor", speed_floor, positive=True),
            least_rate=finite_number("least_rate", least_rate, nonnegative=True),
        )
        data = checked_demonstrations(demos, target_tolerance=target_tolerance)  # type: ignore[arg-type]
        return cls._fitted(data, settings)

    @classmethod
    def _fitted(cls, data: Demonstrations, settings: _Settings) -> DemonstrationField:
        components, stride = settings.components, settings.stride
        L = data.extent
        if not L > 0.0:
            raise InvalidParameterError(
                "demos: every sample is at one point; expected demonstrations that move"
            )
        Y, Y_dot = (data.positions - data.target) / L, data.velocities / L
        keep = np.concatenate([np.arange(0, n, stride) + start for n, start in _spans(data.lengths)])
        if keep.size < 2 * components:
            raise InvalidParameterError(
                f"components = {components} with {keep.size} samples (stride {stride}); expected at least "
                f"2 × components samples: give more samples, a smaller stride or fewer components"
            )
        regression = fit_mixture_regression(
            Y[keep],
            Y_dot[keep],
            components=components,
            reg_covar=settings.reg_covar,
            random_state=settings.random_state,
        )
        if settings.lyapunov == "euclidean":
            d = data.dimension
            V = LyapunovFunction(np.eye(d), np.zeros((0, d, d)), np.zeros((0, d)))
        else:
            terms = settings.asymmetric if settings.lyapunov == "learned" else 0
            V = fit_lyapunov_function(Y, Y_dot, asymmetric=terms)
        radius = 0.02 * L if settings.anchor_radius is None else settings.anchor_radius
        rate = _approach_rate(Y, Y_dot, radius / L)
        speeds = np.linalg.norm(data.velocities, axis=1)
        bound = 2.0 * float(speeds.max()) if settings.max_speed is None else settings.max_speed
        return cls(
            regression,
            V,
            data.target,
            L,
            anchor_radius=radius,
            anchor_rate=rate,
            decrease=settings.decrease * rate,
            decrease_radius=settings.decrease_radius,
            max_speed=bound,
            speed_floor=settings.speed_floor * float(np.median(speeds)),
            least_rate=settings.least_rate * rate,
            points=data.positions,
            lengths=data.lengths,
        )

    # ---- the field
    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """V(x) and ∂V/∂x at each row of X (shape (N, d)): shapes (N, d) [data units/s] and (N, d, d) [1/s].

        One compiled kernel, row by row (`pvfc.fields.demonstration_kernel`); the same as
        [`evaluate_steps`][pvfc.fields.demonstration.DemonstrationField.evaluate_steps] to rounding, which it
        gives way to where the JIT is off (``PVFC_JIT=0``).
        """
        X = np.ascontiguousarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.dimension:
            raise DimensionError(f"X has shape {X.shape}; expected (N, {self.dimension})")
        if self._rows is field_rows:  # the JIT is off: numpy's vectorized steps beat interpreted loops
            return self.evaluate_steps(X)
        F, J = np.empty(X.shape), np.empty((*X.shape, X.shape[1]))
        L = self.length
        self._rows(
            X,
            self.target,
            L,
            self._mixture,
            self._energy,
            self.anchor_radius / L,
            self.anchor_rate,
            self.decrease,
            self.decrease_radius,
            self.max_speed / L,
            self.speed_floor / L,
            self.least_rate,
            SMOOTHING,
            F,
            J,
        )
        return F, J

    def evaluate_steps(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`evaluate` by the numpy functions that document each step (the reference the kernel is tested against)."""
        L = self.length
        Y = (np.asarray(X, dtype=float) - self.target) / L
        F, J = self.regression.evaluate(Y)
        F, J = anchored(Y, F, J, radius=self.anchor_radius / L, rate=self.anchor_rate)
        F1, J1, _ = corrected(Y, F, J, self.lyapunov, decrease=self.decrease, radius=self.decrease_radius)
        F, J = restored(Y, F, J, F1, J1, floor=self.speed_floor / L, least_rate=self.least_rate)
        F, J = bounded(F, J, speed=self.max_speed / L)
        return L * F, J

    @functools.cached_property
    def _rows(self) -> Callable[..., None]:
        return rows_kernel()

    @functools.cached_property
    def _mixture(self) -> tuple[np.ndarray, ...]:
        return self.regression.kernel_arrays()

    @functools.cached_property
    def _energy(self) -> tuple[np.ndarray, ...]:
        V = self.lyapunov
        return tuple(np.ascontiguousarray(a, dtype=float) for a in (V.quadratic, V.asymmetric, V.centres))

    def value(self, q: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V(x) ∈ Rᵈ [data units/s]."""
        value: np.ndarray = self.evaluate(self._point(q, "q"))[0][0]
        return self._finite(value, q)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂V/∂x (d × d) [1/s], exact."""
        jacobian: np.ndarray = self.evaluate(self._point(q, "q"))[1][0]
        return self._finite(jacobian, q)

    def rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V̇ = (∂V/∂x) ẋ [data units/s²], exact."""
        return self.value_and_rate(q, v, t)[1]

    def value_and_rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """V and (∂V/∂x) ẋ from one evaluation."""
        F, J = self.evaluate(self._point(q, "q"))
        return F[0], J[0] @ self._point(v, "v")[0]

    def lyapunov_value(self, X: np.ndarray) -> np.ndarray:
        """V_L(x) = yᵀPy, y = (x − x*)/L, at each row of X (N, d): shape (N,) [dimensionless]."""
        Y = (np.atleast_2d(np.asarray(X, dtype=float)) - self.target) / self.length
        return self.lyapunov.evaluate(Y)[0]

    def lyapunov_rate(self, X: np.ndarray) -> np.ndarray:
        """dV_L/dt = ∇V_Lᵀ ẋ along the field, at each row of X: shape (N,) [1/s]; < 0 except at x*."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        Y = (X - self.target) / self.length
        F = self.evaluate(X)[0] / self.length
        rate: np.ndarray = np.einsum("ni,ni->n", self.lyapunov.evaluate(Y)[1], F)
        return rate

    def _point(self, q: ArrayLike, name: str) -> np.ndarray:
        x = np.asarray(q, dtype=float)
        if x.shape != (self.dimension,):
            raise DimensionError(f"{name} has shape {x.shape}; expected ({self.dimension},)")
        if not math.isfinite(sum(x.tolist())):
            raise NonFiniteError(f"{name} = {x.tolist()}; expected {self.dimension} finite numbers")
        return x[None, :]

    def _finite(self, result: np.ndarray, q: ArrayLike) -> np.ndarray:
        """``result`` of the field at ``q``, if finite: far beyond the demonstrations the regression overflows."""
        if not np.all(np.isfinite(result)):
            raise NonFiniteError(
                f"the field is not finite at x = {np.asarray(q, dtype=float).tolist()}: a point that far from the "
                f"demonstrations (their box {self.points.min(axis=0).tolist()} to {self.points.max(axis=0).tolist()}) "
                "overflows the regression; expected a point nearer them"
            )
        return result

    # ---- the demonstrations, as a contour
    @functools.cached_property
    def _tree(self) -> cKDTree:
        from scipy.spatial import cKDTree

        return cKDTree(self.points)

    @functools.cached_property
    def _tangents(self) -> np.ndarray:
        """The demonstrations' unit direction of motion at each sample (0 where at rest)."""
        tangents = np.vstack([np.gradient(self.points[a : a + n], axis=0) for n, a in _spans(self.lengths)])
        norms = np.linalg.norm(tangents, axis=1, keepdims=True)
        unit: np.ndarray = np.divide(tangents, norms, out=np.zeros_like(tangents), where=norms > 0.0)
        return unit

    def error(self, X: ArrayLike) -> np.ndarray:
        """Distance from each row of X (N, d) to the nearest demonstration sample, shape (N,) [data units]."""
        distance, _ = self._tree.query(np.atleast_2d(np.asarray(X, dtype=float)))
        return np.asarray(distance, dtype=float)

    def contour_error(self, q: np.ndarray) -> np.ndarray:
        """`error` at each configuration of a run (q time-major) [data units]."""
        return self.error(q)

    def contouring_speed(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Speed along the demonstrations: ẋ · (their direction at the nearest sample) [data units/s]."""
        _, index = self._tree.query(np.atleast_2d(np.asarray(q, dtype=float)))
        speed: np.ndarray = np.einsum(
            "ni,ni->n", np.atleast_2d(np.asarray(v, dtype=float)), self._tangents[index]
        )
        return speed

    def demonstration(self, index: int) -> np.ndarray:
        """The samples of demonstration ``index`` (T, d) [data units]."""
        spans = list(_spans(self.lengths))
        n, start = spans[index]
        return self.points[start : start + n]

    # ---- rollouts, saving and loading
    def rollout(self, start: ArrayLike, times: ArrayLike, *, substeps: int = 1) -> np.ndarray:
        """ẋ = V(x) integrated from ``start`` ((d,) or (N, d)) by classical RK4, sampled at ``times`` (M,) [s].

        Returns shape (M, d) or (M, N, d). ``substeps`` RK4 steps between consecutive times.
        """
        return rollout(self.evaluate, int(self.target.size), start, times, substeps=substeps)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the fitted field to ``path`` (.npz: arrays only, loaded without pickle), atomically."""
        r, V = self.regression, self.lyapunov
        arrays = {
            "priors": r.priors,
            "means": r.means,
            "covariances": r.covariances,
            "quadratic": V.quadratic,
            "asymmetric": V.asymmetric,
            "centres": V.centres,
            "target": self.target,
            "points": self.points,
            "lengths": self.lengths,
        }
        scalars = (r.time_scale, self.length, self.anchor_radius, self.anchor_rate, self.decrease)
        rest = (self.decrease_radius, self.max_speed, self.speed_floor, self.least_rate)
        for key, value in zip(SCALARS, (*scalars, *rest), strict=True):
            arrays[key] = np.array(float(value))
        save_arrays(arrays, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> DemonstrationField:
        """The field `save` wrote to ``path``; a missing file, a damaged one or another format is refused by name."""
        a = load_arrays(path)
        return cls(
            MixtureRegression(a["priors"], a["means"], a["covariances"], float(a["time_scale"])),
            LyapunovFunction(a["quadratic"], a["asymmetric"], a["centres"]),
            a["target"],
            float(a["length"]),
            anchor_radius=float(a["anchor_radius"]),
            anchor_rate=float(a["anchor_rate"]),
            decrease=float(a["decrease"]),
            decrease_radius=float(a["decrease_radius"]),
            max_speed=float(a["max_speed"]),
            speed_floor=float(a["speed_floor"]),
            least_rate=float(a["least_rate"]),
            points=a["points"],
            lengths=a["lengths"].astype(int),
        )

    def __repr__(self) -> str:
        return (
            f"DemonstrationField(dimension={self.dimension}, components={self.regression.priors.size}, "
            f"demonstrations={self.lengths.size}, target={np.round(self.target, 6).tolist()})"
        )


@dataclass(frozen=True)
class _Settings:
    """`DemonstrationField.fit`'s settings, checked (its docstring says what each means)."""

    components: int
    random_state: int
    reg_covar: float
    stride: int
    lyapunov: str
    asymmetric: int
    max_speed: float | None
    anchor_radius: float | None
    decrease: float
    decrease_radius: float
    speed_floor: float
    least_rate: float


def _spans(lengths: np.ndarray) -> Any:
    """(n, start) of each demonstration in the stacked samples."""
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    return zip(lengths.tolist(), starts.tolist(), strict=True)


def _approach_rate(Y: np.ndarray, Y_dot: np.ndarray, radius: float) -> float:
    """k: the demonstrations' rate of approach −yᵀẏ/|y|² near the target (within 3ℓ), least-squares [1/s].

    Floored at a tenth of the rate at which the demonstrations sweep their extent, so k > 0.
    """
    r2 = np.einsum("ni,ni->n", Y, Y)
    near = (r2 < (3.0 * radius) ** 2) & (r2 > 0.0)
    sweep = float(np.median(np.linalg.norm(Y_dot, axis=1)))  # extent per second, about
    if not np.any(near):
        return max(sweep, 1e-9)
    rate = float(-np.einsum("ni,ni->", Y[near], Y_dot[near]) / r2[near].sum())
    return max(rate, 0.1 * sweep, 1e-9)


@value_and_rate_batch.register
def _demonstration(
    field: DemonstrationField, Q: np.ndarray, V: np.ndarray, t: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    Q, V = np.asarray(Q, dtype=float), np.asarray(V, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != field.dimension or V.shape != Q.shape:
        raise DimensionError(
            f"DemonstrationField batch: Q {Q.shape}, V {V.shape}; expected (N, {field.dimension}) each"
        )
    values, jacobians = field.evaluate(Q)
    return values, np.einsum("nij,nj->ni", jacobians, V)
