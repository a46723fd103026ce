"""Reference solver for tests and benchmarks only: eq. 59 under eq. 62 with SciPy's SLSQP,
the paper's own choice (sec. 7), with the analytic gradient."""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from encircle.geometry.bspline import basis_matrix, regularisation_matrix


def fit_bspline_slsqp(points, gamma, n_control, lam=0.05, beta=0.01, fixed=None, x0=None):
    fun, jac = _objective(points, gamma, n_control, lam, beta)
    constraints = []
    if fixed is not None:
        constraints.append(_held(fixed, n_control))
    if x0 is None:
        x0 = np.zeros(2 * n_control)
    res = minimize(
        fun,
        x0,
        jac=jac,
        constraints=constraints,
        method="SLSQP",
        options={"maxiter": 2000, "ftol": 1e-14},
    )
    return res.x.reshape(2, n_control).T, float(res.fun), res


def fit_bspline_slsqp_limited(
    points, gamma, n_control, lam, beta, max_curvature, fixed=None, per_segment=20, x0=None
):
    """Eq. 59 under eq. 62 and ``|kappa| <= max_curvature`` at ``per_segment`` samples per
    segment, the curvature as the path computes it (``BSplinePath.curvature``) and its
    Jacobian by SLSQP's finite differences: an independent check of
    :func:`encircle.planning.curvature.fit_bspline_limited` on small problems."""
    from encircle.geometry.paths import BSplinePath

    fun, jac = _objective(points, gamma, n_control, lam, beta)
    g = np.linspace(0.0, n_control - 3.0, per_segment * (n_control - 3) + 1)

    def room(x):  # >= 0 where the bound holds
        kappa = BSplinePath(x.reshape(2, n_control).T).curvature(g)
        return np.concatenate((max_curvature - kappa, max_curvature + kappa))

    constraints = [{"type": "ineq", "fun": room}]
    if fixed is not None:
        constraints.append(_held(fixed, n_control))
    res = minimize(
        fun,
        np.zeros(2 * n_control) if x0 is None else x0,
        jac=jac,
        constraints=constraints,
        method="SLSQP",
        options={"maxiter": 500, "ftol": 1e-12},
    )
    return res.x.reshape(2, n_control).T, float(res.fun), res


def _objective(points, gamma, n_control, lam, beta):
    """Eq. 59's cost of the stacked coordinates (x then y) and its analytic gradient."""
    pts = np.asarray(points, dtype=float)
    b = basis_matrix(gamma, n_control)
    q = (
        b.T @ b
        + lam * regularisation_matrix(n_control, 1)
        + beta * regularisation_matrix(n_control, 2)
    ).toarray()
    bx = b.T @ pts  # (n, 2)
    const = float(np.sum(pts**2))

    def fun(x):
        p = x.reshape(2, n_control).T
        return float(np.sum(p * (q @ p)) - 2 * np.sum(p * bx) + const)

    def jac(x):
        p = x.reshape(2, n_control).T
        return (2 * (q @ p) - 2 * bx).T.reshape(-1)

    return fun, jac


def _held(fixed, n_control) -> dict:
    """Eq. 62 as SLSQP's equality constraint: the first three control points held."""
    fixed = np.asarray(fixed, dtype=float).reshape(3, 2)
    sel = np.zeros((6, 2 * n_control))
    target = np.zeros(6)
    for k in range(2):
        for i in range(3):
            sel[3 * k + i, k * n_control + i] = 1.0
            target[3 * k + i] = fixed[i, k]
    return {"type": "eq", "fun": lambda x: sel @ x - target, "jac": lambda x: sel}
