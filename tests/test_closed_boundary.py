"""The closed boundary (issue 17): periodic spline, its fit, closing a lap, the offset path,
the perimeter formation and the dispersant model, against independent references."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.interpolate import BSpline

from encircle.coordination.event_triggered import (
    ETCGains,
    EventTriggeredCoordinator,
    Perimeter,
    wrapped,
)
from encircle.coordination.messages import ClosedPathUpdate, decode
from encircle.errors import MessageError
from encircle.geometry.formation import SpeedProfile
from encircle.geometry.periodic import PeriodicBSplinePath
from encircle.planning.closed import (
    ClosedBoundary,
    ClosedBoundaryConfig,
    fit_periodic_bspline,
    periodic_offset,
)
from encircle.world.dispersant import DispersantConfig, SprayTracker


def _ring(a: float, b: float, n: int = 400) -> np.ndarray:
    th = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.column_stack((a * np.cos(th), b * np.sin(th)))


def test_periodic_path_is_scipy_periodic_bspline_and_c2_at_the_seam():
    rng = np.random.default_rng(3)
    pts = rng.normal(0.0, 10.0, (9, 2))
    path = PeriodicBSplinePath(pts)
    n = len(pts)
    reference = BSpline(np.arange(-3, n + 4, dtype=float), np.vstack((pts, pts[:3])), 3)
    g = np.linspace(0.0, n, 301)[:-1]
    for der in range(3):
        ours = path.derivatives(g, 2)[der]
        np.testing.assert_allclose(ours, reference(g, nu=der), atol=1e-10)
        left = path.derivatives(np.array([n - 1e-9]), 2)[der][0]
        right = path.derivatives(np.array([1e-9]), 2)[der][0]
        np.testing.assert_allclose(left, right, atol=1e-6)
    # gamma keeps counting round the loop
    np.testing.assert_allclose(path.position(2.3 + 3 * n), path.position(2.3), atol=1e-12)


def test_periodic_fit_without_regularisation_is_least_squares():
    """lam = beta = 0: the normal equations' answer equals numpy's least squares on scipy's
    design matrix of the same periodic basis."""
    rng = np.random.default_rng(5)
    pts = _ring(30.0, 20.0, 120) + rng.normal(0.0, 0.3, (120, 2))
    n = 16
    fit = fit_periodic_bspline(pts, n, 0.0, 0.0)
    design = BSpline.design_matrix(fit.gamma, np.arange(-3, n + 4, dtype=float), 3).toarray()
    folded = design[:, :n].copy()
    folded[:, :3] += design[:, n : n + 3]  # the wrapped control points are the first three
    expected, *_ = np.linalg.lstsq(folded, pts, rcond=None)
    np.testing.assert_allclose(fit.control_points, expected, atol=1e-8)


def test_fit_of_a_circle_and_its_offset_keep_their_radius():
    fit = fit_periodic_bspline(_ring(30.0, 30.0, 300), 48)
    path = PeriodicBSplinePath(fit.control_points)
    r = np.hypot(*path.position(np.linspace(0.0, 48.0, 997)).T)
    assert abs(r.mean() - 30.0) < 0.01 and np.ptp(r) < 0.001  # measured 29.996, ptp 2e-5
    inner = periodic_offset(path, 5.0)  # left of a counter-clockwise circle: inwards
    r_in = np.hypot(*inner.position(np.linspace(0.0, 48.0, 997)).T)
    assert abs(r_in.mean() - 25.0) < 0.01
    # same gamma: the offset point lies along the reference's normal
    g = np.linspace(0.0, 48.0, 13)
    angle_ref = np.arctan2(*path.position(g)[:, ::-1].T)
    angle_off = np.arctan2(*inner.position(g)[:, ::-1].T)
    assert np.max(np.abs(np.angle(np.exp(1j * (angle_ref - angle_off))))) < 0.01


def test_a_lap_closes_where_it_comes_back_and_frames_refine_it():
    # drift measurement off (no sample is old enough): a frame that sees the edge moved
    # moves that stretch only (with it on, the same frame also says the spill has drifted)
    config = ClosedBoundaryConfig(rho_m=4.0, close_m=3.0, min_lap_m=60.0, min_revisit_age_s=1e9)
    boundary = ClosedBoundary(config)
    # the first points come from the search path, off the edge; then round a 30 m circle
    approach = [(50.0 - 2 * k, -5.0) for k in range(8)]
    th = np.arange(0.0, 2.2 * math.pi, 0.5 / 30.0)
    closed_at = None
    for i, p in enumerate([*approach, *zip(30 * np.cos(th), 30 * np.sin(th), strict=True)]):
        if boundary.trace(p, float(i)):
            closed_at = i
            break
    assert closed_at is not None
    # closed about one lap after the circle began (377 points of 0.5 m), not on the approach
    assert abs(closed_at - len(approach) - 2 * math.pi * 30 / 0.5) < 8
    path = boundary.path
    assert path is not None and path.n_control == round(2 * math.pi * 30 / 4.0)
    r = np.hypot(*path.position(np.linspace(0.0, path.period, 500)).T)
    assert np.max(np.abs(r - 30.0)) < 0.05
    # a frame sees a stretch 2 m further out: the curve moves there, the far side stays
    th_seen = np.linspace(-0.3, 0.3, 40)
    seen = np.column_stack((32 * np.cos(th_seen), 32 * np.sin(th_seen)))
    assert boundary.update(seen, 500.0)
    g, _ = path.nearest_gamma(np.array([[30.0, 0.0], [-30.0, 0.0]]))
    moved = np.hypot(*boundary.path.position(g).T)
    assert abs(moved[0] - 32.0) < 0.2 and abs(moved[1] - 30.0) < 0.05


def _circling(
    seed: int,
    drift,
    bias,
    spreading: float = 0.0,
    laps: float = 2.5,
    view=(-0.3, 0.3),
    heading_bias_deg: float = 0.0,
    map_range_m: float | None = None,
    n_points: int = 40,
):
    """A drone circling a 40 m circle at 1 m/s that drifts at ``drift`` and grows at
    ``spreading`` [m/s]; the drone's own drift estimate is off by ``bias`` and wanders
    (0.005 m/s per frame); each frame sees the edge from ``view`` [rad] round it (+-12 m by
    default, ``n_points`` of it), turned about the drone by ``heading_bias_deg``, with a
    0.5 m pose error and 0.3 m of noise per point. Returns the boundary and the end time."""
    rng = np.random.default_rng(seed)
    config = ClosedBoundaryConfig()
    if map_range_m is not None:
        config = ClosedBoundaryConfig(map_range_m=map_range_m)
    boundary = ClosedBoundary(config)
    v = np.asarray(drift, dtype=float)
    c, s = math.cos(math.radians(heading_bias_deg)), math.sin(math.radians(heading_bias_deg))
    turn = np.array([[c, -s], [s, c]])
    t = 0.0
    while t < laps * 2 * math.pi * 40.0:
        t += 1.0
        centre, radius, th = v * t, 40.0 + spreading * t, t / 40.0
        drone = centre + radius * np.array([math.cos(th), math.sin(th)])
        boundary.carry(v + np.asarray(bias) + rng.normal(0.0, 0.005, 2), 1.0)
        if not boundary.closed:
            boundary.trace(drone, t)
            continue
        a = th + np.linspace(view[0], view[1], n_points)
        edge = centre + radius * np.column_stack((np.cos(a), np.sin(a)))
        edge = drone + (edge - drone) @ turn.T
        pose_error = rng.normal(0.0, 0.5, 2)
        noise = rng.normal(0.0, 0.3, (n_points, 2))
        boundary.update(edge + pose_error + noise, t, drone + pose_error)
    return boundary, t


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_revisits_measure_the_drift_the_drone_has_wrong(seed):
    """The drone's drift estimate is off by (0.015, -0.012) m/s (8 m over a lap of 250 s):
    the revisits find the true (0.03, -0.02) to 0.0013 m/s (measured 0.0002-0.0009 off over
    seeds 0-2) and the map stays within 1.5 m of the circle (measured 0.84-1.44 m). Carried
    with the drone's estimate instead (no revisit counted), it was 11.3-12.1 m off."""
    boundary, t = _circling(seed, (0.03, -0.02), (0.015, -0.012))
    assert boundary.revisits > 50
    assert np.hypot(*(boundary.velocity - (0.03, -0.02))) < 0.0013
    path = boundary.path
    assert path is not None
    r = np.hypot(*(path.position(np.linspace(0, path.period, 400)) - np.array([0.03, -0.02]) * t).T)
    assert np.max(np.abs(r - 40.0)) < 1.6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_an_absurd_first_drift_estimate_does_not_stay_in_the_prior(seed):
    """The drone's first three estimates are (-216, -429) m/s (encircle-team seed 9 at 6 s),
    then 0.05 m/s east with 0.005 m/s of noise: 30 s on, the prior (the median of the last
    300 s) is within 0.003 m/s of it (measured 0.0008-0.0023 over seeds 0-5); a time average
    still carried (-0.04, -0.17) m/s after 578 s."""
    rng = np.random.default_rng(seed)
    boundary = ClosedBoundary()
    for _ in range(3):
        boundary.carry((-216.0, -429.0), 1.0)
    for _ in range(30):
        boundary.carry(np.array([0.05, 0.0]) + rng.normal(0.0, 0.005, 2), 1.0)
    assert np.hypot(*(boundary.velocity - (0.05, 0.0))) < 0.003


