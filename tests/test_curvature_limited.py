"""The curvature-limited fit (issue 16): eq. 59 under eq. 62 with |kappa| bounded, against
SciPy's SLSQP on the nonlinear problem, a circle widened to the limit, and the planner and the
vessels' offset paths that use it."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from encircle.geometry.paths import BSplinePath
from encircle.planning.curvature import check_gammas, fit_bspline_limited
from encircle.planning.fitting import (
    chord_length,
    chord_parameters,
    fit_bspline,
    number_of_control_points,
)
from encircle.planning.reference_solver import fit_bspline_slsqp_limited


def _vee(angle_deg: float, leg_m: float, n_leg: int, noise: float, seed: int) -> np.ndarray:
    """Two straight legs meeting at a corner that turns by ``angle_deg``."""
    rng = np.random.default_rng(seed)
    a = math.radians(angle_deg)
    s = np.linspace(0.0, leg_m, n_leg)
    first = np.column_stack((s - leg_m, np.zeros_like(s)))
    second = np.column_stack((s * math.cos(a), s * math.sin(a)))[1:]
    return np.vstack((first, second)) + rng.normal(0.0, noise, (2 * n_leg - 1, 2))


def _max_curvature(control, n_control: int, per_segment: int = 20) -> float:
    return float(np.abs(BSplinePath(control).curvature(check_gammas(n_control, per_segment))).max())


@pytest.mark.parametrize(
    "angle_deg, limit, held", [(120.0, 0.5, False), (90.0, 0.3, False), (150.0, 1.0, True)]
)
def test_the_limited_fit_is_slsqps_optimum(angle_deg, limit, held):
    """Measured: costs 0.10-0.20 % above SLSQP's (the QP keeps 0.1 % inside the bound),
    control points within 3.1 mm, the curvature at most the bound at every sample."""
    pts = _vee(angle_deg, 12.0, 30, 0.05, seed=1)
    n = number_of_control_points(chord_length(pts), 2.0)
    gamma = chord_parameters(pts, n)
    closed = fit_bspline(pts, n, 0.05, 0.01, gamma=gamma)
    fixed = closed.control_points[:3] if held else None
    if held:
        closed = fit_bspline(pts, n, 0.05, 0.01, fixed=fixed, gamma=gamma)
    assert _max_curvature(closed.control_points, n) > 1.5 * limit  # the bound is active
    ours = fit_bspline_limited(pts, n, 0.05, 0.01, limit, fixed=fixed, gamma=gamma)
    start = np.concatenate((closed.control_points[:, 0], closed.control_points[:, 1]))
    ref, ref_cost, _ = fit_bspline_slsqp_limited(
        pts, gamma, n, 0.05, 0.01, limit, fixed=fixed, x0=start
    )
    assert ours.met and ours.steps > 0
    assert _max_curvature(ours.fit.control_points, n) <= limit * 1.001
    assert _max_curvature(ref, n) <= limit * 1.001
    assert ref_cost <= ours.fit.cost <= ref_cost * 1.004
    assert np.abs(ours.fit.control_points - ref).max() < 0.01
    if held:
        assert np.array_equal(ours.fit.control_points[:3], fixed)


def test_a_fit_within_the_bound_is_the_closed_form():
    pts = _vee(30.0, 20.0, 40, 0.05, seed=2)
    n = number_of_control_points(chord_length(pts), 4.0)
    gamma = chord_parameters(pts, n)
    closed = fit_bspline(pts, n, 0.05, 0.01, gamma=gamma)
    ours = fit_bspline_limited(pts, n, 0.05, 0.01, 1.0, gamma=gamma)
    assert ours.steps == 0 and ours.met
    assert np.array_equal(ours.fit.control_points, closed.control_points)


@pytest.mark.parametrize("radius_m, limit_m", [(3.0, 5.0), (3.0, 8.0), (6.0, 10.0)])
def test_a_circle_tighter_than_the_limit_is_widened_to_it(radius_m, limit_m):
    """Three quarters of a circle of radius 3 or 6 m, a control point per 2 m, limits 5 to
    10 m: the fit's tightest bend is the limit, and over the middle third of the arc it sits
    on it (measured: within 0.13-0.3 % of 1 / limit), a wider arc than the points'."""
    a = np.linspace(0.0, 1.5 * math.pi, 120)
    pts = radius_m * np.column_stack((np.cos(a), np.sin(a)))
    n = number_of_control_points(chord_length(pts), 2.0)
    gamma = chord_parameters(pts, n)
    ours = fit_bspline_limited(pts, n, 0.05, 0.01, 1.0 / limit_m, gamma=gamma)
    assert ours.met
    path = BSplinePath(ours.fit.control_points)
    g = check_gammas(n, 20)
    kappa = np.abs(path.curvature(g))
    assert kappa.max() <= 1.001 / limit_m
    middle = (g > (n - 3) / 3) & (g < 2 * (n - 3) / 3)
    assert np.all(np.abs(kappa[middle] * limit_m - 1.0) < 0.006)


