"""Every path's derivatives against finite differences; formation geometry; speed profile."""

import math

import numpy as np
import pytest

from encircle.geometry.formation import FormationPath, SpeedProfile
from encircle.geometry.paths import (
    Arc,
    BSplinePath,
    Circle,
    Elevated,
    Lemniscate,
    Line,
    PathSequence,
    lawn_mower,
)


def _spline():
    t = np.linspace(0, 2 * math.pi, 12)
    return BSplinePath(np.column_stack((30 * np.cos(t) + t, 20 * np.sin(t))))


PATHS = {
    "line": lambda: Line((1.0, -2.0), (40.0, 15.0)),
    "arc_ccw": lambda: Arc((3.0, 4.0), 12.0, 0.3, 2.0),
    "arc_cw_multi_turn": lambda: Arc((0.0, 0.0), 7.0, 1.0, -9.0),
    "circle": lambda: Circle((5.0, 5.0), 20.0),
    "lemniscate": lambda: Lemniscate((2.0, 1.0), 25.0, rotation=0.4),
    "lawn_mower": lambda: lawn_mower(),
    "bspline": _spline,
    "sequence": lambda: PathSequence(
        [Line((0, 0), (10, 0)), Arc.from_start((10, 0), 0, 5, math.pi)]
    ),
    "elevated": lambda: Elevated(Lemniscate((0, 0), 15.0), 30.0),
}


def _interior_gammas(path, n=40):
    rng = np.random.default_rng(0)
    g = rng.uniform(path.gamma_min, path.gamma_max, n)
    if isinstance(path, PathSequence):  # stay away from section joints (C1 only there)
        frac = g - np.floor(g)
        g = np.floor(g) + np.clip(frac, 0.05, 0.95)
    return g


@pytest.mark.parametrize("name", sorted(PATHS))
def test_derivatives_match_finite_differences(name):
    path = PATHS[name]()
    g = _interior_gammas(path)
    h = 1e-5
    for order in (1, 2, 3):
        lower = path.derivatives(g - h, order - 1)[order - 1]
        upper = path.derivatives(g + h, order - 1)[order - 1]
        fd = (upper - lower) / (2 * h)
        exact = path.derivatives(g, order)[order]
        scale = max(1.0, float(np.max(np.abs(exact))))
        np.testing.assert_allclose(exact, fd, atol=2e-5 * scale, err_msg=f"order {order}")


def test_scalar_and_array_calls_agree():
    path = lawn_mower()
    p = path.position(2.5)
    assert p.shape == (2,)
    np.testing.assert_allclose(p, path.position(np.array([2.5]))[0])


def test_lawn_mower_geometry_follows_the_lab():
    path = lawn_mower(start=(0, 0), heading=0.0, leg_length_m=60.0, spacing_m=26.5, n_legs=4)
    assert path.gamma_max == 7.0  # 4 legs + 3 half circles
    assert path.length() == pytest.approx(4 * 60 + 3 * math.pi * 13.25, rel=1e-6)
    np.testing.assert_allclose(path.position(1.0), (60, 0), atol=1e-12)
    np.testing.assert_allclose(path.position(2.0), (60, 26.5), atol=1e-12)
    np.testing.assert_allclose(path.position(7.0), (0, 3 * 26.5), atol=1e-9)  # 4th leg: west
    # C1 at every joint: the tangent direction is continuous
    for k in range(1, 7):
        a = path.first_derivative(k - 1e-9)
        b = path.first_derivative(k + 1e-9)
        assert np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b) == pytest.approx(1.0)


def test_curvature_and_tangent_angle_of_a_circle():
    circle = Circle((0, 0), 10.0)
    g = np.linspace(0, 1, 9)
    np.testing.assert_allclose(circle.curvature(g), 0.1)
    np.testing.assert_allclose(
        np.unwrap(circle.tangent_angle(g)), math.pi / 2 + 2 * math.pi * g, atol=1e-12
    )
    assert Circle((0, 0), 10.0, clockwise=True).curvature(0.3) == pytest.approx(-0.1)


@pytest.mark.parametrize("name", ["line", "arc_ccw", "lemniscate", "bspline", "lawn_mower"])
@pytest.mark.parametrize("mu", [(0.0, 5.0, 0.0), (-5.0, -5.0, 0.0), (3.0, 2.0, 0.0)])
def test_formation_path_distance_side_and_derivatives(name, mu):
    ref = PATHS[name]()
    path = FormationPath(ref, mu)
    g = _interior_gammas(ref)
    p = path.position(g)
    c, d1 = ref.derivatives(g, 1)
    t = d1 / np.linalg.norm(d1, axis=1, keepdims=True)
    rel = p - c
    np.testing.assert_allclose(np.linalg.norm(rel, axis=1), math.hypot(mu[0], mu[1]), atol=1e-9)
    along = np.sum(rel * t, axis=1)
    left = t[:, 0] * rel[:, 1] - t[:, 1] * rel[:, 0]  # > 0 when rel is left of the tangent
    np.testing.assert_allclose(along, mu[0], atol=1e-9)
    np.testing.assert_allclose(left, mu[1], atol=1e-9)
    h = 1e-5
    for order in (1, 2):
        fd = (
            path.derivatives(g + h, order - 1)[order - 1]
            - path.derivatives(g - h, order - 1)[order - 1]
        ) / (2 * h)
        exact = path.derivatives(g, order)[order]
        scale = max(1.0, float(np.max(np.abs(exact))))
        np.testing.assert_allclose(exact, fd, atol=2e-5 * scale)


def test_positive_mu_y_is_left_of_travel_on_a_straight_east_line():
    path = FormationPath(Line((0, 0), (100, 0)), (0.0, 5.0, 0.0))
    assert path.position(0.5)[1] == pytest.approx(5.0)  # travelling east, left is north


def test_three_d_formation_adds_height():
    path = FormationPath(Line((0, 0), (100, 0)), (-5.0, 0.0, 30.0), three_d=True)
    np.testing.assert_allclose(path.position(0.5), (45.0, 0.0, 30.0))


def test_speed_profile_matches_eq70_and_its_derivative():
    ref = PATHS["lemniscate"]()
    profile = SpeedProfile(ref, 0.5)
    g = np.linspace(0.01, 0.99, 50)
    v, dv = profile(g)
    np.testing.assert_allclose(v * np.linalg.norm(ref.first_derivative(g), axis=1), 0.5)
    h = 1e-6
    fd = (profile(g + h)[0] - profile(g - h)[0]) / (2 * h)
    np.testing.assert_allclose(dv, fd, rtol=1e-5, atol=1e-9)


def test_invalid_paths_are_refused():
    with pytest.raises(ValueError, match="distinct"):
        Line((1, 1), (1, 1))
    with pytest.raises(ValueError, match="radius"):
        Arc((0, 0), -1.0, 0, 1)
    with pytest.raises(ValueError, match="legs"):
        lawn_mower(leg_length_m=[10, 20], n_legs=3)
    with pytest.raises(ValueError, match="mu"):
        FormationPath(Line((0, 0), (1, 0)), (np.nan, 0, 0))


@pytest.mark.parametrize("name", ["bspline", "lawn_mower", "lemniscate"])
def test_formation_scalar_fast_path_equals_the_vector_path(name):
    path = FormationPath(PATHS[name](), (-5.0, 5.0, 0.0))
    g = _interior_gammas(path.reference, 15)
    vec = path.derivatives(g, 2)
    for k, gk in enumerate(g):
        one = path.derivatives(float(gk), 2)
        for order in range(3):
            np.testing.assert_allclose(one[order], vec[order][k], atol=1e-9)