def test_a_revisit_against_unrelated_samples_is_not_used():
    """A frame whose points sit 30 m from the lap-old samples of their bins (what a stretch of
    the lap traced off the edge gives) is outside the innovation gate: the drift stays at the
    prior; the same frame 2 m out is used."""
    boundary, _ = _circling(0, (0.0, 0.0), (0.0, 0.0), laps=1.05)
    assert boundary.closed
    revisits = boundary.revisits
    path = boundary.path
    t = 400.0
    g = np.linspace(0.3 * path.period, 0.35 * path.period, 30)
    point, d1 = path.position(g), path.first_derivative(g)[:, :2]
    outward = np.column_stack((d1[:, 1], -d1[:, 0])) / np.hypot(*d1.T)[:, None]
    before = boundary.velocity.copy()
    boundary.update(point + 30.0 * outward, t)
    assert boundary.revisits == revisits and np.allclose(boundary.velocity, before)
    boundary.update(point + 2.0 * outward, t)
    assert boundary.revisits == revisits + 1


def test_revisits_tell_spreading_from_drift():
    """A circle drifting east at 0.02 m/s and growing at 0.01 m/s (the left normal of an
    anticlockwise lap points in: -0.01). The spreading is measured frame against frame only
    (the traced lap's revisits measure the drift alone), so from the second lap after closing:
    after three laps -0.0083 to -0.0092 over seeds 0-2, the drift within 0.0017-0.0024 m/s,
    the map within 0.7-1.1 m of the circle."""
    for seed in range(3):
        boundary, t = _circling(seed, (0.02, 0.0), (0.0, 0.0), spreading=0.01, laps=3.0)
        assert abs(boundary.spreading_mps + 0.01) < 0.0022
        assert np.hypot(*(boundary.velocity - (0.02, 0.0))) < 0.003
        path = boundary.path
        assert path is not None
        r = np.hypot(*(path.position(np.linspace(0, path.period, 400)) - (0.02 * t, 0.0)).T)
        assert np.max(np.abs(r - 40.0 - 0.01 * t)) < 1.4