def _corner_chain(angle_deg: float, seed: int) -> np.ndarray:
    a = math.radians(angle_deg)
    s = np.arange(0.0, 30.0, 0.3)
    second = np.column_stack((s * math.cos(a), s * math.sin(a)))[1:]
    chain = np.vstack((np.column_stack((s - 30.0, np.zeros_like(s))), second))
    return chain + np.random.default_rng(seed).normal(0.0, 0.05, chain.shape)


@pytest.mark.parametrize("angle_deg", [120.0, 150.0, 160.0])
def test_the_planner_bounds_a_creased_plan_instead_of_refusing_it(angle_deg):
    """A corner turning by 120-160 deg, the spill inside it: the paper's rule refuses the
    plan (measured 1.37-8.24 1/m > 1); constrained, the plan is taken and bends at most 1/m
    at the checked points (1.001 on a 2000-point grid between them)."""
    from encircle.geometry.paths import Line
    from encircle.planning.planner import BoundaryPlanner, PlannerConfig

    chain = _corner_chain(angle_deg, seed=0)
    current = Line((-32.0, 0.0), (-22.0, 0.0))
    refused = BoundaryPlanner(PlannerConfig(curvature_limit="refuse"))
    res = refused.update_from_points(chain, current, 0.0, inside_point=(-10.0, -5.0))
    assert not res.updated and res.reason.startswith("kink")
    planner = BoundaryPlanner(PlannerConfig(curvature_limit="constrain"))
    res = planner.update_from_points(chain, current, 0.0, inside_point=(-10.0, -5.0))
    assert res.updated and planner.constrained_fits == 1
    g = np.linspace(res.path.gamma_min, res.path.gamma_max, 2000)
    assert np.abs(res.path.curvature(g)).max() <= 1.005
    # the plan still follows the points away from the corner (within 0.25 m)
    line = shapely.LineString(res.path.position(g))
    far = chain[np.hypot(*chain.T) > 8.0]
    assert np.median(shapely.distance(shapely.points(far), line)) < 0.25


@pytest.mark.parametrize("turning_radius_m, limit_m", [(None, 4.0), (9.0, 9.0)])
def test_an_offset_path_bends_no_tighter_than_the_vessels_limit(turning_radius_m, limit_m):
    """A vessel 5 m outside a reference that turns round a 2 m radius: its offset path is
    bounded by the formation's 4 m, or by the vessel's own 9 m turning radius, and keeps
    closer to the exact offset than raising the smoothing does (measured: farthest 1.04 /
    3.09 m against 1.77 / 4.50 m; smoothed, the 9 m limit is missed: 1.89 x 1/9)."""
    from encircle.planning.offset import FormationConfig, OffsetPathBuilder, offset_points
    from encircle.vehicles.asv import ASVLimits

    a = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 40)
    pts = np.vstack(
        (
            np.column_stack((np.linspace(-30.0, 0.0, 60, endpoint=False), np.full(60, -2.0))),
            2.0 * np.column_stack((np.cos(a), np.sin(a))),
            np.column_stack((np.linspace(0.0, -30.0, 60)[1:], np.full(59, 2.0))),
        )
    )
    n = number_of_control_points(chord_length(pts), 4.0)
    reference = BSplinePath(fit_bspline(pts, n, 0.05, 0.01).control_points)
    limits = ASVLimits(turning_radius_m=turning_radius_m)
    constrained = FormationConfig(curvature_limit="constrain")
    builder = OffsetPathBuilder(-5.0, 0.0, constrained, limits.turning_radius())
    path = builder.build(reference)
    g = np.linspace(path.gamma_min, path.gamma_max, 3000)
    assert np.abs(path.curvature(g)).max() <= 1.005 / limit_m
    smoothing = FormationConfig(curvature_limit="smooth")
    smoothed = OffsetPathBuilder(-5.0, 0.0, smoothing, limits.turning_radius()).build(reference)
    if limit_m > 5.0:
        assert np.abs(smoothed.curvature(g)).max() > 1.5 / limit_m
    ideal = offset_points(reference, np.linspace(0.0, reference.gamma_max, 400), -5.0, 0.0, 0.0)
    ideal = shapely.points(ideal[np.isfinite(ideal).all(axis=1)])

    def farthest(p):
        return float(shapely.distance(ideal, shapely.LineString(p.position(g))).max())

    assert farthest(path) < 0.7 * farthest(smoothed)


