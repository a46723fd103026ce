"""The fit of eqs. 57-59 and 62 with the curvature bounded (issue 16; the paper's sec. 9 lists
it as future work): ``min f(P)`` under ``|kappa(g_j)| <= kappa_max`` at sample points ``g_j``
(``per_segment`` in every segment, ends included, and a grid ``REFINE`` times finer on which
the bound is checked: a fit can hide a cusp between two samples).

The closed form (:func:`~encircle.planning.fitting.fit_bspline`) comes first; when it is
within the bound it is the answer, so a fit that needs no constraint costs the closed form and
the check (which the refusal rule it replaces made too). Otherwise sequential quadratic
programming from there:

* ``kappa = (C' x C'') / |C'|^3`` is linearised at the current points (its exact gradient in
  the control points, through the basis values of ``C'`` and ``C''``). Each step solves the
  convex QP ``min f(P + D)`` (``f`` is quadratic: the step's cost is exact) under the
  linearised bounds at the samples that have come within half the bound, and a box
  ``|D| <= r`` on every coordinate (a trust region: the linearisation holds near ``P``).
* The bounds are elastic (a slack per sample, priced ``penalty`` per 1/m in the objective),
  so every QP is feasible, also when the held points of eq. 62 leave no room.
* The speed ``|C'|`` is held above ``SPEED_FLOOR`` of the closed form's median (linearised
  the same way, also elastic): without it the fit met the bound at every sample and turned in
  a cusp between two, where ``|C'|`` -> 0 and the curvature is unbounded.
* The samples: those within half the bound on the QP's grid, and every local peak over the
  bound (or under the speed floor) on a grid ``REFINE`` times finer.
* A step is taken when it lowers the merit ``f + penalty (sum max(|kappa| - kappa_max, 0) +
  the speed shortfall)`` over the fine grid; then ``r`` grows, else it shrinks. It stops when
  every sample is within the bound (to ``TOLERANCE``) and a step gains less than 1e-5 of the
  closed form's cost.

The QPs go to Clarabel (interior point, sparse, from PyPI): chosen by measurement against
OSQP and SciPy's SLSQP on the whole nonlinear problem (BENCHMARKS.md); SLSQP stays the
reference in the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from encircle.geometry.bspline import basis_columns
from encircle.planning.fitting import FitResult, fit_bspline, normal_equations, objective

#: a bound is met when every sample's curvature is within this fraction of it; the QP aims
#: MARGIN inside it, as its linearisation is exact only at the solution
TOLERANCE = 5e-3
MARGIN = 1e-3
#: the check grid is this many times finer than the QP's samples
REFINE = 4
#: the speed |C'| is kept above this fraction of the closed form's median speed
SPEED_FLOOR = 0.4
#: each QP moves the control points within this many of a watched sample's segment only
WINDOW = 8


def _peaks(excess: np.ndarray) -> np.ndarray:
    """Indices where ``excess`` is positive and at least its neighbours (local peaks)."""
    left = np.concatenate(([-np.inf], excess[:-1]))
    right = np.concatenate((excess[1:], [-np.inf]))
    return np.flatnonzero((excess > 0) & (excess >= left) & (excess >= right))


@dataclass
class LimitedFit:
    fit: FitResult
    max_curvature: float  # the largest |kappa| at the samples [1/m]
    steps: int  # SQP steps taken (0: the closed form was within the bound)
    met: bool  # every sample within the bound (to TOLERANCE)


def check_gammas(n_control: int, per_segment: int) -> np.ndarray:
    """The samples: ``per_segment`` per segment, both ends included."""
    return np.linspace(0.0, n_control - 3.0, per_segment * (n_control - 3) + 1)


@dataclass
class _Bases:
    """Control indices and basis values of ``C'`` and ``C''`` at the samples."""

    idx1: np.ndarray  # (4, q)
    v1: np.ndarray
    idx2: np.ndarray
    v2: np.ndarray

    @classmethod
    def at(cls, g: np.ndarray, n_control: int) -> _Bases:
        f1, v1 = basis_columns(g, n_control, 1)
        f2, v2 = basis_columns(g, n_control, 2)
        four = np.arange(4)[:, None]
        return cls(f1[None, :] + four, v1, f2[None, :] + four, v2)