def test_a_heading_bias_is_not_read_as_spreading():
    """A forward camera (the edge from 10 m behind to 60 m ahead) whose points are turned
    about the drone by a 1.5 deg heading bias: a stretch first seen far ahead sits off where
    it was last seen, near the drone, and the two differ by the bias times the ranges. With
    every point used that reads as spreading of 0.0064-0.0071 m/s (seeds 0-2, truth 0); with
    the points within ``map_range_m`` (15 m) of the camera, 0.0021-0.0024."""
    for seed in range(3):
        kw = {"view": (-0.25, 1.5), "heading_bias_deg": 1.5, "n_points": 400}
        near, _ = _circling(seed, (0.02, 0.0), (0.0, 0.0), **kw)
        assert abs(near.spreading_mps) < 0.003
        assert np.hypot(*(near.velocity - (0.02, 0.0))) < 0.0015
        every, _ = _circling(seed, (0.02, 0.0), (0.0, 0.0), map_range_m=0.0, **kw)
        assert every.spreading_mps > 0.0055


def test_a_curve_that_crosses_itself_is_found():
    """The refit guard (a closed map with a curl traps a vessel on the loop): an ellipse's
    control polygon is simple; a figure of eight's, and a circle with a loop added, cross."""
    from encircle.planning.closed import _simple

    th = np.linspace(0.0, 2 * math.pi, 40, endpoint=False)
    ellipse = np.column_stack((70 * np.cos(th), 60 * np.sin(th)))
    eight = np.column_stack((40 * np.sin(th), 40 * np.sin(th) * np.cos(th)))
    # a loop of 15 m radius outside the ellipse at its 10th point, turning against the lap
    p = ellipse[10]
    out = p / np.hypot(*p)
    a0 = math.atan2(-out[1], -out[0])
    loop = [p + 15 * out + 15 * np.array([math.cos(a0 - a), math.sin(a0 - a)]) for a in th[4::4]]
    looped = np.vstack((ellipse[:11], loop, ellipse[11:]))
    assert _simple(PeriodicBSplinePath(ellipse))
    assert not _simple(PeriodicBSplinePath(eight))
    assert not _simple(PeriodicBSplinePath(looped))


