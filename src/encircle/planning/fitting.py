"""Fit an ordered point chain with a uniform cubic B-spline (paper sec. 6.3, eqs. 54-59, 62).

Chord-length parameters (eqs. 54-55), the number of control points (eq. 56), and the
regularised least squares ``f(P) = |B P - X|^2 + lambda P^T R1 P + beta P^T R2 P`` (eq. 59) under
the equality constraints of eq. 62 (the first three control points fixed). That is an
equality-constrained quadratic program; eliminating the fixed points leaves the banded normal
equations ``(B^T B + lambda R1 + beta R2)_ff P_f = ...`` (half-bandwidth 3), solved by banded
Cholesky for both coordinates at once: O(K + N_C) work and memory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import LinAlgError, solveh_banded

from encircle.geometry.bspline import basis_rows, segment_gram

BANDWIDTH = 3


def chord_length(points: np.ndarray) -> float:
    """``D_X``, the length of the polyline through the ordered points (eq. 54)."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def number_of_control_points(total_length_m: float, rho_m: float, minimum: int = 4) -> int:
    """``N_C = max(round(D_X / rho), 4)`` (eq. 56); ``rho`` is metres per control point."""
    if not rho_m > 0:
        raise ValueError(f"rho_m must be > 0, got {rho_m}")
    return max(round(total_length_m / rho_m), minimum)


def chord_parameters(points: np.ndarray, n_control: int) -> np.ndarray:
    """``gamma_k`` by chord length on ``[0, N_C - 3]`` (eq. 55)."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    total = steps.sum()
    gamma_max = n_control - 3
    if total <= 0:
        return np.linspace(0.0, gamma_max, len(points))
    return np.concatenate(([0.0], np.cumsum(steps) / total * gamma_max))


def _banded_normal_matrix(gamma, n_control, lam, beta):
    """Upper banded storage (``solveh_banded``) of ``B^T B + lambda R1 + beta R2``, and B's rows."""
    first, values = basis_rows(gamma, n_control)
    ab = np.zeros((BANDWIDTH + 1, n_control))
    for d in range(BANDWIDTH + 1):
        for i in range(BANDWIDTH + 1 - d):
            ab[BANDWIDTH - d] += np.bincount(
                first + i + d, weights=values[:, i] * values[:, i + d], minlength=n_control
            )
    reg = lam * segment_gram(1) + beta * segment_gram(2)
    seg = np.arange(n_control - 3)
    for d in range(BANDWIDTH + 1):
        for i in range(BANDWIDTH + 1 - d):
            ab[BANDWIDTH - d, seg + i + d] += reg[i, i + d]
    return ab, first, values


def objective(control_points, gamma, points, lam: float, beta: float) -> float:
    """``f(P)`` of eq. 59 (both coordinates); the regularisation summed segment by segment."""
    p = np.asarray(control_points, dtype=float)
    first, values = basis_rows(gamma, len(p))
    idx = first[:, None] + np.arange(4)
    resid = np.einsum("qk,qkd->qd", values, p[idx]) - points
    windows = p[np.arange(len(p) - 3)[:, None] + np.arange(4)]  # (segments, 4, 2)
    gram = lam * segment_gram(1) + beta * segment_gram(2)
    reg = np.einsum("sid,ij,sjd->", windows, gram, windows)
    return float(np.sum(resid**2) + reg)


@dataclass
class FitResult:
    control_points: np.ndarray  # (N_C, 2)
    gamma: np.ndarray  # (K,) parameters of the points
    rms_m: float  # RMS distance of C(gamma_k) to X_k [m]
    cost: float  # f(P), eq. 59


def fit_bspline(
    points: np.ndarray,
    n_control: int,
    lam: float = 0.05,
    beta: float = 0.01,
    fixed=None,
    gamma: np.ndarray | None = None,
) -> FitResult:
    """Minimise eq. 59; with ``fixed`` (3 x 2), ``P_0..P_2`` are held to it (eq. 62)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if n_control < 4:
        raise ValueError(f"n_control must be >= 4, got {n_control}")
    if gamma is None:
        gamma = chord_parameters(pts, n_control)
    ab, first, values = _banded_normal_matrix(gamma, n_control, lam, beta)
    rhs = np.zeros((n_control, 2))
    for i in range(4):
        for k in range(2):
            rhs[:, k] += np.bincount(first + i, weights=values[:, i] * pts[:, k],
                                     minlength=n_control)  # fmt: skip
    if fixed is None:
        control = _solve(ab, rhs)
    else:
        fixed = np.asarray(fixed, dtype=float).reshape(3, 2)
        # coupling of the free points 3, 4, 5 to the fixed 0, 1, 2: A[3 + r, c] for c >= r
        rhs_free = rhs[3:].copy()
        for r in range(min(3, n_control - 3)):
            for c in range(r, 3):
                rhs_free[r] -= ab[BANDWIDTH - (3 + r - c), 3 + r] * fixed[c]
        free = _solve(ab[:, 3:], rhs_free)
        control = np.vstack((fixed, free))
    idx = first[:, None] + np.arange(4)
    resid = np.einsum("qk,qkd->qd", values, control[idx]) - pts
    rms = float(np.sqrt(np.mean(np.sum(resid**2, axis=1)))) if len(pts) else 0.0
    return FitResult(control, gamma, rms, objective(control, gamma, pts, lam, beta))


def _solve(ab: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Banded Cholesky solve; a tiny ridge rescues a singular system (segments with no data)."""
    try:
        return solveh_banded(ab, rhs, check_finite=False)
    except (LinAlgError, ValueError):
        ridged = ab.copy()
        ridged[BANDWIDTH] += 1e-9 * max(1.0, float(np.max(np.abs(ab[BANDWIDTH]))))
        return solveh_banded(ridged, rhs, check_finite=False)