def test_a_vessel_behind_a_new_paths_start_stands_on_its_straight_continuation():
    """A reference along the x axis (control points every 4 m: x = 4 gamma + 4) and a vessel
    5 m to its left and 5 m behind: at gamma 0, 0.5, 1, 1.5 its offset points are (4 gamma -
    1, 5), by hand, the first ones behind the path's start. (They were clamped to the start,
    (4, 5) for the first 5 m of gammas, and the fit through them stopped and turned there:
    hundreds of times the vessel's limit on the corpus's ragged spills.) The path built from
    them runs straight at the reference's speed from its first gamma. (With the curvature
    constrained only: the default rule keeps the clamp, docs/results.md, session 19.)"""
    from encircle.planning.offset import FormationConfig, OffsetPathBuilder, offset_points

    reference = BSplinePath(np.column_stack((np.arange(0.0, 48.0, 4.0), np.zeros(12))))
    gammas = np.array([0.0, 0.5, 1.0, 1.5])
    got = offset_points(reference, gammas, 5.0, -5.0, 0.0, straight_ends=True)
    np.testing.assert_allclose(got, [[-1.0, 5.0], [1.0, 5.0], [3.0, 5.0], [5.0, 5.0]], atol=1e-9)
    constrained = FormationConfig(curvature_limit="constrain")
    path = OffsetPathBuilder(5.0, -5.0, constrained).build(reference)
    g = np.linspace(path.gamma_min, path.gamma_max, 400)
    speed = np.hypot(*path.first_derivative(g).T)
    assert speed.min() > 0.99 * 4.0
    assert np.abs(path.curvature(g)).max() < 1e-6


@pytest.mark.parametrize("mode, refused", [("constrain", 1), ("smooth", 0)])
def test_a_vessels_refit_that_bends_too_tight_is_refused_when_its_old_path_does_not(
    mode, refused, monkeypatch
):
    """A vessel 5 m beside a straight reference; the reference then changes ahead and the
    refit (forced here) zig-zags 3 m either side every 4 m, 60 x its 4 m limit. With the
    curvature constrained the vessel keeps its old, straight path (within the limit) and the
    refusal is counted; with the smoothing rule the refit is taken as before."""
    from encircle.planning.offset import FormationConfig, OffsetPathBuilder

    line = np.column_stack((np.arange(0.0, 48.0, 4.0), np.zeros(12)))
    builder = OffsetPathBuilder(5.0, 0.0, FormationConfig(curvature_limit=mode))
    first = builder.build(BSplinePath(line))
    changed = line.copy()
    changed[8:, 1] = 1.0  # the reference bends away 32 m on

    def zigzag(self, target, gamma, n_control, held):
        control = np.column_stack(
            (np.arange(n_control) * 4.0, 3.0 * (-1.0) ** np.arange(n_control))
        )
        control[:3] = held
        return control

    monkeypatch.setattr(OffsetPathBuilder, "_fit", zigzag)
    second = builder.build(BSplinePath(changed))
    assert builder.refused == refused
    g = np.linspace(second.gamma_min, second.gamma_max, 2000)
    tightest = np.abs(second.curvature(g)).max()
    if refused:
        np.testing.assert_array_equal(second.control_points, first.control_points)
        assert tightest <= 1e-9
    else:
        assert tightest > 10.0 / 4.0