def test_a_loop_of_stale_samples_is_untangled_from_the_fresher_ones():
    """encircle-team seed 7: two samples of the lap's first plans, 6 m outside the edge and
    behind where their gamma says, sat between fresh samples 3 units of gamma apart; the
    refit looped out to them, no frame's points projected onto the loop to replace them, and
    every frame was refused for 300 s. Here, on a 30 m circle: the plain refit of such a
    map crosses itself; a frame on the far side is taken, the stale pair let go of and the
    curve is back on the circle (measured 0.59 m at most, where the gap was)."""
    from encircle.planning.closed import _simple, fit_periodic_bspline

    boundary = ClosedBoundary()
    th = np.arange(0.0, 2.1 * math.pi, 0.5 / 30.0)
    for i, p in enumerate(zip(30 * np.cos(th), 30 * np.sin(th), strict=True)):
        if boundary.trace(p, float(i)):
            break
    assert boundary.path is not None
    n = boundary.path.period
    g = np.arange(0.0, n, 1.0 / 6) + 1.0 / 12
    g = g[(g <= 10.0) | (g >= 13.0)]  # fresh samples either side of a gap
    stale = 2 * math.pi / n * np.array([5.9, 6.1])  # where gamma 6 is, 6 m outside
    boundary._gamma = np.concatenate((g, [11.4, 11.6]))
    boundary._xy = np.vstack(
        (
            30 * np.column_stack((np.cos(2 * math.pi * g / n), np.sin(2 * math.pi * g / n))),
            36 * np.column_stack((np.cos(stale), np.sin(stale))),
        )
    )
    boundary._seen = np.concatenate((np.full(len(g), 600.0), [100.0, 100.0]))
    boundary._traced = np.zeros(len(boundary._gamma))
    cfg = boundary.config
    plain = fit_periodic_bspline(
        boundary.stored_at(601.0), int(n), cfg.lam, cfg.beta, gamma=boundary._gamma
    )
    assert not _simple(PeriodicBSplinePath(plain.control_points))
    far = 2 * math.pi * 30 / n + np.linspace(-0.2, 0.2, 40)
    assert boundary.update(30 * np.column_stack((np.cos(far), np.sin(far))), 601.0)
    assert _simple(boundary.path) and boundary._seen.min() >= 600.0
    r = np.hypot(*boundary.path.position(np.linspace(0.0, n, 2000)).T)
    assert np.abs(r - 30.0).max() < 0.75


def test_two_sides_of_a_narrow_neck_do_not_close_the_lap():
    """A hairpin: 100 m east, a half turn of 5 m radius, back west 10 m from the first leg
    (within close_m, 60 m on): it has turned by pi, not a loop; it closes only when the
    path comes round to where it began."""
    boundary = ClosedBoundary()  # close_m 12 m, min_lap_m 60 m, min_turn 1.5 pi
    leg = [(x, 0.0) for x in np.arange(0.0, 100.0, 0.5)]
    turn = [(100 + 5 * math.sin(a), 5 - 5 * math.cos(a)) for a in np.linspace(0, math.pi, 32)]
    back = [(x, 10.0) for x in np.arange(100.0, 0.0, -0.5)]
    t = 0.0
    for p in [*leg, *turn, *back]:
        t += 1.0
        assert not boundary.trace(p, t)
    # round the west end back to the start: now it is a loop
    west = [(-5 * math.sin(a), 5 + 5 * math.cos(a)) for a in np.linspace(0, math.pi, 32)]
    assert any(boundary.trace(p, t + i) for i, p in enumerate([*west, *leg[1:40]]))


def test_a_frame_far_from_the_curve_is_not_used():
    boundary = ClosedBoundary()
    th = np.arange(0.0, 2.1 * math.pi, 0.5 / 30.0)
    for i, p in enumerate(zip(30 * np.cos(th), 30 * np.sin(th), strict=True)):
        boundary.trace(p, float(i))
    assert boundary.closed
    blob = np.random.default_rng(0).normal((0.0, 0.0), 2.0, (50, 2))  # red patch mid-spill
    assert not boundary.update(blob, 600.0)
    assert not boundary.update(np.full((30, 2), np.nan), 600.0)


def test_a_frame_of_two_stretches_keeps_what_lies_between():
    """A frame that sees two stretches of a 30 m circle, 90 degrees apart, 1 m outside it:
    each moves out by 1 m, and the quarter between, unseen, stays on the circle (it was
    erased and the refit cut a chord, 5.4 m inside at its middle). Drift measurement off:
    the frame is a local change."""
    boundary = ClosedBoundary(ClosedBoundaryConfig(min_revisit_age_s=1e9))
    th = np.arange(0.0, 2.1 * math.pi, 0.5 / 30.0)
    for i, p in enumerate(zip(30 * np.cos(th), 30 * np.sin(th), strict=True)):
        boundary.trace(p, float(i))
    assert boundary.closed
    arcs = np.concatenate((np.linspace(-0.2, 0.1, 30), np.linspace(1.47, 1.77, 30)))
    assert boundary.update(np.column_stack((31 * np.cos(arcs), 31 * np.sin(arcs))), 600.0)
    path = boundary.path
    assert path is not None

    def radius(angle):
        g, _ = path.nearest_gamma(np.array([[30 * math.cos(angle), 30 * math.sin(angle)]]))
        return float(np.hypot(*path.position(g)[0]))

    # where the new samples meet the old the fit bends over one segment: 31.05 / 31.11 m
    assert abs(radius(0.0) - 31.0) < 0.15 and abs(radius(1.62) - 31.0) < 0.15
    assert abs(radius(0.8) - 30.0) < 0.05  # the unseen middle of the quarter
    assert abs(radius(math.pi) - 30.0) < 0.05


