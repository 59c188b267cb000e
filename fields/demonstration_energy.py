"""The learned Lyapunov function of a demonstration field: a weighted sum of asymmetric quadratics (WSAQF).

Khansari-Zadeh & Billard (CLF-DM, RAS 2014, eq. 21) write

    V(y) = yᵀP⁰y + Σₗ βₗ(y) sₗ(y)²,   sₗ(y) = yᵀPˡ(y − μₗ),   βₗ = 1 where sₗ ≥ 0, else 0,

with P⁰ ≻ 0 and Pˡ ⪰ 0. Here sₗ² βₗ is replaced by ψ(sₗ), a C² version of max(s, 0)²
(ψ = 0 for s ≤ 0, s³/(3ε) for 0 < s < ε, s² − εs + ε²/3 beyond), so that V is C² and the
corrected field is C¹. With no asymmetric term it is the quadratic V = yᵀP⁰y (the P-QLF of
Figueroa & Billard, CoRL 2018).

V is positive definite and radially unbounded (V ≥ yᵀP⁰y), and its gradient vanishes only at the
target: where ψ'(sₗ) > 0, sₗ > 0 and yᵀ∇sₗ = yᵀPˡy + sₗ > 0, so yᵀ∇V ≥ 2yᵀP⁰y > 0 for y ≠ 0.
Near the target V = yᵀP⁰y + O(|y|³).

The parameters are fitted to the demonstrations' samples by CLF-DM's cost of the alignments
ψᵢ = ∇V(yᵢ)ᵀẏᵢ/(|∇V(yᵢ)| |ẏᵢ|): J = mean[ψᵢ² where ψᵢ > 0, −w̄ψᵢ² where ψᵢ ≤ 0] (eq. 23).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LyapunovFunction", "fit_lyapunov_function"]

#: ε of ψ, in units of sₗ (the coordinates are scaled to about unit size)
SMOOTHING = 1e-2
#: P⁰ = LLᵀ + CONDITION·trace(LLᵀ)/d·I (normalized): its eigenvalue ratio ≥ CONDITION/(d + CONDITION); a flat V lets motions wander off
CONDITION = 0.3
#: the entries of Pˡ's Cholesky factors are kept in [−3, 3], and the centres μₗ in the data's box [−1, 1]ᵈ
FACTOR_BOUND = 3.0


@dataclass(frozen=True, eq=False)
class LyapunovFunction:
    """V(y) of the module docstring.

    Attributes:
        quadratic: P⁰ (d × d), positive definite.
        asymmetric: Pˡ stacked, shape (m, d, d), positive semidefinite (m = 0: V = yᵀP⁰y).
        centres: μₗ stacked, shape (m, d).
    """

    quadratic: np.ndarray
    asymmetric: np.ndarray
    centres: np.ndarray

    def evaluate(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """V, ∇V and the Hessian ∇²V at each row of Y (N, d): shapes (N,), (N, d), (N, d, d)."""
        P0 = self.quadratic
        PY = Y @ P0
        V = np.einsum("ni,ni->n", PY, Y)
        grad = 2.0 * PY
        hess = np.broadcast_to(2.0 * P0, (Y.shape[0], *P0.shape)).copy()
        for P, mu in zip(self.asymmetric, self.centres, strict=True):
            s = np.einsum("ni,ij,nj->n", Y, P, Y - mu)
            ds = 2.0 * Y @ P - P @ mu  # ∇sₗ (Pˡ symmetric)
            psi, dpsi, ddpsi = _psi(s)
            V += psi
            grad += dpsi[:, None] * ds
            hess += ddpsi[:, None, None] * np.einsum("ni,nj->nij", ds, ds) + (2.0 * dpsi)[:, None, None] * P
        return V, grad, hess

    @property
    def smallest_curvature(self) -> float:
        """λ_min(P⁰): V ≥ λ_min|y|², and near the target V = yᵀP⁰y + O(|y|³)."""
        return float(np.linalg.eigvalsh(self.quadratic)[0])


def _psi(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ψ(s), ψ'(s), ψ''(s): the C² stand-in for max(s, 0)² (module docstring)."""
    e = SMOOTHING
    psi, dpsi, ddpsi = np.zeros_like(s), np.zeros_like(s), np.zeros_like(s)
    low = (s > 0.0) & (s < e)
    high = s >= e
    psi[low], dpsi[low], ddpsi[low] = s[low] ** 3 / (3.0 * e), s[low] ** 2 / e, 2.0 * s[low] / e
    sh = s[high]
    psi[high], dpsi[high], ddpsi[high] = sh * sh - e * sh + e * e / 3.0, 2.0 * sh - e, 2.0
    return psi, dpsi, ddpsi


def _unpack(theta: np.ndarray, d: int, m: int) -> LyapunovFunction:
    rows, cols = np.tril_indices(d)
    t = rows.size
    L0 = np.zeros((d, d))
    L0[rows, cols] = theta[:t]
    S = L0 @ L0.T
    S += (CONDITION * np.trace(S) / d + 1e-12) * np.eye(d)
    asymmetric, centres = np.zeros((m, d, d)), np.zeros((m, d))
    for index in range(m):
        block = theta[t + index * (t + d) : t + (index + 1) * (t + d)]
        L = np.zeros((d, d))
        L[rows, cols] = block[:t]
        asymmetric[index], centres[index] = L @ L.T, block[t:]
    return LyapunovFunction(S * (d / np.trace(S)), asymmetric, centres)