def test_the_refit_check_finds_a_cusp_between_its_samples():
    """A segment whose speed vanishes at t = 0.37 (C'(t) = A t^2 + B t + C with C = -(A 0.37^2 +
    B 0.37), control points solved from A, B, C by hand): the check grid, 48 samples a
    segment, sees 37 1/m at most; a million samples and the check that adds each segment's
    slowest point both see the cusp (measured: 2.9e19 1/m either way)."""
    from encircle.planning.offset import _max_curvature

    a, b = np.array([1.0, 2.0]), np.array([-3.0, 1.0])
    c = -(a * 0.37**2 + b * 0.37)
    p0 = np.zeros(2)
    p2 = 2.0 * c + p0
    p1 = 0.5 * (p0 + p2 - b)
    p3 = 2.0 * a + p0 - 3.0 * p1 + 3.0 * p2
    control = np.vstack((p0, p1, p2, p3))
    path = BSplinePath(control)
    brute = np.abs(path.curvature(np.linspace(0.0, 1.0, 1_000_001))).max()
    grid = np.abs(path.curvature(check_gammas(4, 48))).max()
    assert brute > 1e4 and grid < 40.0
    assert _max_curvature(control) > 1e4


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_slowest_points_are_where_the_speed_is_stationary(seed):
    """Each segment's stationary points of |C'|^2 (all segments at once, as companion
    matrices' eigenvalues) against the path's own derivatives: d|C'|^2/dg = 2 C'.C'' is 0 at
    each (to 1e-9 of its scale), and it changes sign exactly once near each, on a grid of
    2000 samples a segment (no stationary point missed)."""
    from encircle.planning.offset import _slowest

    control = np.cumsum(np.random.default_rng(seed).normal(0.0, 2.0, (40, 2)), axis=0)
    path = BSplinePath(control)
    roots = _slowest(control)
    _, d1, d2 = path.derivatives(roots, 2)
    rate = 2.0 * np.einsum("ij,ij->i", d1, d2)
    g = np.linspace(0.0, path.gamma_max, 2000 * 37 + 1)
    _, e1, e2 = path.derivatives(g, 2)
    dense = 2.0 * np.einsum("ij,ij->i", e1, e2)
    assert np.abs(rate).max() < 1e-9 * np.abs(dense).max()
    flips = g[1:][np.sign(dense[1:]) != np.sign(dense[:-1])]
    assert len(flips) == len(roots) > 20
    np.testing.assert_allclose(np.sort(roots), flips, atol=1.0 / 2000)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_windowed_qp_is_the_whole_paths_qp(seed):
    """A 200 m vee turning by 120 deg (a control point per 2 m, 103 of them; the closed form
    bends 16-19x the 4 m limit at the corner). Each QP moves only the control points within
    WINDOW of a watched sample's segment: the fit is the one that moves all of them to 1e-8
    of its cost and 2e-4 m (measured: 1.5e-10 to 1.6e-9, 2.3e-5 to 9.6e-5 m), and more than
    half of the control points stay exactly at the closed form (measured: 56-58 of 103; the
    whole path's QP moves those by up to 9.6e-5 m)."""
    from encircle.planning.curvature import WINDOW

    pts = _vee(120.0, 100.0, 334, 0.05, seed)
    n = number_of_control_points(chord_length(pts), 2.0)
    gamma = chord_parameters(pts, n)
    closed = fit_bspline(pts, n, 0.05, 0.01, gamma=gamma)
    assert _max_curvature(closed.control_points, n) > 4.0 * 0.25
    whole = fit_bspline_limited(pts, n, 0.05, 0.01, 0.25, gamma=gamma, window=None)
    ours = fit_bspline_limited(pts, n, 0.05, 0.01, 0.25, gamma=gamma, window=WINDOW)
    assert whole.met and ours.met
    assert abs(ours.fit.cost / whole.fit.cost - 1.0) < 1e-8
    assert np.abs(ours.fit.control_points - whole.fit.control_points).max() < 2e-4
    still = np.all(ours.fit.control_points == closed.control_points, axis=1)
    assert still.sum() > 0.5 * n


