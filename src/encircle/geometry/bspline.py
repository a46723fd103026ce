"""Uniform, non-clamped cubic B-splines in the vectorial notation of the paper (eqs. 2-7, App. D).

A spline with ``n + 1`` control points ``P_0 .. P_n`` has ``n - 2`` segments; segment ``i``
covers ``gamma in [i, i + 1]`` and depends on ``P_i .. P_{i+3}`` only (eq. 6). Equivalently it is
the scipy B-spline of degree 3 on the integer knots ``-3, -2, ..., n + 1`` restricted to its base
interval ``[0, n - 2]``. Outside that interval the first or last segment's polynomial is continued,
so that evaluation never fails, but only ``[0, n - 2]`` is the curve.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

#: Basis matrix of eq. (6): ``[t^3, t^2, t, 1] @ M = [B_i, B_i+1, B_i+2, B_i+3]``.
BASIS_MATRIX = (
    np.array(
        [
            [-1.0, 3.0, -3.0, 1.0],
            [3.0, -6.0, 3.0, 0.0],
            [-3.0, 0.0, 3.0, 0.0],
            [1.0, 4.0, 1.0, 0.0],
        ]
    )
    / 6.0
)


def _monomials(t: np.ndarray, der: int) -> np.ndarray:
    """Rows ``d^der/dt^der [t^3, t^2, t, 1]`` for each ``t`` (shape ``(q, 4)``)."""
    one = np.ones_like(t)
    zero = np.zeros_like(t)
    if der == 0:
        cols = (t**3, t**2, t, one)
    elif der == 1:
        cols = (3.0 * t**2, 2.0 * t, one, zero)
    elif der == 2:
        cols = (6.0 * t, 2.0 * one, zero, zero)
    elif der == 3:
        cols = (6.0 * one, zero, zero, zero)
    else:
        cols = (zero, zero, zero, zero)
    return np.stack(cols, axis=-1)


def _monomial_derivative_map(der: int) -> np.ndarray:
    """Matrix ``A`` with ``d^der/dt^der [t^3, t^2, t, 1] = [1, t, t^2, t^3] @ A`` (exact)."""
    a = np.zeros((4, 4))
    # column j holds the coefficients of d^der t^(3 - j) in the monomials 1, t, t^2, t^3.
    for j, power in enumerate((3, 2, 1, 0)):
        if power >= der:
            coeff = 1.0
            for k in range(der):
                coeff *= power - k
            a[power - der, j] = coeff
    return a


def segment_gram(der: int) -> np.ndarray:
    """Exact ``int_0^1 b(t)^T b(t) dt`` for ``b(t) = d^der/dt^der ([t^3, t^2, t, 1] @ M)`` (App. D).

    The integral of monomials is the Hilbert matrix, so the result is exact in floating point up
    to rounding: no quadrature is involved.
    """
    hilbert = 1.0 / (np.arange(4)[:, None] + np.arange(4)[None, :] + 1.0)
    a = _monomial_derivative_map(der)
    gram = BASIS_MATRIX.T @ a.T @ hilbert @ a @ BASIS_MATRIX
    return 0.5 * (gram + gram.T)  # exactly symmetric, whatever the rounding


def n_segments(n_control_points: int) -> int:
    """Number of segments of a uniform cubic B-spline with this many control points."""
    return n_control_points - 3


def segment_index(gamma: np.ndarray, n_control_points: int) -> np.ndarray:
    """Index ``i = floor(gamma)`` of the segment used at ``gamma`` (clipped to the curve)."""
    last = n_segments(n_control_points) - 1
    return np.clip(np.floor(gamma), 0, last).astype(np.intp)


def basis_columns(gamma, n_control_points: int, der: int = 0):
    """Like :func:`basis_rows` but with the values transposed, shape ``(4, q)`` (fast path).

    The four uniform cubic basis polynomials of eq. 6 written out (Horner form).
    """
    if n_control_points < 4:
        raise ValueError(f"a cubic B-spline needs >= 4 control points, got {n_control_points}")
    gamma = np.asarray(gamma, dtype=float).reshape(-1)
    first = segment_index(gamma, n_control_points)
    t = gamma - first
    vt = np.empty((4, t.size))
    if der == 0:
        u = 1.0 - t
        t2 = t * t
        np.multiply(t2, t * (1.0 / 6.0), out=vt[3])
        np.multiply(u * u, u * (1.0 / 6.0), out=vt[0])
        np.subtract(3.0 * vt[3], t2, out=vt[1])
        vt[1] += 2.0 / 3.0
        np.subtract(1.0 - vt[0], vt[1], out=vt[2])  # partition of unity
        vt[2] -= vt[3]
    elif der == 1:
        u = 1.0 - t
        t2 = t * t
        vt[0] = -0.5 * u * u
        vt[1] = 1.5 * t2 - 2.0 * t
        vt[2] = -1.5 * t2 + t + 0.5
        vt[3] = 0.5 * t2
    elif der == 2:
        vt[0] = 1.0 - t
        vt[1] = 3.0 * t - 2.0
        vt[2] = -3.0 * t + 1.0
        vt[3] = t
    else:
        vt[:] = (_monomials(t, der) @ BASIS_MATRIX).T
    return first, vt


def basis_rows(gamma, n_control_points: int, der: int = 0):
    """The four non-zero basis values per parameter and the index of the first one.

    Returns ``(first, values)`` with ``first`` shape ``(q,)`` and ``values`` shape ``(q, 4)``:
    row ``k`` of the basis matrix has ``values[k]`` in columns ``first[k] .. first[k] + 3``.
    """
    first, vt = basis_columns(gamma, n_control_points, der)
    return first, vt.T


def basis_matrix(gamma, n_control_points: int, der: int = 0) -> sp.csr_matrix:
    """Sparse matrix ``B`` (shape ``(q, n + 1)``) with ``C^(der)(gamma) = B @ P`` per coordinate."""
    first, values = basis_rows(gamma, n_control_points, der)
    q = first.size
    rows = np.repeat(np.arange(q), 4)
    cols = (first[:, None] + np.arange(4)[None, :]).reshape(-1)
    return sp.csr_matrix((values.reshape(-1), (rows, cols)), shape=(q, n_control_points))


def stacked_basis_matrix(gamma, n_control_points: int, der: int = 0) -> sp.csr_matrix:
    """The block-diagonal ``B(gamma)`` of eq. (7): ``[C^x; C^y] = B @ [P^x; P^y]``."""
    b = basis_matrix(gamma, n_control_points, der)
    return sp.block_diag((b, b), format="csr")


def regularisation_matrix(n_control_points: int, der: int) -> sp.csr_matrix:
    """Exact ``R_der`` with ``int_0^{n-2} |C^(der)|^2 dgamma = P^T R P`` per coordinate (App. D).

    ``der = 1`` gives ``R1`` (length-like term), ``der = 2`` gives ``R2`` (bending term). The local
    4 x 4 Gram matrix of each segment is stacked along the diagonal (locality of B-splines), so the
    result is symmetric and banded with half-bandwidth 3.
    """
    n_seg = n_segments(n_control_points)
    if n_seg < 1:
        raise ValueError(
            f"a cubic B-spline needs at least 4 control points, got {n_control_points}"
        )
    local = segment_gram(der)
    offsets = np.arange(n_seg)
    rows = (offsets[:, None, None] + np.arange(4)[None, :, None]) + np.zeros((1, 1, 4), dtype=int)
    cols = (offsets[:, None, None] + np.arange(4)[None, None, :]) + np.zeros((1, 4, 1), dtype=int)
    data = np.broadcast_to(local, (n_seg, 4, 4))
    return sp.csr_matrix(
        (data.reshape(-1), (rows.reshape(-1), cols.reshape(-1))),
        shape=(n_control_points, n_control_points),
    )


def combine(first: np.ndarray, vt: np.ndarray, control_points: np.ndarray) -> np.ndarray:
    """``sum_i vt[i] * P[first + i]``: the curve (or a derivative) from basis columns (4, q).

    Written with 1-D ``np.take`` per coordinate: several times faster than 2-D fancy indexing
    or an einsum over gathered windows for the thousands of rows a fit has.
    """
    idx = [first + i for i in range(4)]
    out = np.empty((len(first), control_points.shape[1]))
    for d in range(control_points.shape[1]):
        col = np.ascontiguousarray(control_points[:, d])
        acc = vt[0] * np.take(col, idx[0])
        for i in range(1, 4):
            acc += vt[i] * np.take(col, idx[i])
        out[:, d] = acc
    return out


_FOUR = np.arange(4)


def evaluate_few(control_points: np.ndarray, gamma: np.ndarray, order: int) -> np.ndarray:
    """``[C, C', ..., C^(order)](gamma)``, shape ``(order + 1, q, d)``, for a few parameters: the
    four control points of each in one gather, then the basis rows of
    :func:`scalar_basis_rows` on arrays. Order 2 at 2-16 gammas: 70-120 us against 150-190 us
    for :func:`basis_columns` and :func:`combine` per order (a team's estimators ask for 2-17).
    Element-wise products only: a matmul or einsum here gave results that differed in the
    last bit between runs (their kernels depend on the arrays' alignment)."""
    n = len(control_points)
    if n < 4:
        raise ValueError(f"a cubic B-spline needs >= 4 control points, got {n}")
    first = np.clip(np.floor(gamma), 0, n - 4).astype(np.intp)
    t = (gamma - first)[:, None]
    window = control_points[first[:, None] + _FOUR]  # (q, 4, d)
    p0, p1, p2, p3 = window[:, 0], window[:, 1], window[:, 2], window[:, 3]
    out = np.empty((order + 1, len(first), control_points.shape[1]))
    for k, (b0, b1, b2, b3) in enumerate(scalar_basis_rows(t, order)):
        out[k] = b0 * p0 + b1 * p1 + b2 * p2 + b3 * p3
    return out


def scalar_basis(t: float, order: int) -> np.ndarray:
    """Rows ``d^k/dt^k [B_i .. B_i+3]`` for ``k = 0..order`` at one local parameter (eq. 6)."""
    return np.array(scalar_basis_rows(t, order))


def scalar_basis_rows(t, order: int) -> list[list]:
    """:func:`scalar_basis` in plain floats: the per-call fast path of the controllers, which
    evaluate one gamma at a time (numpy's per-call cost exceeds the arithmetic here); ``t``
    may also be an array (:func:`evaluate_few`)."""
    u = 1.0 - t
    t2 = t * t
    rows = [
        [
            u * u * u / 6.0,
            0.5 * t2 * t - t2 + 2.0 / 3.0,
            (-3.0 * t2 * t + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
            t2 * t / 6.0,
        ]
    ]
    if order >= 1:
        rows.append([-0.5 * u * u, 1.5 * t2 - 2.0 * t, -1.5 * t2 + t + 0.5, 0.5 * t2])
    if order >= 2:
        rows.append([u, 3.0 * t - 2.0, 1.0 - 3.0 * t, t])
    if order >= 3:
        rows.append([-1.0, 3.0, -3.0, 1.0])
    return rows


class UniformCubicBSpline:
    """A uniform cubic B-spline curve in R^d defined by its control points (eq. 2, 6).

    ``control_points`` has shape ``(n + 1, d)``; the parameter domain is ``[0, n - 2]``.
    """

    def __init__(self, control_points) -> None:
        points = np.array(control_points, dtype=float)
        if points.ndim != 2 or points.shape[0] < 4:
            raise ValueError(
                f"control_points must have shape (n, d) with at least 4 points, got {points.shape}"
            )
        if not np.all(np.isfinite(points)):
            raise ValueError("control_points must be finite")
        self.control_points = points

    @property
    def n_control_points(self) -> int:
        return self.control_points.shape[0]

    @property
    def gamma_max(self) -> float:
        return float(n_segments(self.n_control_points))

    def evaluate_orders(self, gamma: float, order: int) -> np.ndarray:
        """``[C, C', ..., C^(order)]`` at one scalar gamma, shape ``(order + 1, d)``."""
        last = self.n_control_points - 4
        i = min(max(int(np.floor(gamma)), 0), last)
        return scalar_basis(float(gamma) - i, order) @ self.control_points[i : i + 4]

    def evaluate(self, gamma, der: int = 0) -> np.ndarray:
        """``C^(der)(gamma)``: shape ``(q, d)`` for an array, ``(d,)`` for a scalar."""
        scalar = np.ndim(gamma) == 0
        first, vt = basis_columns(gamma, self.n_control_points, der)
        out = combine(first, vt, self.control_points)
        return out[0] if scalar else out
