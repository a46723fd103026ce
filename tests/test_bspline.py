"""B-spline basis, evaluation and regularisation matrices against independent references."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.interpolate import BSpline

from encircle.geometry.bspline import (
    UniformCubicBSpline,
    basis_matrix,
    evaluate_few,
    regularisation_matrix,
    stacked_basis_matrix,
)


def scipy_spline(points: np.ndarray) -> BSpline:
    n = points.shape[0]
    knots = np.arange(-3, n + 1, dtype=float)  # n + 4 uniform knots: base interval [0, n - 3]
    return BSpline(knots, points, 3, extrapolate=False)


@given(
    n=st.integers(min_value=4, max_value=40),
    seed=st.integers(min_value=0, max_value=2**31 - 1),
)
@settings(max_examples=60, deadline=None)
def test_values_and_derivatives_equal_scipy(n, seed):
    rng = np.random.default_rng(seed)
    points = rng.normal(scale=1.0, size=(n, 2))
    ours = UniformCubicBSpline(points)
    ref = scipy_spline(points)
    gamma = np.concatenate((rng.uniform(0, ours.gamma_max, 200), np.arange(n - 2.0)))
    for der in range(3):
        expected = ref(gamma, nu=der) if der else ref(gamma)
        np.testing.assert_allclose(ours.evaluate(gamma, der), expected, rtol=0, atol=1e-12)


@given(
    n=st.integers(min_value=4, max_value=40),
    q=st.integers(min_value=2, max_value=40),
    seed=st.integers(min_value=0, max_value=2**31 - 1),
)
@settings(max_examples=40, deadline=None)
def test_the_small_batch_path_equals_scipy(n, q, seed):
    """The path's few-gamma evaluation (every order at once, monomial form) against SciPy,
    the domain's ends included; and a BSplinePath takes it for a few gammas."""
    from encircle.geometry.paths import BSplinePath

    rng = np.random.default_rng(seed)
    points = rng.normal(scale=10.0, size=(n, 2))
    ref = scipy_spline(points)
    gamma = np.concatenate((rng.uniform(0, n - 3.0, q - 1), [n - 3.0]))
    ours = evaluate_few(points, gamma, 3)
    end = np.minimum(gamma, n - 3.0 - 1e-12)  # SciPy's interval is half-open
    for der in range(4):
        np.testing.assert_allclose(ours[der], ref(end, nu=der), rtol=0, atol=1e-9)
    path = BSplinePath(points, gamma_offset=5)
    for der, values in enumerate(path.derivatives(gamma + 5.0, 3)):
        np.testing.assert_allclose(values, ours[der], rtol=0, atol=1e-12)  # (gamma + 5) - 5


def test_domain_end_is_included():
    points = np.arange(12.0).reshape(6, 2)
    spline = UniformCubicBSpline(points)
    assert spline.gamma_max == 3.0
    end = spline.evaluate(3.0)
    np.testing.assert_allclose(end, scipy_spline(points)(2.999999999999), atol=1e-9)


def test_basis_matrix_and_stacked_form_of_eq7():
    rng = np.random.default_rng(1)
    points = rng.normal(size=(9, 2))
    gamma = rng.uniform(0, 6, 50)
    b = basis_matrix(gamma, 9)
    assert b.shape == (50, 9)
    assert (b.getnnz(axis=1) <= 4).all()
    np.testing.assert_allclose(b.sum(axis=1).A1, 1.0, atol=1e-14)  # partition of unity
    np.testing.assert_allclose(b @ points, UniformCubicBSpline(points).evaluate(gamma), atol=1e-12)
    big = stacked_basis_matrix(gamma, 9)
    stacked = big @ np.concatenate((points[:, 0], points[:, 1]))
    np.testing.assert_allclose(stacked[:50], points[:, 0] @ b.T.toarray(), atol=1e-12)
    np.testing.assert_allclose(stacked[50:], b @ points[:, 1], atol=1e-12)


@pytest.mark.parametrize("der", [1, 2])
@pytest.mark.parametrize("n", [4, 5, 11])
def test_regularisation_matrices_equal_quadrature(der, n):
    rng = np.random.default_rng(10 * n + der)
    points = rng.normal(scale=5.0, size=(n, 2))
    spline = UniformCubicBSpline(points)
    r = regularisation_matrix(n, der)
    exact = sum(points[:, k] @ (r @ points[:, k]) for k in range(2))

    def integrand(g):
        d = spline.evaluate(g, der)
        return float(d @ d)

    numeric = sum(quad(integrand, i, i + 1, epsabs=1e-13, epsrel=1e-13)[0] for i in range(n - 3))
    assert abs(exact - numeric) <= 1e-9 * max(1.0, abs(numeric))
    dense = r.toarray()
    np.testing.assert_allclose(dense, dense.T, atol=0)
    assert np.all(np.linalg.eigvalsh(dense) > -1e-12)  # a sum of squares: PSD
    rows, cols = np.nonzero(dense)
    assert np.max(np.abs(rows - cols)) <= 3  # banded, half-bandwidth 3


def test_rejects_too_few_or_non_finite_points():
    with pytest.raises(ValueError, match="at least 4"):
        UniformCubicBSpline(np.zeros((3, 2)))
    bad = np.zeros((5, 2))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        UniformCubicBSpline(bad)


def test_scalar_fast_path_equals_the_vector_path():
    rng = np.random.default_rng(4)
    spline = UniformCubicBSpline(rng.normal(size=(12, 2)))
    for g in np.concatenate((rng.uniform(-1, 10, 50), [0.0, 9.0, 3.0])):
        rows = spline.evaluate_orders(g, 3)
        for der in range(4):
            np.testing.assert_allclose(
                rows[der], spline.evaluate(np.array([g]), der)[0], atol=1e-12
            )