def test_constrained_offset_targets_round_an_inside_corner_on_the_closings_arc():
    """A reference down the y axis and out along the x axis (control points every 4 m, a
    right-angle corner at the origin) and a vessel 5 m inside the corner, limit 4 m. By hand:
    the points 5 m from the reference on that side are the lines x = 5 and y = 5, which meet
    in a corner; closed by a disc of radius 2 x 4 = 8 m, that corner becomes the arc of
    radius 8 centred at (13, 13). The targets lie on the lines and on that arc (within its
    chords' 2.4 mm),
    never nearer the reference than 5 m, and advance at least 0.7 x the legs' 0.5 m a step
    (the plain normal offset bunches to 0.05 m in the swallowtail). The path fitted through
    them stays within the limit (measured 0.56 x); the smoothing rule's loops at 30 x."""
    from scipy.spatial import cKDTree

    from encircle.planning.offset import (
        CLOSING_MARGIN,
        QUAD_SEGS,
        FormationConfig,
        OffsetPathBuilder,
        _max_curvature,
        level_set_targets,
        offset_points,
    )

    leg = np.arange(40.0, 0.0, -4.0)
    down = np.column_stack((np.zeros_like(leg), leg))
    out = np.column_stack((leg[::-1], np.zeros_like(leg)))
    reference = BSplinePath(np.vstack((down, [[0.0, 0.0]], out)))
    gamma = np.arange(0.0, reference.gamma_max + 1e-9, 1.0 / 8.0)
    targets, _ = level_set_targets(reference, gamma, 5.0, 0.0, 0.0, 4.0)
    closing = CLOSING_MARGIN * 4.0
    assert closing == 8.0
    corner = (targets[:, 0] < 5.0 + closing) & (targets[:, 1] < 5.0 + closing)
    assert corner.sum() > 10
    on_arc = np.hypot(targets[corner, 0] - 13.0, targets[corner, 1] - 13.0) - 8.0
    # on the closing's polygon: chords of QUAD_SEGS a quarter turn (2.4 mm inside the arc)
    sagitta = closing * (1.0 - np.cos(np.pi / (4 * QUAD_SEGS)))
    assert np.abs(on_arc).max() < sagitta + 1e-4
    legs = targets[~corner]
    assert np.minimum(np.abs(legs[:, 0] - 5.0), np.abs(legs[:, 1] - 5.0)).max() < 1e-6
    dense = reference.position(np.linspace(0.0, reference.gamma_max, 20001))[:, :2]
    assert cKDTree(dense).query(targets)[0].min() > 5.0 - 1e-3
    step = np.hypot(*np.diff(targets, axis=0).T)
    assert step.min() > 0.99 * 0.7 * 0.5 and step.max() < 0.5 + 1e-6
    plain = offset_points(reference, gamma, 5.0, 0.0, 0.0, straight_ends=True, clearance=0.0)
    assert np.hypot(*np.diff(plain, axis=0).T).min() < 0.1
    for mode, low, high in (("constrain", 0.45, 0.65), ("smooth", 20.0, 40.0)):
        builder = OffsetPathBuilder(5.0, 0.0, FormationConfig(curvature_limit=mode))
        ratio = 4.0 * _max_curvature(builder.build(reference).control_points)
        assert low < ratio < high, (mode, ratio)


@pytest.mark.parametrize("ease_in, low, high", [(3.0, 0.12, 0.2), (1e-9, 0.25, 0.33)])
def test_a_constrained_refit_eases_from_the_old_path_onto_the_new(ease_in, low, high, monkeypatch):
    """A vessel 5 m beside a straight reference; the reference then bends away 48 m on and
    the spill's drift moves the targets 0.6 m sideways. The refit is held to the old path's
    first three control points 4 before the change: its first targets ease from the old path
    onto the new over 3 gammas (12 m). By hand, a smoothstep of 0.6 m over 12 m bends at
    6 x 0.6 / 12^2 = 0.025 1/m, 0.10 x the 4 m limit; the fit measured 0.16 x, and 0.29 x
    with the targets moved at once (the fit turns harder to meet them from the held points)."""
    from encircle.planning import offset

    monkeypatch.setattr(offset, "EASE_IN", ease_in)
    line = np.column_stack((np.arange(0.0, 80.0, 4.0), np.zeros(20)))
    builder = offset.OffsetPathBuilder(
        5.0, 0.0, offset.FormationConfig(curvature_limit="constrain")
    )
    builder.build(BSplinePath(line))
    changed = line.copy()
    changed[12:, 1] = np.arange(1.0, 9.0)
    second = builder.build(BSplinePath(changed), shift_m=(0.0, 0.6))
    assert builder.refused == 0
    ratio = 4.0 * offset._max_curvature(second.control_points)
    assert low < ratio < high


def test_the_rings_arc_length_coordinates_are_shapelys():
    """The closed targets' projection onto the closed level set (a k-d tree's nearest vertices,
    then the feet on their segments) against shapely's line_locate_point and
    line_interpolate_point, on a ragged line's closing and 500 points up to 20 m off it."""
    from encircle.planning.offset import _Ring

    rng = np.random.default_rng(1)
    x = np.arange(0.0, 100.0, 0.17)
    line = shapely.LineString(np.column_stack((x, np.cumsum(rng.normal(0.0, 0.05, len(x))))))
    region = line.buffer(11.0, quad_segs=64).buffer(-6.0, quad_segs=64)
    xy = np.asarray(region.exterior.coords)
    ring, reference = _Ring(xy), shapely.LineString(xy)
    pts = np.column_stack((rng.uniform(-10.0, 110.0, 500), rng.uniform(-20.0, 20.0, 500)))
    ours = ring.locate(pts)
    theirs = shapely.line_locate_point(reference, shapely.points(pts))
    gap = np.abs(ours - theirs)
    assert np.minimum(gap, ring.length - gap).max() < 1e-9
    s = rng.uniform(0.0, ring.length, 200)
    expected = shapely.get_coordinates(shapely.line_interpolate_point(reference, s))
    np.testing.assert_allclose(ring.at(s), expected, atol=1e-9)