def _coordinate(coords, gammas, profile, t: float) -> dict[str, float]:
    """One check of every coordinator over a perfect radio: each vehicle's gamma speed."""
    speeds = {}
    for name, c in coords.items():
        out = c.step(t, gammas[name])
        for j, other in coords.items():
            if j != name:
                other.on_message(name, gammas[name], t, t)
        speeds[name] = float(profile(gammas[name])[0]) + out.v_coord
    return speeds


def _spread(path, n_vehicles: int, start_gap: float, duration_s: float, drop_at=None):
    """Kinematic vehicles on ``path`` (gamma' = v_L + v_coord), perfect radio at 5 Hz; with
    ``drop_at = (t, name)`` that one leaves the team (silent, gone) at ``t``."""
    profile = SpeedProfile(path, 0.5)

    def norm(g):
        d1 = path.first_derivative(g)
        return float(math.hypot(d1[0], d1[1]))

    names = [f"v{i}" for i in range(n_vehicles)]
    per = Perimeter(tuple(names), path.period, 3.0)
    gammas = {name: -i * start_gap for i, name in enumerate(names)}
    coords = {}
    for name in names:
        c = EventTriggeredCoordinator(
            {j: 1.0 for j in names if j != name},
            profile,
            norm,
            ETCGains(max_correction_mps=0.5),
            gamma0=gammas[name],
        )
        c.set_perimeter(name, per)
        coords[name] = c
    dt, t, min_gap = 0.2, 0.0, math.inf
    while t < duration_s:
        if drop_at is not None and t >= drop_at[0] and drop_at[1] in coords:
            del coords[drop_at[1]], gammas[drop_at[1]]
        speeds = _coordinate(coords, gammas, profile, t)
        ordered = sorted(gammas.values(), key=lambda g: g % path.period)
        for g0, g1 in zip(ordered, [*ordered[1:], ordered[0] + path.period], strict=True):
            min_gap = min(min_gap, ((g1 - g0) % path.period) * norm(g0))
        for name in coords:
            gammas[name] += dt * speeds[name]
        t += dt
    return gammas, min_gap


def test_a_line_behind_the_leader_on_an_open_path():
    """deploy: follow before the switch: the leader and three behind it on an open curve
    whose gamma is not arc length (a cubic B-spline with uneven control points), starting
    0.5 of gamma apart before its start. The slots are 15 m of curve apart, found by every
    vehicle on the common reference, so they agree: measured gaps 14.95-15.03 m at 300 s,
    nobody passed the one ahead, the closest approach 3.58 m (the ones behind wait)."""
    from encircle.geometry.paths import BSplinePath

    ctrl = np.array(
        [
            [0, 0],
            [8, 0],
            [20, 4],
            [30, 20],
            [32, 40],
            [30, 60],
            [40, 80],
            [60, 90],
            [90, 92],
            [130, 90],
            [170, 80],
            [200, 60],
            [220, 40],
            [240, 30],
        ],
        float,
    )
    path = BSplinePath(ctrl)
    profile = SpeedProfile(path, 0.5)

    def norm(g):
        d1 = path.first_derivative(min(max(g, path.gamma_min), path.gamma_max))
        return float(math.hypot(d1[0], d1[1]))

    names = ["drone", "v1", "v2", "v3"]
    line = Perimeter(tuple(names), math.inf, 3.0, 15.0)
    gammas = {name: -0.5 * k for k, name in enumerate(names)}  # 4 m apart, before the start
    coords = {}
    for name in names:
        c = EventTriggeredCoordinator(
            {j: 1.0 for j in names if j != name},
            profile,
            norm,
            ETCGains(max_correction_mps=0.5),
            gamma0=gammas[name],
        )
        c.set_perimeter(name, line)
        coords[name] = c
    arc = np.concatenate(([0.0], np.cumsum([norm(g) * 0.01 for g in np.arange(0, 11, 0.01)])))

    def metres(g):  # arc length from gamma 0 (before it, |C'| at the start carries on)
        return float(np.interp(g, np.arange(0, 11.01, 0.01)[: len(arc)], arc)) + min(g, 0) * norm(0)

    dt, t, closest, passed = 0.2, 0.0, math.inf, False
    while t < 300.0:
        speeds = _coordinate(coords, gammas, profile, t)
        for a, b in itertools.pairwise(names):
            gap = metres(gammas[a]) - metres(gammas[b])
            closest, passed = min(closest, gap), passed or gap < 0
        for name in names:
            gammas[name] += dt * speeds[name]
        t += dt
    gaps = [metres(gammas[a]) - metres(gammas[b]) for a, b in itertools.pairwise(names)]
    assert np.allclose(gaps, 15.0, atol=0.1), gaps
    assert not passed and closest >= 3.0


