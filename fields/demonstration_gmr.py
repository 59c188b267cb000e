"""Gaussian mixture regression of a velocity on a position, in closed form with its Jacobian.

A Gaussian mixture on the joint variable (y, z), with z = τẏ, gives the conditional mean
(Calinon, Guenter & Billard, IEEE T-SMC B 2007; Khansari-Zadeh & Billard, IEEE T-RO 2011, eq. 8)

    f(y) = Σₖ hₖ(y) bₖ(y),   bₖ(y) = (μᵥₖ + Aₖ (y − μₓₖ)) / τ,   Aₖ = Σᵥₓₖ Σₓₓₖ⁻¹,
    hₖ(y) = πₖ N(y; μₓₖ, Σₓₓₖ) / Σⱼ πⱼ N(y; μₓⱼ, Σₓₓⱼ),

and, with gₖ = ∇ log N(y; μₓₖ, Σₓₓₖ) = −Σₓₓₖ⁻¹(y − μₓₖ) and ḡ = Σₖ hₖ gₖ (so ∇hₖ = hₖ(gₖ − ḡ)),
its Jacobian

    ∂f/∂y = Σₖ hₖ Aₖ/τ + Σₖ hₖ (bₖ − f)(gₖ − ḡ)ᵀ.

The responsibilities are computed from log-densities (log-sum-exp), so f stays finite far from
the data, where one component takes over and f becomes that component's affine regression.
The mixture is fitted by scikit-learn's ``GaussianMixture`` (EM, full covariances); scikit-learn
is imported only when a mixture is fitted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pvfc.errors import InvalidParameterError, MissingDependencyError

__all__ = ["MixtureRegression", "fit_mixture_regression"]


@dataclass(frozen=True, eq=False)
class MixtureRegression:
    """The regression f(y) of the module docstring: a mixture of K Gaussians on (y, τẏ) ∈ R²ᵈ.

    Attributes:
        priors: πₖ, shape (K,).
        means: (μₓₖ, μᵥₖ) stacked, shape (K, 2d).
        covariances: the joint covariances, shape (K, 2d, 2d).
        time_scale: τ [s]: the mixture's second block is τẏ (positions and scaled velocities of one size).
    """

    priors: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    time_scale: float
    _precision: np.ndarray = field(init=False, repr=False)  # Σₓₓₖ⁻¹
    _gain: np.ndarray = field(init=False, repr=False)  # Aₖ/τ
    _offset: np.ndarray = field(init=False, repr=False)  # μᵥₖ/τ
    _log_weight: np.ndarray = field(init=False, repr=False)  # log πₖ − ½ log det(2πΣₓₓₖ)

    def __post_init__(self) -> None:
        K, twice = self.means.shape
        d = twice // 2
        Sxx = self.covariances[:, :d, :d]
        Svx = self.covariances[:, d:, :d]
        precision = np.linalg.inv(Sxx)
        _, logdet = np.linalg.slogdet(Sxx)
        object.__setattr__(self, "_precision", precision)
        object.__setattr__(self, "_gain", np.einsum("kij,kjl->kil", Svx, precision) / self.time_scale)
        object.__setattr__(self, "_offset", self.means[:, d:] / self.time_scale)
        object.__setattr__(
            self, "_log_weight", np.log(self.priors) - 0.5 * (logdet + d * np.log(2.0 * np.pi))
        )

    def kernel_arrays(self) -> tuple[np.ndarray, ...]:
        """(μₓ, Σₓₓ⁻¹, A/τ, μᵥ/τ, log-weights) as contiguous arrays: what the compiled kernel reads."""
        d = self.dimension
        arrays = (self.means[:, :d], self._precision, self._gain, self._offset, self._log_weight)
        return tuple(np.ascontiguousarray(a, dtype=float) for a in arrays)

    @property
    def dimension(self) -> int:
        """The size d of y."""
        return int(self.means.shape[1] // 2)

    def evaluate(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """f(y) and ∂f/∂y at each row of Y (shape (N, d)): shapes (N, d) and (N, d, d) [1/s]."""
        d = self.dimension
        D = Y[:, None, :] - self.means[None, :, :d]  # y − μₓₖ, (N, K, d)
        G = -np.einsum("kij,nkj->nki", self._precision, D)  # gₖ
        log_density = self._log_weight[None, :] + 0.5 * np.einsum("nki,nki->nk", D, G)
        log_density -= log_density.max(axis=1, keepdims=True)
        h = np.exp(log_density)
        h /= h.sum(axis=1, keepdims=True)
        B = self._offset[None] + np.einsum("kij,nkj->nki", self._gain, D)  # bₖ(y)
        F = np.einsum("nk,nki->ni", h, B)
        G_bar = np.einsum("nk,nki->ni", h, G)
        J = np.einsum("nk,kij->nij", h, self._gain) + np.einsum(
            "nk,nki,nkj->nij", h, B - F[:, None, :], G - G_bar[:, None, :]
        )
        return F, J


def fit_mixture_regression(
    Y: np.ndarray,
    Y_dot: np.ndarray,
    *,
    components: int,
    reg_covar: float,
    random_state: int,
    max_iter: int = 200,
) -> MixtureRegression:
    """EM on the samples (yᵢ, τẏᵢ) (shapes (N, d)), τ chosen so both halves have the same spread.

    ``reg_covar`` is added to the covariances' diagonals in the units of y (the caller normalizes
    y to about unit size): it keeps components on a run of samples along an axis, as LASA's ends
    have, from becoming singular. The EM is deterministic for a fixed ``random_state``.
    Set ``OPENBLAS_NUM_THREADS=1`` on a machine of few cores: the EM's small matrix products are
    several times slower with threaded BLAS there.
    """
    try:
        from sklearn.mixture import GaussianMixture
    except ImportError as err:  # a core dependency, but say so by name if it is missing
        raise MissingDependencyError(
            "DemonstrationField.fit needs scikit-learn: pip install scikit-learn"
        ) from err
    if Y.shape[0] < 2 * components:
        raise InvalidParameterError(
            f"components = {components} with {Y.shape[0]} samples; expected at least "
            f"2 × components = {2 * components} samples (give more samples or fewer components)"
        )
    spread_y, spread_v = float(np.std(Y)), float(np.std(Y_dot))
    time_scale = spread_y / spread_v if spread_v > 0.0 else 1.0
    mixture = GaussianMixture(
        n_components=components,
        covariance_type="full",
        reg_covar=reg_covar,
        max_iter=max_iter,
        random_state=random_state,
    )
    mixture.fit(np.hstack((Y, time_scale * Y_dot)))
    return MixtureRegression(
        priors=np.asarray(mixture.weights_, dtype=float),
        means=np.asarray(mixture.means_, dtype=float),
        covariances=np.asarray(mixture.covariances_, dtype=float),
        time_scale=time_scale,
    )