def test_closed_targets_round_a_path_that_nearly_closes_on_a_notched_spill():
    """A reference round 320 deg of a 20 m circle with a notch 6 m deep and 8 deg wide, and a
    vessel 5 m outside. The region within 13 m of the path (closing radius 8 m) has a hole
    inside the spill and its outer edge all on the vessel's side; the plain normal offset
    leaves the notch out (18 targets). The closed targets bridge it, stay 5 m from the path
    (to the dense sampling's 3 mm), and away from the notch lie on the circle of 20 + 5 m (to
    the spline's 0.03 m); the path through them is simple and within the 4 m limit."""
    from scipy.spatial import cKDTree

    from encircle.planning.offset import (
        SIMPLIFY_M,
        FormationConfig,
        OffsetPathBuilder,
        _max_curvature,
        level_set_targets,
        offset_points,
    )

    a = np.radians(np.arange(0.0, 320.0, 1.0))
    r = 20.0 - 6.0 * np.exp(-0.5 * ((np.degrees(a) - 160.0) / 4.0) ** 2)
    pts = np.column_stack((r * np.cos(a), r * np.sin(a)))
    n = number_of_control_points(chord_length(pts), 4.0)
    reference = BSplinePath(fit_bspline(pts, n, 0.05, 0.01).control_points)
    dense = reference.position(np.linspace(0.0, reference.gamma_max, 5000))[:, :2]
    region = shapely.LineString(dense).buffer(13.0, quad_segs=64).buffer(-8.0, quad_segs=64)
    assert len(region.interiors) == 1
    gamma = np.arange(0.0, reference.gamma_max + 1e-9, 1.0 / 8.0)
    plain = offset_points(reference, gamma, -5.0, 0.0, 0.0)
    assert (~np.isfinite(plain).all(axis=1)).sum() == 18
    targets, _ = level_set_targets(reference, gamma, -5.0, 0.0, 0.0, 4.0)
    assert np.isfinite(targets).all()
    # the reference's polyline is simplified to SIMPLIFY_M first, and the closing's arcs are
    # chords (6.1 mm nearer, measured)
    assert cKDTree(dense).query(targets)[0].min() > 5.0 - SIMPLIFY_M - 2e-3
    bearing = np.degrees(np.arctan2(targets[:, 1], targets[:, 0])) % 360.0
    away = (np.abs(bearing - 160.0) > 40.0) & (gamma > 2.0) & (gamma < reference.gamma_max - 2)
    np.testing.assert_allclose(np.hypot(*targets[away].T), 25.0, atol=0.03)
    path = OffsetPathBuilder(-5.0, 0.0, FormationConfig(curvature_limit="constrain")).build(
        reference
    )
    g = np.linspace(path.gamma_min, path.gamma_max, 4000)
    assert shapely.LineString(path.position(g)[:, :2]).is_simple
    assert 4.0 * _max_curvature(path.control_points) <= 1.005


def test_closed_targets_keep_the_plain_offset_on_a_reference_that_crosses_itself():
    """A reference that loops over itself (the drone's plan at a crescent's horn did) has no
    one side to close: the targets are the plain normal offset, point for point."""
    from encircle.planning.offset import level_set_targets, offset_points

    t = np.linspace(0.0, 2.0 * math.pi, 40)
    loop = np.column_stack((30.0 * t / math.pi - 30.0 + 12.0 * np.sin(t), 12.0 * np.cos(t)))
    reference = BSplinePath(loop)
    line = shapely.LineString(reference.position(np.linspace(0, reference.gamma_max, 2000)))
    assert not line.is_simple
    gamma = np.arange(0.0, reference.gamma_max + 1e-9, 1.0 / 8.0)
    got, _ = level_set_targets(reference, gamma, 5.0, 0.0, 0.0, 4.0)
    plain = offset_points(reference, gamma, 5.0, 0.0, 0.0, straight_ends=True)
    np.testing.assert_array_equal(got, plain)