@pytest.mark.parametrize("a, b", [(40.0, 40.0), (70.0, 30.0)])
def test_the_perimeter_formation_spreads_evenly(a, b):
    """Four vehicles that start 1 segment apart (about 4 m) spread to P / 4 of arc each, on a
    circle and an ellipse; nobody comes closer than the minimum separation on the way."""
    ring = _ring(a, b)
    length = float(np.sum(np.hypot(*np.diff(np.vstack((ring, ring[:1])), axis=0).T)))
    n = round(length / 4.0)
    path = PeriodicBSplinePath(fit_periodic_bspline(ring, n).control_points)
    gammas, min_gap = _spread(path, 4, 1.0, 500.0)
    order = sorted(gammas.values(), key=lambda g: g % n)
    arcs = []
    for g0, g1 in zip(order, [*order[1:], order[0] + n], strict=True):
        lo, hi = g0 % n, g0 % n + ((g1 - g0) % n)
        gg = np.linspace(lo, hi, 400)
        arcs.append(float(np.sum(np.hypot(*np.diff(path.position(gg), axis=0).T))))
    # measured: within 0.011 m of P / 4; closest approach 3.65 m (the rule yields at 6 m)
    assert max(abs(s - length / 4) for s in arcs) < 0.1
    assert min_gap >= 3.4


def test_the_others_re_spread_when_one_drops_out():
    """Spread four on a 40 m circle, then one goes silent at 250 s: after the 25 s timeout
    the three left spread to P / 3 (measured within 0.01 m)."""
    ring = _ring(40.0, 40.0)
    length = float(np.sum(np.hypot(*np.diff(np.vstack((ring, ring[:1])), axis=0).T)))
    n = round(length / 4.0)
    path = PeriodicBSplinePath(fit_periodic_bspline(ring, n).control_points)
    gammas, min_gap = _spread(path, 4, 1.0, 600.0, drop_at=(250.0, "v1"))
    assert set(gammas) == {"v0", "v2", "v3"}
    order = sorted(gammas.values(), key=lambda g: g % n)
    gaps = [((g1 - g0) % n) for g0, g1 in zip(order, [*order[1:], order[0]], strict=True)]
    assert max(abs(g * length / n - length / 3) for g in gaps) < 0.3
    assert min_gap >= 3.4


def test_wrapped_differences():
    assert wrapped(0.7 * 10, 10) == pytest.approx(-3.0)
    assert wrapped(-0.7 * 10, 10) == pytest.approx(3.0)
    assert wrapped(0.2, 10) == pytest.approx(0.2)


def test_dispersant_on_a_circle_against_a_hand_computation():
    """A vessel 5 m outside a 30 m circle at 0.5 m/s (omega = 0.5 / 35 rad/s) with a 14 m
    swath reaches the edge within 7 m, i.e. +-phi with cos phi = (35^2 + 30^2 - 7^2) /
    (2 35 30); 99 % of the edge is sprayed when omega t + 2 phi = 0.99 * 2 pi."""
    ring = _ring(30.0, 30.0, 600)
    tracker = SprayTracker(DispersantConfig(enabled=True, spacing_m=0.5), ring)
    tracker.move(np.zeros((len(tracker.points), 2)), 1.0, ring)
    omega = 0.5 / 35.0  # [rad/s]
    dt, t = 0.1, 0.0
    while t < 500.0 and tracker.first_full_s is None:
        tracker.spray(t, dt, [(35 * math.cos(omega * t), 35 * math.sin(omega * t))], ring)
        t += dt
    phi = math.acos((35**2 + 30**2 - 7**2) / (2 * 35 * 30))
    expected = (0.99 * 2 * math.pi - 2 * phi) / omega  # 414.2 s
    assert tracker.first_full_s == pytest.approx(expected, abs=1.0)
    assert tracker.litres == pytest.approx(20.0 / 60.0 * tracker.first_full_s, rel=0.01)
    # 10 m out, beyond the 8 m band: nothing
    far = SprayTracker(DispersantConfig(enabled=True), ring)
    far.spray(1.0, 0.1, [(40.0, 0.0)], ring)
    assert far.sprayed_share() == 0.0 and far.largest_unsprayed_m() > 180.0


