"""Closed-form constrained fit against SLSQP (the paper's solver) and a dense least squares."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from encircle.geometry.bspline import basis_matrix, regularisation_matrix
from encircle.planning.fitting import (
    chord_length,
    chord_parameters,
    fit_bspline,
    number_of_control_points,
    objective,
)
from encircle.planning.reference_solver import fit_bspline_slsqp


def _problem(seed, n_control, k):
    rng = np.random.default_rng(seed)
    s = np.sort(rng.uniform(0, 1, k))
    s[0] = 0.0
    length = 4.0 * (n_control - 3)
    pts = np.column_stack((length * s, 5 * np.sin(3 * s + rng.uniform(0, 6))))
    pts += rng.normal(scale=0.2, size=pts.shape)
    gamma = chord_parameters(pts, n_control)
    fixed = np.array([[-4.0, 0.0], [0.0, 0.0], [4.0, 0.0]]) + rng.normal(scale=0.5, size=(3, 2))
    return pts, gamma, fixed


@given(
    seed=st.integers(0, 2**31 - 1),
    n_control=st.integers(4, 18),
    k=st.integers(10, 150),
    lam=st.sampled_from([0.0, 0.05, 0.5]),
    beta=st.sampled_from([0.01, 0.1]),
    constrained=st.booleans(),
)
@settings(max_examples=60, deadline=None)
def test_closed_form_equals_slsqp(seed, n_control, k, lam, beta, constrained):
    pts, gamma, fixed = _problem(seed, n_control, k)
    fixed = fixed if constrained else None
    ours = fit_bspline(pts, n_control, lam, beta, fixed=fixed, gamma=gamma)
    ref_p, ref_cost, res = fit_bspline_slsqp(pts, gamma, n_control, lam, beta, fixed)
    assert res.success, res.message
    ref_cost = objective(ref_p, gamma, pts, lam, beta)
    assert ours.cost <= ref_cost * (1 + 1e-6) + 1e-9  # never worse than the reference
    cost_tol = 1e-6 * max(1.0, ref_cost)
    assert abs(ours.cost - ref_cost) <= cost_tol
    # equal costs pin the control points down as far as the problem's curvature allows: for a
    # quadratic, |dP|^2 <= 2 dcost / lambda_min of its Hessian over the free points (SLSQP
    # stops within its own tolerance on the shallow valleys of lambda = 0)
    b = basis_matrix(gamma, n_control).toarray()
    hessian = 2 * (
        b.T @ b
        + lam * regularisation_matrix(n_control, 1).toarray()
        + beta * regularisation_matrix(n_control, 2).toarray()
    )
    free = slice(3, None) if constrained else slice(None)
    lam_min = float(np.linalg.eigvalsh(hessian[free, free])[0])
    tol = max(1e-4, float(np.sqrt(2.0 * cost_tol / max(lam_min, 1e-12))))
    np.testing.assert_allclose(ours.control_points, ref_p, atol=tol)
    if constrained:
        np.testing.assert_array_equal(ours.control_points[:3], fixed)


def test_unconstrained_fit_equals_dense_normal_equations():
    pts, gamma, _ = _problem(5, 12, 300)
    lam, beta = 0.05, 0.01
    b = basis_matrix(gamma, 12).toarray()
    a = (
        b.T @ b
        + lam * regularisation_matrix(12, 1).toarray()
        + beta * (regularisation_matrix(12, 2).toarray())
    )
    dense = np.linalg.solve(a, b.T @ pts)
    np.testing.assert_allclose(
        fit_bspline(pts, 12, lam, beta, gamma=gamma).control_points, dense, atol=1e-9
    )


def test_chord_parameters_and_number_of_control_points():
    pts = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]])  # steps 5 and 6
    assert chord_length(pts) == 11.0
    np.testing.assert_allclose(chord_parameters(pts, 7), [0.0, 4 * 5 / 11, 4.0])
    assert number_of_control_points(11.0, 4.0) == 4  # max(round(2.75), 4)
    assert number_of_control_points(100.0, 4.0) == 25
    assert number_of_control_points(100.0, 0.25) == 400  # the literal reading of Table A1