def test_a_refused_refit_keeps_the_old_path_in_place_and_grows_it(monkeypatch):
    """A vessel 5 m beside a straight reference of 4 m segments. The drone's plan then drops
    its first control point and grows by two, refit after refit; the refits (forced here)
    zig-zag and are refused. The vessel keeps its old path where it was, at the same gammas
    (before the fix, the second refusal trimmed the old path's front again and slid it one
    control point, 4 m, along gamma), and the path grows to the new reference's end, on the
    reference's line 5 m beside it."""
    from encircle.planning.offset import FormationConfig, OffsetPathBuilder

    def line(n: int, y_ahead: float = 0.0) -> np.ndarray:
        points = np.column_stack((np.arange(n) * 4.0, np.zeros(n)))
        points[n - 3 :, 1] = y_ahead  # changed ahead: the refit starts a few points back
        return points

    builder = OffsetPathBuilder(5.0, 0.0, FormationConfig(curvature_limit="constrain"))
    first = builder.build(BSplinePath(line(12)))
    g_first = np.linspace(2.0, first.gamma_max, 200)
    fit = OffsetPathBuilder._fit

    def zigzag(self, target, gamma, n_control, held):
        if n_control > 6:  # the refit of the changed stretch; the growth beyond is fitted
            control = np.column_stack(
                (np.arange(n_control) * 4.0, 3.0 * (-1.0) ** np.arange(n_control))
            )
            control[:3] = held
            return control
        return fit(self, target, gamma, n_control, held)

    monkeypatch.setattr(OffsetPathBuilder, "_fit", zigzag)
    for step in (1, 2, 3):
        n = 12 + 2 * step
        reference = BSplinePath(line(n + step, 0.02 * step)[step:], step)
        path = builder.build(reference)
        assert builder.refused == step
        g = g_first[g_first >= path.gamma_min]
        np.testing.assert_allclose(path.position(g), first.position(g), atol=1e-9)
        assert path.gamma_max == pytest.approx(reference.gamma_max)
        ahead = np.linspace(first.gamma_max, path.gamma_max - 1.5, 50)
        beside = reference.position(ahead)[:, 1] + 5.0  # the reference runs along x
        np.testing.assert_allclose(path.position(ahead)[:, 1], beside, atol=0.05)


def test_a_qp_fit_reported_within_the_bound_is_checked_for_cusps(monkeypatch):
    """The QP's fit (forced here) reports itself within the bound, but three of its control
    points all but coincide: a cusp, 3000 x the vessel's limit. The vessel's path is then the
    smoothing rule's fit of its straight reference (a drifting search pattern's QP fit was
    kept with a cusp at 1.2e13 x the vessel's limit, paper-encircle seed 0)."""
    from encircle.planning import offset
    from encircle.planning.curvature import LimitedFit
    from encircle.planning.fitting import FitResult

    def cusped(points, n_control, lam, beta, max_curvature, fixed=None, gamma=None, **_):
        control = np.column_stack((np.arange(n_control) * 4.0, np.full(n_control, 5.0)))
        control[5:8] = [(24.0, 8.0), (24.05, 8.0), (24.0, 8.05)]  # all but coincident
        return LimitedFit(FitResult(control, gamma, 0.0, 0.0), 0.1 * max_curvature, 1, True)

    monkeypatch.setattr(offset, "fit_bspline_limited", cusped)
    line = np.column_stack((np.arange(0.0, 48.0, 4.0), np.zeros(12)))
    builder = offset.OffsetPathBuilder(
        5.0, 0.0, offset.FormationConfig(curvature_limit="constrain")
    )
    path = builder.build(BSplinePath(line))
    cusp = cusped(None, 12, 0, 0, 0.25).fit.control_points
    assert offset._max_curvature(cusp) * 4.0 > 3e3  # x the 4 m limit: a cusp
    g = np.linspace(path.gamma_min, path.gamma_max, 2000)
    assert np.abs(path.curvature(g)).max() < 1e-6
    np.testing.assert_allclose(path.position(g[200:-200])[:, 1], 5.0, atol=1e-6)


def test_a_constrained_search_path_is_fitted_once_per_process_and_handed_out_as_a_copy(
    monkeypatch,
):
    """Two missions of one scenario and seed start from the same search pattern: the second
    takes the first's constrained fit (no QP), the same points, in an array of its own."""
    from encircle.config.loading import load_scenario
    from encircle.planning import offset
    from encircle.sim.engine import Simulation

    calls = []

    def counted(*args, **kwargs):
        calls.append(len(args[0]))
        return fit_bspline_limited(*args, **kwargs)

    monkeypatch.setattr(offset, "fit_bspline_limited", counted)
    constrain = ["mission.formation.curvature_limit=constrain"]
    sc = load_scenario("paper-encircle", constrain, seed=1)
    first = Simulation(sc).by_name["medusa"].path
    built = len(calls)
    second = Simulation(sc).by_name["medusa"].path
    assert built >= 1 and len(calls) == built
    assert np.array_equal(first.control_points, second.control_points)
    assert first.control_points is not second.control_points
    first.control_points[:] = 0.0  # a caller's change does not reach the remembered fit
    third = Simulation(sc).by_name["medusa"].path
    assert np.array_equal(third.control_points, second.control_points)
    other = Simulation(load_scenario("paper-encircle", constrain, seed=2)).by_name["medusa"].path
    assert len(calls) > built and not np.array_equal(
        other.control_points[:5], third.control_points[:5]
    )