def test_closed_path_message_round_trip_and_refusals():
    pts = np.arange(24, dtype=float).reshape(12, 2)
    msg = ClosedPathUpdate(3, 12.5, 7, pts, (0.1, -0.2))
    back = decode(msg.encode())
    assert isinstance(back, ClosedPathUpdate) and back.epoch == 7
    np.testing.assert_array_equal(back.control_points, pts)
    with pytest.raises(MessageError):
        decode(msg.encode()[:-8])
    bad = ClosedPathUpdate(3, 12.5, 7, np.full((12, 2), np.nan)).encode()
    with pytest.raises(MessageError):
        decode(bad)


def _small_team(seed: int, duration_s: float):
    """encircle-team on the paper's 60 x 40 m spill with two vessels on station."""
    from encircle.config.builtins import encircle_team
    from encircle.config.scenario import Scenario

    data = encircle_team().model_dump(mode="json")
    data.update(seed=seed, duration_s=duration_s)
    data["spill"].update(length_m=60.0, width_m=40.0)
    data["vehicles"] = data["vehicles"][:3]
    data["vehicles"][1]["initial"].update(position=[55.0, 0.0], heading_deg=90.0)
    data["vehicles"][2]["initial"].update(position=[-55.0, 0.0], heading_deg=-90.0)
    names = [v["name"] for v in data["vehicles"]]
    data["coordination"]["edges"] = [[a, b] for i, a in enumerate(names) for b in names[i + 1 :]]
    data["vehicles"][0]["camera"]["render"]["mode"] = "geometry"  # a third faster
    return Scenario.model_validate(data)


@pytest.mark.parametrize("seed", [0, 1])
def test_team_closes_the_boundary_spreads_and_sprays(seed):
    """Measured (seeds 0 / 1; the run ends at full coverage): closed at 188 s / 232 s; the two
    vessels half a period apart (0.503, 0.502); closest 45.0 m / 43.4 m; 99 % of the edge
    sprayed at 419 s / 437 s, 1.17 / 1.09 x the bound switch + P / (N v). The stations moved
    with the vessels' current estimates until the switch: 0.7-1.7 m from 0.05 m/s east times
    the time on station."""
    from encircle.sim.engine import Simulation

    sim = Simulation(_small_team(seed, 650.0))
    result = sim.run()
    team = sim.mission.team
    assert team is not None and team.closed and 150.0 < team.closed_at_s < 280.0
    assert set(team.switched) == {a.name for a in sim.agents}
    n = team.boundary.path.period
    g1, g2 = (a.law.gamma for a in sim.agents[1:])
    assert abs(((g1 - g2) % n) / n - 0.5) < 0.02
    rec = result.encircling
    assert rec.min_vessel_separation_m >= 40.0  # measured 45.0 / 43.4 (stations far apart)
    for name, start in (("medusa1", (63.0, 0.0)), ("medusa2", (-63.0, 0.0))):
        centre, _ = team.stations[name]
        expected = np.array(start) + np.array([0.05 * team.switched[name], 0.0])  # the current
        assert np.hypot(*(centre - expected)) < 2.5
    d = rec.dispersant
    assert d["first_full_coverage_s"] is not None and d["coverage_over_bound"] <= 1.3


def _small_follow(seed: int, duration_s: float):
    """The small team following the drone (deploy: follow) in a line on one offset path, the
    paper's 5 m behind and outside, the drone at 0.5 m/s; the vessels start 12 m apart."""
    from encircle.config.scenario import Scenario

    data = _small_team(seed, duration_s).model_dump(mode="json")
    data["mission"]["speed_mps"] = 0.5
    data["mission"]["team"]["deploy"] = "follow"
    for k, vessel in enumerate(data["vehicles"][1:]):
        vessel["mu"] = [-5.0, 5.0, 0.0]
        vessel["initial"] = {"frame": "path", "position": [-12.0 * k, 0.0], "heading_deg": 0.0}
    return Scenario.model_validate(data)


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_a_following_team_switches_to_the_closed_path_apart(seed):
    """deploy: follow, the transition from the paper's formation to the spread one. Measured
    (seeds 0 / 1): closed at 419 s / 641 s; closest two vessels 5.59 m / 5.75 m (the one
    behind stops at the 3 m minimum plus the 2 m margin for position errors; without the
    margin: 3.96 / 4.52 m); 99 % sprayed at 673 s / 670 s, 1.14 / 0.83 x the bound (they
    spray while they follow, so they can beat the bound, which counts from the switch)."""
    from encircle.sim.engine import Simulation

    sim = Simulation(_small_follow(seed, 900.0))
    result = sim.run()
    team = sim.mission.team
    assert team is not None and team.closed
    assert set(team.switched) == {a.name for a in sim.agents}
    rec = result.encircling
    assert rec.min_vessel_separation_m >= 5.0
    d = rec.dispersant
    assert d["first_full_coverage_s"] is not None and d["coverage_over_bound"] <= 1.25