def curvature_and_gradient(control: np.ndarray, b: _Bases):
    """``kappa`` at the samples, its gradient in ``C'`` and ``C''`` ((q, 2) each), and the
    speed ``|C'|`` and unit tangent (its gradient in ``C'``)."""
    a = np.einsum("kq,kqd->qd", b.v1, control[b.idx1])
    c = np.einsum("kq,kqd->qd", b.v2, control[b.idx2])
    speed = np.maximum(np.hypot(*a.T), 1e-12)
    kappa = (a[:, 0] * c[:, 1] - a[:, 1] * c[:, 0]) / speed**3
    d_a = np.column_stack((c[:, 1], -c[:, 0])) / speed[:, None] ** 3
    d_a -= 3.0 * (kappa / speed**2)[:, None] * a
    d_c = np.column_stack((-a[:, 1], a[:, 0])) / speed[:, None] ** 3
    return kappa, d_a, d_c, speed, a / speed[:, None]


def _window(g: np.ndarray, n_control: int, held: int, window: int | None) -> np.ndarray:
    """The QP's variables (free x then free y, as indices into them): the free control points
    within ``window`` of the segments of the samples at ``g`` (all free ones for None)."""
    n_free = n_control - held
    if window is None:
        return np.arange(2 * n_free)
    seg = np.clip(np.floor(g).astype(int), 0, n_control - 4)
    change = np.zeros(n_control + 1, dtype=int)
    np.add.at(change, np.maximum(seg - window, 0), 1)
    np.add.at(change, np.minimum(seg + 4 + window, n_control), -1)
    near = np.cumsum(change[:-1])[held:] > 0
    cols = np.flatnonzero(near)
    return np.concatenate((cols, cols + n_free))


def _jacobian_entries(
    rows: np.ndarray, b: _Bases, d_a, d_c, held: int, n_free: int, column: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gradient of ``kappa`` at samples ``rows`` in the free control points (x then y),
    as (row, column, value) entries in the QP's variables: ``column`` maps a free
    coordinate to its variable (-1: not one; a duplicate entry is summed on assembly)."""
    r, c, v = [], [], []
    for idx, basis, grad in ((b.idx1, b.v1, d_a), (b.idx2, b.v2, d_c)):
        cols = idx[:, rows] - held  # (4, m)
        vals = basis[:, rows]
        keep = cols >= 0
        m = np.broadcast_to(np.arange(len(rows)), cols.shape)
        for k in range(2):
            mapped = column[cols[keep] + k * n_free]
            inside = mapped >= 0
            r.append(m[keep][inside])
            c.append(mapped[inside])
            v.append((vals * grad[rows, k][None, :])[keep][inside])
    return np.concatenate(r), np.concatenate(c), np.concatenate(v)


def _qp_matrices(
    h_entries: tuple[np.ndarray, np.ndarray, np.ndarray],
    kappa_entries: tuple[np.ndarray, np.ndarray, np.ndarray],
    speed_entries: tuple[np.ndarray, np.ndarray, np.ndarray],
    column: np.ndarray,
    n_var: int,
    m: int,
    scale: float,
) -> tuple[sp.csc_matrix, sp.csc_matrix]:
    """The QP's cost and constraint matrices over the variables ``(D, s, u)`` (``n_var``
    coordinates, ``m`` slacks each), built from their entries in one conversion each (the
    block stacking of sparse matrices was half of a constrained offset build). Rows of the
    constraints: ``+J D - s``, ``-J D - s``, ``-scale J' D - u``, ``-s, -u``, ``+D``,
    ``-D``; ``h_entries``: the cost's, in the free coordinates."""
    hr, hc, hv = h_entries
    keep = (column[hr] >= 0) & (column[hc] >= 0)
    size = n_var + 2 * m
    quad = sp.csc_matrix((hv[keep], (column[hr[keep]], column[hc[keep]])), shape=(size, size))
    kr, kc, kv = kappa_entries
    sr, sc, sv = speed_entries
    i_m, i_x = np.arange(m), np.arange(n_var)
    slack_s, slack_u = n_var + i_m, n_var + m + i_m
    r = [kr, i_m, m + kr, m + i_m, 2 * m + sr, 2 * m + i_m]
    c = [kc, slack_s, kc, slack_s, sc, slack_u]
    v = [kv, -np.ones(m), -kv, -np.ones(m), -scale * sv, -np.ones(m)]
    r += [3 * m + np.arange(2 * m), 5 * m + i_x, 5 * m + n_var + i_x]
    c += [n_var + np.arange(2 * m), i_x, i_x]
    v += [-np.ones(2 * m), np.ones(n_var), -np.ones(n_var)]
    shape = (5 * m + 2 * n_var, size)
    cons = sp.csc_matrix((np.concatenate(v), (np.concatenate(r), np.concatenate(c))), shape)
    return quad, cons