def _drifting_edge_plan(angle_deg: float, leg_m: float, drift: np.ndarray, v: float):
    """A still edge (a vee turning left by ``angle_deg``) drifting at ``drift``, and the
    drone's plan along it at ground speed ``v``: each point where the edge will be when the
    drone gets there. Solved along the still edge: the drone's rate along it, ``a``, meets
    ``|a T + drift| = v`` (``T`` its unit tangent). ``(still points, plan, the plan's
    gammas and arc lengths on a dense grid)``."""
    edge0 = _vee(angle_deg, leg_m, int(leg_m) // 2 + 1, 0.0, 0)
    n = number_of_control_points(chord_length(edge0), 4.0)
    still = BSplinePath(fit_bspline(edge0, n, 0.05, 0.01).control_points)
    p = still.position(np.linspace(0.0, still.gamma_max, 8000))[:, :2]
    ds = np.hypot(*np.diff(p, axis=0).T)
    along = (np.diff(p, axis=0) / ds[:, None]) @ drift
    rate = -along + np.sqrt(along**2 - drift @ drift + v * v)
    t = np.concatenate(([0.0], np.cumsum(ds / rate)))
    planned = p + t[:, None] * drift[None, :]
    m = number_of_control_points(chord_length(planned), 4.0)
    reference = BSplinePath(fit_bspline(planned, m, 0.0, 0.01).control_points)
    g = np.linspace(0.0, reference.gamma_max, 8000)
    q = reference.position(g)[:, :2]
    return p, reference, g, np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(q, axis=0).T))))


@pytest.mark.parametrize(
    "angle_deg, leg_m, drift, fixed_p95, trailing_p95",
    [
        (120.0, 50.0, (0.15, 0.0), 0.28, 1.67),
        (150.0, 50.0, (0.0, 0.15), 0.72, 2.91),
        (120.0, 30.0, (0.1, 0.1), 0.25, 1.33),
    ],
)
def test_a_closed_target_ahead_of_its_foot_meets_the_edge_drifted_by_its_own_time(
    angle_deg, leg_m, drift, fixed_p95, trailing_p95
):
    """The drone flies a plan (``_drifting_edge_plan``) that turns sharply towards the
    vessel's side. The vessel, 5 m to the left and 5 m of arc behind, is at its gamma's
    point when the drone is at the same gamma. Round the bend the closed targets run ahead
    of (or behind) their foot, so the edge the vessel meets there has drifted less (or
    more) than the 5 m of trailing allow. Checked against the still edge moved by the drift
    to each gamma's time, by shapely (not the builder's own account of the lead): with each
    target moved by the drift over its own lead, the vessel's distance to the edge stays
    near 5 m; with the trailing shift alone it does not (the figures measured)."""
    from encircle.planning.offset import FormationConfig, OffsetPathBuilder

    v, drift = 0.5, np.asarray(drift)
    still, reference, g, arc = _drifting_edge_plan(angle_deg, leg_m, drift, v)
    assert shapely.LineString(reference.position(g)[:, :2]).is_simple
    per_m = drift / v
    config = FormationConfig(curvature_limit="constrain")

    def p95(with_lead: bool) -> float:
        builder = OffsetPathBuilder(5.0, -5.0, config)
        shift = per_m * 5.0  # the vessel trails by 5 m of arc (agents: drift x lag_s)
        path = builder.build(reference, shift, True, per_m if with_lead else (0.0, 0.0))
        gv = np.linspace(3.0, reference.gamma_max - 3.0, 40)
        errors = []
        for gamma, point in zip(gv, path.position(gv)[:, :2], strict=True):
            t = np.interp(gamma, g, arc) / v
            edge = shapely.LineString(still + t * drift[None, :])
            errors.append(shapely.Point(point).distance(edge) - 5.0)
        return float(np.percentile(np.abs(errors), 95))

    assert p95(True) <= fixed_p95 + 0.05
    assert p95(False) >= trailing_p95 - 0.05  # the case shows what the move is for