def _line_pair(position_at=None):
    """Vessel b behind a on an open straight path (gamma = metres along x), 0.5 m/s."""
    c = EventTriggeredCoordinator(
        {"a": 1.0},
        lambda g: (0.5, 0.0),
        lambda g: 1.0,
        ETCGains(max_correction_mps=0.5),
        gamma0=2.0,
        position_at=position_at,
    )
    c.set_perimeter("b", Perimeter(("a", "b"), math.inf, 3.0, 8.0))
    return c


@pytest.mark.parametrize(
    "own, expected_speed",
    [((9.5, 1.0), 0.0), ((5.0, 0.0), 0.5 * (5.0 - 3.0) / 3.0), ((2.0, 0.0), None)],
)
def test_separation_by_reported_positions(own, expected_speed):
    """b is 8 m of path behind a (its slot: the gap rule does not act), but b's navigation
    puts it off its path at ``own``: 1.1 m from where a says it is, it stops; 5 m from it,
    it slows to v_L (5 - 3) / 3; on its slot, 8 m away, the consensus alone acts (nothing
    to correct). a reported (6, 0) at gamma 6 and its estimate is now 10: carried along the
    path to (10, 0)."""
    c = _line_pair(position_at=lambda g: np.stack((g, 0.0 * g), axis=-1))
    c.on_message("a", 6.0, send_time=0.0, now=0.0, position=(6.0, 0.0))
    c.on_message("a", 10.0, send_time=0.0, now=0.0)  # a newer gamma, no position
    out = c.step(0.0, 2.0, 0.5, position=own)
    speed = 0.5 + out.v_coord
    if expected_speed is None:
        assert speed == pytest.approx(0.5, abs=1e-6)
        assert c.closest_m == pytest.approx(8.0)
    else:
        assert speed == pytest.approx(expected_speed, abs=1e-9)
    # without positions, gammas alone: b is on its slot and nothing slows it
    blind = _line_pair()
    blind.on_message("a", 10.0, send_time=0.0, now=0.0)
    assert 0.5 + blind.step(0.0, 2.0, 0.5).v_coord == pytest.approx(0.5, abs=1e-6)


def _uneven_circle(radius=30.0, n=40, squeeze=0.08):
    """A circle fitted with gammas that run unevenly round it (|C'| varies about 2:1)."""
    from encircle.planning.closed import fit_periodic_bspline

    theta = np.linspace(0.0, 2 * math.pi, 800, endpoint=False)
    pts = radius * np.column_stack((np.cos(theta), np.sin(theta)))
    gamma = n * (theta / (2 * math.pi) + squeeze * np.sin(theta))
    return PeriodicBSplinePath(fit_periodic_bspline(pts, n, 0.0, 1e-4, gamma=gamma).control_points)


def test_arc_length_shift_makes_gamma_proportional_to_length():
    """On the uneven circle (|C'| varies 3.0:1): gamma + shift(gamma) advances by n / P per
    metre of arc (measured within 2e-6 of the period); the mean shift is zero; refitted at the
    shifted gammas the curve's |C'| varies by 0.04 %."""
    from encircle.planning.closed import arc_length_shift, fit_periodic_bspline, unevenness

    path = _uneven_circle()
    n = path.period
    assert unevenness(path) == pytest.approx(3.02, abs=0.01)
    shift = arc_length_shift(path)
    g = np.linspace(0.0, n, 401)
    xy = path.position(g)[:, :2]
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))))
    u = g + shift(g)
    u[-1] = u[0] + n  # the seam: shift is periodic
    np.testing.assert_allclose((u - u[0]) / n, arc / arc[-1], atol=1e-5)
    assert abs(float(np.mean(shift(g[:-1])))) < 1e-6
    dense = np.linspace(0.0, n, 2000, endpoint=False)
    refit = fit_periodic_bspline(
        path.position(dense)[:, :2], int(n), 0.0, 1e-4, gamma=np.mod(dense + shift(dense), n)
    )
    assert unevenness(PeriodicBSplinePath(refit.control_points)) < 1.002


def test_gamma_shift_keeps_a_vehicle_where_it_was_on_the_curve():
    """A vehicle with gamma g on the uneven circle that receives the same circle evenly
    parameterised: mapped(g) is the new curve's gamma of the same point (measured within
    8.4 mm on a 30 m circle), for unwrapped gammas laps on too."""
    from encircle.planning.closed import gamma_shift

    old = _uneven_circle()
    even = _uneven_circle(squeeze=0.0)
    mapped = gamma_shift(old, even)
    n = old.period
    for g in (0.3, 7.9, 21.4, 39.6, 3 * n + 12.2):
        new = mapped(g)
        assert np.hypot(*(even.position(new)[:2] - old.position(g)[:2])) < 0.01
        assert abs(new - g) < n / 4  # unwrapped as it was
