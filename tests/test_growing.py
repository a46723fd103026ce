"""Algorithm 4: a spline grown 100 times stays C2 at every junction and keeps its gamma."""

import numpy as np
import pytest

from encircle.geometry.bspline import BASIS_MATRIX
from encircle.planning.fitting import chord_parameters, fit_bspline, number_of_control_points
from encircle.planning.growing import GrowingSpline


def _one_sided(points, k, side, der):
    """Value or derivative at knot k from the segment on its left (t = 1) or right (t = 0)."""
    i, t = (k - 1, 1.0) if side == "left" else (k, 0.0)
    mono = [
        np.array([t**3, t**2, t, 1.0]),
        np.array([3 * t**2, 2 * t, 1.0, 0.0]),
        np.array([6 * t, 2.0, 0.0, 0.0]),
    ][der]
    return (mono @ BASIS_MATRIX) @ points[i : i + 4]


def test_hundred_growth_steps_are_c2_at_every_junction_and_keep_the_old_curve():
    rng = np.random.default_rng(42)
    start = np.array([[-4.0, 0.0], [0.0, 0.0], [4.0, 0.0], [8.0, 0.0]])
    spline = GrowingSpline(start)
    gamma_drone = 0.0
    heading = 0.0
    junctions = []
    for _ in range(100):
        gamma_s, held = spline.replanning_start(gamma_drone)
        path = spline.path()
        before = path.position(np.linspace(spline.gamma_min, gamma_s, 50))
        p_s = path.position(float(gamma_s))
        heading += rng.normal(scale=0.3)
        n = rng.integers(10, 80)
        s = np.cumsum(rng.uniform(0.2, 0.8, n))
        bend = np.cumsum(rng.normal(scale=0.05, size=n))
        pts = p_s + np.column_stack((s * np.cos(heading + bend), s * np.sin(heading + bend)))
        pts = np.vstack((p_s, pts + rng.normal(scale=0.1, size=pts.shape)))
        n_control = number_of_control_points(float(np.sum(np.hypot(*np.diff(pts, axis=0).T))), 4.0)
        fit = fit_bspline(pts, n_control, fixed=held, gamma=chord_parameters(pts, n_control))
        spline.extend(gamma_s, fit.control_points)
        junctions.append(gamma_s)
        after = spline.path().position(np.linspace(spline.gamma_min, gamma_s, 50))
        np.testing.assert_allclose(after, before, atol=1e-12)  # the old curve is kept (eq. 64)
        gamma_drone = gamma_s + rng.uniform(0.0, 2.5)
        if rng.uniform() < 0.3:  # sometimes every vehicle has moved on: drop what is passed
            slowest = gamma_drone - rng.uniform(0, 1)
            probe = min(slowest + 0.1, spline.gamma_max)
            value = spline.path().position(probe)
            spline.drop_passed(slowest)
            assert spline.gamma_min <= probe
            np.testing.assert_allclose(spline.path().position(probe), value, atol=1e-9)
    pts = spline.control_points
    off = spline.gamma_offset
    checked = 0
    for k in range(off + 1, off + len(pts) - 3):
        for der in range(3):
            left = _one_sided(pts, k - off, "left", der)
            right = _one_sided(pts, k - off, "right", der)
            assert np.max(np.abs(left - right)) <= 1e-9 * max(1.0, np.max(np.abs(left)))
        checked += 1
    assert checked > 10 and set(junctions) & set(range(off + 1, off + len(pts) - 3))


def test_dropping_bounds_memory_and_keeps_four_points():
    spline = GrowingSpline(np.column_stack((np.arange(30.0), np.zeros(30))))
    assert spline.drop_passed(20.3) == 19  # keeps one segment behind floor(20.3)
    assert spline.gamma_offset == 19
    assert spline.path().position(21.0) == pytest.approx((22.0, 0.0))
    spline.drop_passed(1e9)  # everyone far ahead: the last segment is always kept
    assert len(spline.control_points) == 4
    assert spline.gamma_max == 30 - 3


def test_extend_refuses_a_fit_that_does_not_start_with_the_held_points():
    spline = GrowingSpline(np.column_stack((np.arange(8.0), np.zeros(8))))
    gamma_s, held = spline.replanning_start(1.2)
    assert gamma_s == 2
    with pytest.raises(ValueError, match="held control points"):
        spline.extend(gamma_s, np.vstack((held + 1.0, [[9.0, 9.0]])))
