"""Fit an ordered point chain with a uniform cubic B-spline (paper sec. 6.3, eqs. 54-59, 62).

Chord-length parameters (eqs. 54-55), the number of control points (eq. 56), and the
regularised least squares ``f(P) = |B P - X|^2 + lambda P^T R1 P + beta P^T R2 P`` (eq. 59) under
the equality constraints of eq. 62 (the first three control points fixed). That is an
equality-constrained quadratic program; eliminating the fixed points leaves the banded normal
equations ``(B^T B + lambda R1 + beta R2)_ff P_f = ...`` (half-bandwidth 3), solved by banded
Cholesky for both coordinates at once: O(K + N_C) work and memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import LinAlgError, solveh_banded

from encircle.geometry.bspline import basis_columns, combine, segment_gram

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


_GRAM1 = segment_gram(1)
_GRAM2 = segment_gram(2)
# the ten (i, i + d) entries of a 4 x 4 symmetric block that fall in the upper band
_PAIRS_I = np.array([i for d in range(BANDWIDTH + 1) for i in range(BANDWIDTH + 1 - d)])
_PAIRS_D = np.array([d for d in range(BANDWIDTH + 1) for _ in range(BANDWIDTH + 1 - d)])
# A[3 + r, c] couples the free point 3 + r to the held point c when c >= r (band of width 3)
_COUPLE_R, _COUPLE_C = np.array([(r, c) for r in range(3) for c in range(r, 3)]).T


@lru_cache(maxsize=64)
def _regularisation_band(n_control: int, lam: float, beta: float) -> np.ndarray:
    """Upper banded storage of ``lambda R1 + beta R2`` (App. D), cached: it only depends on N_C."""
    reg = lam * _GRAM1 + beta * _GRAM2
    ab = np.zeros((BANDWIDTH + 1, n_control))
    seg = np.arange(n_control - 3)
    for i, d in zip(_PAIRS_I, _PAIRS_D, strict=True):
        ab[BANDWIDTH - d, seg + i + d] += reg[i, i + d]
    ab.setflags(write=False)
    return ab


def _banded_normal_matrix(gamma, n_control, lam, beta):
    """Upper banded storage (``solveh_banded``) of ``B^T B + lambda R1 + beta R2``, and B's
    columns. Every point adds the outer product of its four basis values at rows/columns
    ``first + i``; all of them are accumulated with one ``bincount`` over the flattened band.
    """
    first, vt = basis_columns(gamma, n_control)
    products = vt[_PAIRS_I] * vt[_PAIRS_I + _PAIRS_D]  # (10, q)
    offsets = (BANDWIDTH - _PAIRS_D) * n_control + _PAIRS_I + _PAIRS_D
    flat = offsets[:, None] + first[None, :]
    ab = np.bincount(flat.ravel(), weights=products.ravel(), minlength=4 * n_control)
    ab = ab.reshape(BANDWIDTH + 1, n_control) + _regularisation_band(n_control, lam, beta)
    return ab, first, vt


def _cost(control, first, vt, points, lam, beta):
    """Residuals ``C(gamma_k) - X_k`` and ``f(P)`` of eq. 59 (regularisation per segment)."""
    resid = combine(first, vt, control) - points
    windows = control[np.arange(len(control) - 3)[:, None] + np.arange(4)]  # (segments, 4, 2)
    reg = float(np.sum(((lam * _GRAM1 + beta * _GRAM2) @ windows) * windows))
    return resid, float(np.sum(resid**2) + reg)


def _banded_quadratic(ab: np.ndarray, p: np.ndarray) -> float:
    """``sum_k P_k^T A P_k`` over the coordinates, for ``A`` in upper banded storage."""
    total = float(np.dot(ab[BANDWIDTH], np.einsum("ij,ij->i", p, p)))
    for d in range(1, BANDWIDTH + 1):
        total += 2.0 * float(np.dot(ab[BANDWIDTH - d, d:], np.einsum("ij,ij->i", p[:-d], p[d:])))
    return total


def objective(control_points, gamma, points, lam: float, beta: float) -> float:
    """``f(P)`` of eq. 59 (both coordinates)."""
    p = np.asarray(control_points, dtype=float)
    first, vt = basis_columns(gamma, len(p))
    return _cost(p, first, vt, np.asarray(points, dtype=float), lam, beta)[1]


@dataclass
class FitResult:
    control_points: np.ndarray  # (N_C, 2)
    gamma: np.ndarray  # (K,) parameters of the points
    rms_m: float  # RMS distance of C(gamma_k) to X_k [m]
    cost: float  # f(P), eq. 59


def normal_equations(points: np.ndarray, n_control: int, lam: float, beta: float, gamma):
    """``B^T B + lambda R1 + beta R2`` in upper banded storage and ``B^T X`` (N_C x 2): the
    normal equations of eq. 59 (also used by the curvature-limited fit)."""
    ab, first, vt = _banded_normal_matrix(gamma, n_control, float(lam), float(beta))
    idx = (first[None, :] + np.arange(4)[:, None]).ravel()
    both = np.concatenate((idx, idx + n_control))
    weights = np.concatenate(((vt * points[:, 0]).ravel(), (vt * points[:, 1]).ravel()))
    rhs = np.bincount(both, weights=weights, minlength=2 * n_control).astype(float)
    return ab, rhs.reshape(2, n_control).T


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
    ab, rhs = normal_equations(pts, n_control, lam, beta, gamma)
    if fixed is None:
        control = _solve(ab, rhs)
    else:
        fixed = np.asarray(fixed, dtype=float).reshape(3, 2)
        # coupling of the free points 3, 4, 5 to the fixed 0, 1, 2: A[3 + r, c] for c >= r
        m = min(3, n_control - 3)
        coupling = np.zeros((3, 3))
        sel = _COUPLE_R < m
        r, c = _COUPLE_R[sel], _COUPLE_C[sel]
        coupling[r, c] = ab[c - r, 3 + r]
        rhs_free = rhs[3:].copy()
        rhs_free[:m] -= (coupling @ fixed)[:m]
        free = _solve(ab[:, 3:], rhs_free)
        control = np.vstack((fixed, free))
    # f(P) = |X|^2 - 2 P.(B^T X) + P^T A P from the normal equations: O(N_C), no K-sized pass
    cost = float(np.vdot(pts, pts)) - 2.0 * float(np.vdot(control, rhs))
    cost += _banded_quadratic(ab, control)
    reg = _banded_quadratic(_regularisation_band(n_control, float(lam), float(beta)), control)
    rms = math.sqrt(max(cost - reg, 0.0) / len(pts)) if len(pts) else 0.0
    return FitResult(control, gamma, rms, cost)


def _solve(ab: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Banded Cholesky solve; a tiny ridge rescues a singular system (segments with no data)."""
    try:
        return solveh_banded(ab, rhs, check_finite=False)
    except (LinAlgError, ValueError):
        ridged = ab.copy()
        ridged[BANDWIDTH] += 1e-9 * max(1.0, float(np.max(np.abs(ab[BANDWIDTH]))))
        return solveh_banded(ridged, rhs, check_finite=False)