def _cost(theta: np.ndarray, Y: np.ndarray, U: np.ndarray, m: int, weight: float) -> tuple[float, np.ndarray]:
    """CLF-DM's cost J(θ) of the unit directions U (N, d) at Y, and its exact gradient dJ/dθ.

    With g = ∇V(y), ψ = gᵀu/|g|: dJ/dg = φ'(ψ)(u − ψ g/|g|)/|g| =: r, then g = 2P⁰y +
    Σₗ ψ'(sₗ)Pˡ(2y − μₗ) is differentiated by P⁰ (through its trace and condition normalization),
    by each Pˡ = LₗLₗᵀ and by each μₗ.
    """
    d, count = Y.shape[1], Y.shape[0]
    rows, cols = np.tril_indices(d)
    t = rows.size
    V = _unpack(theta, d, m)
    _, G, _ = V.evaluate(Y)
    norm = np.linalg.norm(G, axis=1)
    psi = np.einsum("ni,ni->n", G, U) / norm
    slope = np.where(psi > 0.0, 2.0 * psi, -2.0 * weight * psi) / count
    R = slope[:, None] * (U - psi[:, None] * G / norm[:, None]) / norm[:, None]
    gradient = np.empty_like(theta)
    L0 = np.zeros((d, d))
    L0[rows, cols] = theta[:t]
    M = L0 @ L0.T
    S = M + (CONDITION * np.trace(M) / d + 1e-12) * np.eye(d)
    trace = np.trace(S)
    G0 = 2.0 * R.T @ Y  # dJ/dP⁰ (as a full matrix)
    G1 = (d / trace) * (G0 - (np.sum(G0 * S) / trace) * np.eye(d))
    G2 = G1 + (CONDITION / d) * np.trace(G1) * np.eye(d)
    gradient[:t] = ((G2 + G2.T) @ L0)[rows, cols]
    for index in range(m):
        offset = t + index * (t + d)
        L = np.zeros((d, d))
        L[rows, cols] = theta[offset : offset + t]
        P, mu = V.asymmetric[index], V.centres[index]
        s = np.einsum("ni,ij,nj->n", Y, P, Y - mu)
        _, dpsi, ddpsi = _psi(s)
        W = (2.0 * Y - mu) @ P
        alpha = ddpsi * np.einsum("ni,ni->n", R, W)
        GP = (alpha[:, None] * Y).T @ (Y - mu) + (dpsi[:, None] * R).T @ (2.0 * Y - mu)
        gradient[offset : offset + t] = ((GP + GP.T) @ L)[rows, cols]
        gradient[offset + t : offset + t + d] = -P @ (alpha @ Y + dpsi @ R)
    cost = float(np.where(psi > 0.0, psi * psi, -weight * psi * psi).mean())
    return cost, gradient


def fit_lyapunov_function(
    Y: np.ndarray,
    Y_dot: np.ndarray,
    *,
    asymmetric: int,
    weight: float = 1e-4,
    samples: int = 600,
    iterations: int = 100,
) -> LyapunovFunction:
    """V's parameters minimizing CLF-DM's cost on the samples (yᵢ, ẏᵢ) (N, d): module docstring.

    L-BFGS with the exact gradient, in two stages: the quadratic alone (P⁰'s Cholesky factor,
    from I), then everything (P⁰ from the first stage, Pˡ = 0.09 I, μₗ at samples evenly spread
    over the data); the second stage is kept only if its cost is lower. At most ``samples``
    samples (evenly strided), those at the target and at rest left out. Deterministic.
    """
    from scipy.optimize import minimize

    d = Y.shape[1]
    moving = (np.linalg.norm(Y, axis=1) > 1e-9) & (np.linalg.norm(Y_dot, axis=1) > 1e-12)
    Y, Y_dot = Y[moving], Y_dot[moving]
    if Y.shape[0] == 0:
        return LyapunovFunction(np.eye(d), np.zeros((0, d, d)), np.zeros((0, d)))
    step = max(1, Y.shape[0] // samples)
    Y, U = Y[::step], Y_dot[::step] / np.linalg.norm(Y_dot[::step], axis=1, keepdims=True)
    identity = np.eye(d)[np.tril_indices(d)]
    t = identity.size
    quadratic = minimize(
        _cost, identity, args=(Y, U, 0, weight), jac=True, method="L-BFGS-B", options={"maxiter": iterations}
    )
    if asymmetric == 0:
        return _unpack(quadratic.x, d, 0)
    picks = np.linspace(0, Y.shape[0] - 1, asymmetric + 2)[1:-1].astype(int)
    start = np.concatenate([quadratic.x, *[np.concatenate([0.3 * identity, Y[i]]) for i in picks]])
    bounds = [(None, None)] * t + [(-FACTOR_BOUND, FACTOR_BOUND)] * t + [(-1.0, 1.0)] * d
    bounds = bounds[:t] + bounds[t:] * asymmetric
    best = minimize(
        _cost,
        start,
        args=(Y, U, asymmetric, weight),
        jac=True,
        method="L-BFGS-B",
        bounds=bounds,
        options={"maxiter": iterations},
    )
    if not best.fun < quadratic.fun:  # the asymmetric terms did not help: the quadratic, exactly
        return _unpack(np.concatenate([quadratic.x, np.zeros(best.x.size - t)]), d, asymmetric)
    return _unpack(best.x, d, asymmetric)