def fit_bspline_limited(
    points: np.ndarray,
    n_control: int,
    lam: float,
    beta: float,
    max_curvature: float,
    fixed=None,
    gamma: np.ndarray | None = None,
    per_segment: int = 20,
    max_steps: int = 60,
    radius_m: float = 1.0,
    penalty: float = 1e4,
    window: int | None = WINDOW,
) -> LimitedFit:
    """Eq. 59 under eq. 62 (``fixed``: the first three control points held) with ``|kappa|
    <= max_curvature`` at :func:`check_gammas`; see the module's docstring. ``met`` is False
    when ``max_steps`` did not bring every sample within the bound: the best found is
    returned, and the caller decides (the planner then refuses the plan, as before).
    ``window``: each QP moves only the control points within this many of a watched sample's
    segment (None: all of them)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    closed = fit_bspline(pts, n_control, lam, beta, fixed=fixed, gamma=gamma)
    # the bound is checked on a grid REFINE times finer than the samples the QP starts
    # from: between two samples a fit can form a cusp (its speed near 0, kappa unbounded),
    # and a sample of the fine grid over the bound joins the QP's rows
    g = check_gammas(n_control, per_segment * REFINE)
    coarse = np.zeros(len(g), dtype=bool)
    coarse[::REFINE] = True
    bases = _Bases.at(g, n_control)
    control = closed.control_points
    kappa, d_a, d_c, speed, tangent = curvature_and_gradient(control, bases)
    limit = max_curvature * (1 + TOLERANCE)
    if not np.all(np.isfinite(kappa)):
        return LimitedFit(closed, math.inf, 0, False)
    if np.abs(kappa).max() <= limit:
        return LimitedFit(closed, float(np.abs(kappa).max()), 0, True)
    held = 0 if fixed is None else 3
    n_free = n_control - held
    ab = normal_equations(pts, n_control, lam, beta, closed.gamma)[0]
    offsets = [0, *range(1, 4), *range(-1, -4, -1)]
    diagonals = [ab[3]] + [ab[3 - d, d:] for d in range(1, 4)] * 2
    a = sp.diags(diagonals, offsets, shape=(n_control, n_control), format="csc")
    h_free = sp.block_diag((a[held:, held:], a[held:, held:]), format="csc")
    h_coo = h_free.tocoo()
    h_entries = (h_coo.row, h_coo.col, h_coo.data)
    pinned = control[:held]

    def unpack(x):
        return np.vstack((pinned, np.column_stack((x[:n_free], x[n_free:]))))

    x_closed = np.concatenate((control[held:, 0], control[held:, 1]))
    anchor = h_free @ x_closed  # f(x) = 1/2 x'Hx - anchor'x + const (half eq. 59's cost)

    # a floor on the speed |C'|: without it the fit meets the bound at every sample and
    # turns in a cusp between two (|C'| -> 0, kappa unbounded; found on a vessel's offset
    # path, 3.5e7 x its limit between samples 1/48 of a segment apart)
    floor = SPEED_FLOOR * float(np.median(speed))

    def merit(x, kappa, speed):
        over = np.maximum(np.abs(kappa) - max_curvature, 0.0).sum()
        slow = np.maximum(floor - speed, 0.0).sum() * max_curvature / max(floor, 1e-12)
        return 0.5 * x @ (h_free @ x) - anchor @ x + penalty * (over + slow)

    x = x_closed
    current = merit(x, kappa, speed)
    watched = np.zeros(len(g), dtype=bool)
    radius = radius_m
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    steps = 0
    for _ in range(max_steps):
        watched |= coarse & (np.abs(kappa) > 0.5 * max_curvature)
        watched[_peaks(np.abs(kappa) - max_curvature)] = True
        watched[_peaks(floor - speed)] = True
        rows = np.flatnonzero(watched)
        m = len(rows)
        var = _window(g[rows], n_control, held, window)
        n_var = len(var)
        column = np.full(2 * n_free, -1)
        column[var] = np.arange(n_var)
        # variables (D, s, u): min 1/2 D'HD + (Hx - anchor)'D + penalty sum (s + u), subject
        # to +-(kappa + J D) - s <= kappa_max (a hair inside), floor - (|C'| + J' D) - u <= 0
        # (u priced per 1/m of curvature as a fraction of the floor), -s, -u <= 0, +-D <= r
        scale = max_curvature / max(floor, 1e-12)
        quad, cons = _qp_matrices(
            h_entries,
            _jacobian_entries(rows, bases, d_a, d_c, held, n_free, column),
            _jacobian_entries(rows, bases, tangent, np.zeros_like(tangent), held, n_free, column),
            column,
            n_var,
            m,
            scale,
        )
        lin = np.concatenate(((h_free @ x - anchor)[var], np.full(2 * m, penalty)))
        inside = max_curvature * (1 - MARGIN)
        rhs = np.concatenate(
            (
                inside - kappa[rows],
                inside + kappa[rows],
                scale * (speed[rows] - floor),
                np.zeros(2 * m),
                np.full(2 * n_var, radius),
            )
        )
        cones = [clarabel.NonnegativeConeT(len(rhs))]
        solution = clarabel.DefaultSolver(quad, lin, cons, rhs, cones, settings).solve()
        step = np.zeros(2 * n_free)
        step[var] = np.asarray(solution.x)[:n_var]
        if not np.all(np.isfinite(step)):
            break
        trial = x + step
        measured = curvature_and_gradient(unpack(trial), bases)
        trial_merit = merit(trial, measured[0], measured[3])
        if np.all(np.isfinite(measured[0])) and trial_merit < current:
            gain = current - trial_merit
            x, current = trial, trial_merit
            kappa, d_a, d_c, speed, tangent = measured
            radius = min(2.0 * radius, 8.0 * radius_m)
            steps += 1
            # gain is half of eq. 59's cost: stop on a step that gains under 1e-5 of it
            met = np.abs(kappa).max() <= limit and speed.min() >= floor * (1 - TOLERANCE)
            if met and 2.0 * gain <= 1e-5 * max(closed.cost, 1e-12):
                break
        else:
            radius *= 0.5
            if radius < 1e-4 * radius_m:
                break
    control = unpack(x)
    worst = float(np.abs(kappa).max())
    first, vt = basis_columns(closed.gamma, n_control)
    fitted = np.einsum("kq,kqd->qd", vt, control[first[None, :] + np.arange(4)[:, None]])
    rms = math.sqrt(float(np.mean(np.sum((fitted - pts) ** 2, axis=1)))) if len(pts) else 0.0
    cost = objective(control, closed.gamma, pts, lam, beta)
    return LimitedFit(FitResult(control, closed.gamma, rms, cost), worst, steps, worst <= limit)
