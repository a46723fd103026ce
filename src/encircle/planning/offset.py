"""A vessel's own path at a set distance from the boundary (beyond the paper's eq. 67).

The paper puts a vessel at ``C(gamma) + R_T(gamma) mu`` (eq. 67): ``mu_y`` along the normal and
``mu_x`` along the tangent. On a bend of radius ``R`` that point lies ``sqrt(mu_x^2 + (R +-
mu_y)^2) -+ R`` from the curve, not ``mu_y``, and on the inside of a tight bend the offset path
loops. Here the vessel's path is the curve's normal offset by ``mu_y``, taken ``mu_x`` metres
of arc behind (or ahead), expressed in the same uniform B-spline basis and the same gamma as
the reference (so the team's gammas, the speed profile of eq. 70 and the coordination are
unchanged):

* offset points every ``1 / samples_per_segment`` of gamma: ``C(s + mu_x) + mu_y n``, with the
  arc length ``s`` and the left normal ``n`` of the reference;
* points that come closer than ``mu_y`` to another part of the curve (a bay narrower than the
  formation) are left out: the fit bridges the bay's mouth instead of looping into it;
* a regularised least-squares fit (eqs. 57-59's cost), smoothed more where the result bends
  tighter than the vessel's turning limit, ``min_radius_m`` or the vessel's own (a ragged edge
  must not make the vessel weave); with ``curvature_limit: constrain``, fitted with its
  curvature bounded instead (a QP, :mod:`encircle.planning.curvature`);
* like Algorithm 4 for the drone's path, a grown reference refits only from a few segments
  before where it changed, holding three control points there: the part of the path a vessel
  is on never jumps.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from typing import Literal

import numpy as np
from pydantic import Field
from scipy.ndimage import gaussian_filter1d
from scipy.optimize import isotonic_regression
from scipy.spatial import cKDTree
from shapely.geometry import LineString, Polygon

from encircle.geometry.paths import BSplinePath
from encircle.planning.curvature import REFINE, TOLERANCE, check_gammas, fit_bspline_limited
from encircle.planning.fitting import fit_bspline
from encircle.planning.keepout import KeepOut
from encircle.schema import Settings


class FormationConfig(Settings):
    """How the vessels' paths are made from the planned path (the scenario's
    ``mission.formation``)."""

    kind: Literal["offset", "paper"] = Field(
        "offset",
        description="offset: each vessel at its distance mu_y from the planned path along the "
        "normal, mu_x of arc behind, smoothed (beyond the paper); paper: eq. 67",
    )
    min_radius_m: float = Field(
        4.0,
        gt=0,
        description="the tightest bend of a vessel's path [m] (or the vessel's own turning "
        "radius, limits.turning_radius_m, where that is wider)",
    )
    curvature_limit: Literal["smooth", "constrain"] = Field(
        "smooth",
        description="an offset path bending tighter than its limit: smooth (beta raised, up "
        "to four times, until it is within) or constrain (fitted with its curvature bounded, "
        "a QP, issue 16, the better of the two kept when the QP cannot meet the limit; "
        "experimental)",
    )
    targets: Literal["auto", "normal", "closed"] = Field(
        "auto",
        description="where the offset path's targets lie: normal (the normal offset, bays "
        "narrower than the formation left out), closed (on the normal offset closed by a "
        "disc of 2 x min_radius_m, spread evenly in gamma and eased in from the old path "
        "at a refit; beyond the paper) or auto (closed with curvature_limit: constrain, "
        "normal otherwise). Closed under the smoothing rule measured worse than normal on 36 "
        "hard corpus missions (vessel offset-error p95 +0.23 m paired, boundary lost 1117 -> "
        "1782 s; docs/results.md, session 21)",
    )
    smoothing: float = Field(
        0.05, ge=0, description="weight of int |p''|^2 in the offset path's fit (eq. 58's beta)"
    )
    samples_per_segment: int = Field(
        8, ge=2, le=64, description="offset points per spline segment of the reference"
    )
    keep_out_margin_m: float = Field(
        3.0,
        ge=0,
        le=100,
        description="a vessel's path keeps this much more than its keep_out_m from charted "
        "obstacles, for its navigation and tracking errors [m] (4.3 sigma of the realistic "
        "profile's 0.7 m GNSS bias per axis; with 2.5 m one encircle-harbour seed of 20 came "
        "within 2.67 m of a 3 m keep-out, docs/results.md)",
    )


def _closed_targets(config: FormationConfig) -> bool:
    return config.targets == "closed" or (
        config.targets == "auto" and config.curvature_limit == "constrain"
    )


def offset_points(
    reference: BSplinePath,
    gamma: np.ndarray,
    distance_m: float,
    lag_m: float,
    lo: float,
    feet: bool = False,
    straight_ends: bool = False,
    clearance: float = 0.8,
    sampled: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    local_m: float | None = None,
):
    """Offset points (N, 2) at ``gamma``: the reference ``lag_m`` of arc away, ``distance_m``
    along its left normal; NaN where that lands closer than ``clearance`` x ``distance_m`` to
    the reference (a bay too narrow for the formation, or the swallowtail the normal offset
    of a bend tighter than ``distance_m`` folds into). With ``feet``: ``(points, the
    reference's points they stand off from)``. ``sampled``: ``_dense_reference(reference,
    lo)``, when the caller has it. ``local_m``: only the reference within this much arc of a
    point's foot counts (the swallowtail, not a bay): for a search pattern, whose later loops
    pass close to its earlier ones and are not a narrow bay."""
    dense, p, d1 = _dense_reference(reference, lo) if sampled is None else sampled
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))))
    s_at = np.interp(gamma, dense, s) + lag_m
    tx = np.interp(s_at, s, d1[:, 0])
    ty = np.interp(s_at, s, d1[:, 1])
    norm = np.maximum(np.hypot(tx, ty), 1e-9)
    # with ``straight_ends``, beyond the reference's ends (a vessel lag_m behind the start
    # of a new path) the reference goes on straight along its end tangent: clamped to the
    # end point, the first lag_m of the path's gammas all stand on one point and the fit
    # turns there in a cusp (hundreds of times the vessel's limit, which the curvature QP
    # then fought; issue 16). Only with the curvature constrained: by the default rule, on
    # the 36 hard missions, it gave lost 1117 -> 1279 s and drone p95 p90 9.45 -> 13.09 m
    beyond = np.clip(s_at, s[0], s[-1])
    ahead = (s_at - beyond) if straight_ends else np.zeros_like(s_at)
    x = np.interp(beyond, s, p[:, 0]) + ahead * tx / norm
    y = np.interp(beyond, s, p[:, 1]) + ahead * ty / norm
    out = np.column_stack((x - distance_m * ty / norm, y + distance_m * tx / norm))
    if distance_m != 0.0 and clearance > 0.0:
        radius = clearance * abs(distance_m)
        if local_m is None:
            near, _ = cKDTree(p).query(out)
            out[near < radius] = np.nan
        else:
            # every (target, reference sample) pair within the radius, in one array
            hits = cKDTree(p).query_ball_point(out, radius)
            counts = np.fromiter(map(len, hits), dtype=int, count=len(hits))
            owner = np.repeat(np.arange(len(hits)), counts)
            sample = np.concatenate(hits).astype(int) if counts.sum() else owner
            foot_s = np.clip(s_at, s[0], s[-1])
            local = np.abs(s[sample] - foot_s[owner]) <= local_m
            out[np.unique(owner[local])] = np.nan
    return (out, np.column_stack((x, y))) if feet else out


def _dense_reference(reference: BSplinePath, lo: float):
    """The reference from 4 gammas before ``lo`` to its end, 24 samples a gamma: ``(gammas,
    points, first derivatives)``."""
    hi = reference.gamma_max
    start = max(reference.gamma_min, lo - 4.0)
    dense = np.linspace(start, hi, max(16, int(24 * (hi - start)) + 1))
    p, d1 = reference.derivatives(dense, 1)
    return dense, p, d1


#: on a search pattern, the reference within this many offset distances of arc of a target's
#: foot is checked for clearance (its own bends; the pattern's other legs and loops are not)
SEARCH_CLEARANCE_ARCS = 4.0
#: with the curvature constrained, the offset targets advance along their curve at no less
#: than this fraction of their median rate per unit of gamma (see level_set_targets)
SPREAD_FLOOR = 0.7
#: and their rate is smoothed over this much gamma (a Gaussian's sigma)
SPREAD_SMOOTHING = 2.0
#: a refit's first this many gammas of targets ease from the old path onto the new
EASE_IN = 3.0
#: the closing's radius, over the vessel's limit: a fit through targets on an arc at the
#: limit itself overshoots it (1.4 x on 001-fractal seed 0); with 2 rather than 1.5 the 18
#: creased and crescent missions refused 72 plans against 447 (docs/results.md, session 20)
CLOSING_MARGIN = 2.0


def level_set_targets(
    reference: BSplinePath,
    gamma: np.ndarray,
    distance_m: float,
    lag_m: float,
    lo: float,
    radius_m: float,
    start: tuple[np.ndarray, float] | None = None,
    drift_per_m=(0.0, 0.0),
) -> tuple[np.ndarray, np.ndarray]:
    """Offset targets at ``gamma`` on a curve that bends no tighter than ``radius_m`` (where
    ``|distance_m| >= radius_m``), advancing evenly in gamma: ``(points, their feet on the
    reference)``. For ``curvature_limit: constrain``.

    The normal offset at ``distance_m`` is the edge of the reference's buffer by
    ``|distance_m|``; its convex corners are arcs of radius ``|distance_m|``, its concave ones
    (a bend tighter than ``|distance_m|`` on the vessel's side, where the normal offset folds
    into a swallowtail, or a bay's mouth) are sharp. Buffered on by ``radius_m`` and back
    (a morphological closing), those become arcs of ``radius_m`` and bays narrower than
    ``2 (|distance_m| + radius_m)`` are closed: a vessel that keeps its distance from both
    shores and turns no tighter than its limit cannot turn round in one (it crosses the
    mouth, farther than ``distance_m`` from the shore there). The normal offset
    points (``offset_points``) are projected onto that curve; their arc length along it
    sigma(gamma) is then replaced by the monotone sigma~ nearest in least squares with a slope
    of at least ``SPREAD_FLOOR`` times the median (an isotonic regression of sigma - f gamma,
    SciPy's PAVA), the first gamma held at ``start`` (where the refit's held points put the path's
    start, and its speed there), and its rate smoothed by a Gaussian over
    ``SPREAD_SMOOTHING`` of gamma. The closing's radius is ``CLOSING_MARGIN`` x
    ``radius_m``: targets on an arc at the limit itself, a fit overshoots. A reference that
    crosses itself keeps the plain normal offset.
    Sharing the reference's gamma, the targets bunch on the inside of bends (a rate of 1 - d /
    R of the reference's) and the closing crosses a bay in a few metres over a whole gamma: a
    fit through them must nearly stop, and it loops (a median of 525 x the vessel's limit on
    004-ragged-396m, issue 16). Spread, the vessel runs a little ahead of or behind its
    gamma's foot round a bend, and its distance to the edge, which the formation keeps, is
    unchanged on an edge that stays put. On a drifting one it is not: the drone, at the
    same gamma on the reference, passed a target's foot ``lead`` metres of arc earlier, and
    the vessel finds the edge there moved by the drift over that time, where its trailing
    shift (the caller's) allows for ``-lag_m`` metres. ``drift_per_m`` (the drift over the
    travel speed, metres per metre of arc) moves each target and its foot by ``drift_per_m
    x (lead + lag_m)``. Round a sharp bend on the vessel's side the spread put the vessel
    13 m ahead of the drone where it should trail by 5 m, and on an edge drifting at 0.17
    m/s it ran on the edge itself, 5 m off its offset, for a minute (016-lobed-272m seed 1).
    The held ``start`` is taken back by its own such move before it is located."""
    d = abs(float(distance_m))

    def plain() -> tuple[np.ndarray, np.ndarray]:  # the fallback: the normal offset
        return offset_points(reference, gamma, distance_m, lag_m, lo, True, True)

    if d == 0.0 or len(gamma) < 2:
        return plain()
    sampled = _dense_reference(reference, lo)
    _, p, d1 = sampled
    # straight on beyond the ends (as offset_points does) as far as a target lies beyond them
    # (a vessel lag_m behind or ahead of the drone), and 1 m more. Longer, the line can cross
    # the reference elsewhere: 38 m back from a new path's start it ran into the path's own
    # far end, the closing filled the water between, and the vessel was sent round that
    # (offset error p95 52 m on 001-ragged-134m seed 2)
    ends = []
    for point, tangent, sign in ((p[0], d1[0], -1.0), (p[-1], d1[-1], 1.0)):
        unit = tangent / max(float(np.hypot(*tangent)), 1e-9)
        ends.append(point + sign * (max(sign * lag_m, 0.0) + 1.0) * unit)
    line = LineString(np.vstack((ends[0], p, ends[1])))
    if not line.is_simple:
        # a reference that crosses itself (the drone's plan looped at a crescent's horn) has
        # no one side: the plain offset is kept (on 003-crescent-431m seed 1 the closed
        # targets followed the loop's far side and the vessel's error reached 52 m)
        return plain()
    region = _closed_region(line, d, CLOSING_MARGIN * radius_m)
    # the edge on the vessel's side: the longest run of any of the region's rings (a path
    # round most of a small spill encloses a hole on the spill's side, 294 m^2 on
    # 005-fractal-195m; a vessel on the spill's side follows a hole's ring)
    polygons = list(getattr(region, "geoms", [region]))
    rings = [r for q in polygons if isinstance(q, Polygon) for r in (q.exterior, *q.interiors)]
    tree = cKDTree(p)
    runs = [_vessel_side(np.asarray(r.coords)[:-1], tree, d1, distance_m) for r in rings]
    found = [r for r in runs if r is not None]
    if not found:
        return plain()
    side = max(found, key=lambda r: float(np.hypot(*np.diff(r, axis=0).T).sum()))
    raw, _ = offset_points(reference, gamma, distance_m, lag_m, lo, True, True, 0.0, sampled)
    ring = _Ring(side)
    along = ring.locate(raw)
    if np.median(np.diff(along)) < 0.0:  # the edge runs against gamma
        ring = _Ring(side[::-1])
        along = ring.length - along
    length = ring.length
    drift = np.asarray(drift_per_m, dtype=float)
    moves = bool(np.any(drift != 0.0))
    if moves:
        # a point at ``sigma`` along the ring stands where the normal offset of gamma*
        # does (the first gamma whose raw point reaches it): its foot is lag_m of arc from
        # gamma*'s point on the reference, so the drone, at gamma, passed it s(gamma) -
        # s(gamma*) - lag_m of arc earlier, and the caller's shift allows -lag_m of it
        reached = np.maximum.accumulate(along)
        arc = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))))

        def s_of(g: np.ndarray) -> np.ndarray:
            return np.asarray(np.interp(g, sampled[0], arc), dtype=float)

        def late(g: np.ndarray, sigma: np.ndarray, near: np.ndarray) -> np.ndarray:
            """The move of the points at ``sigma`` on the ring for gammas ``g``, where they
            stand on the normal offset (at ``distance_m`` from the reference, to 10 %), and
            interpolated in gamma between those elsewhere: on a closing's arc or across a
            bay's mouth no normal offset point is near (the raw points of a whole closed
            bay project onto its mouth), and gamma* is meaningless. ``near``: their
            distances to the reference."""
            ahead = s_of(g) - s_of(np.interp(sigma, reached, gamma))
            on = np.abs(near - d) <= 0.1 * d
            if not on.any():
                return np.zeros((len(g), 2))
            spread_ahead = np.asarray(np.interp(g, g[on], ahead[on]), dtype=float)
            return spread_ahead[:, None] * drift[None, :]

    weights = np.ones(len(gamma))
    if start is not None:
        # the refit's held points fix the path's start, its speed and its turn: the first
        # gamma of targets runs from there at the held speed, so that the fit does not turn
        # back to meet them (a loop at the window's start, hundreds of x the limit)
        position, speed = start
        position = np.asarray(position, dtype=float).reshape(1, 2)
        if moves:  # where its targets would have it before their move
            sigma = ring.locate(position)
            position = position - late(gamma[:1], sigma, tree.query(ring.at(sigma))[0])
        held = float(ring.locate(position)[0])
        first = gamma - gamma[0] <= 1.0
        along[first] = held + speed * (gamma[first] - gamma[0])
        weights[first] = 1e6
    rate = np.diff(along) / np.maximum(np.diff(gamma), 1e-12)
    f = SPREAD_FLOOR * max(float(np.median(rate)), 0.0)
    spread = isotonic_regression(along - f * gamma, weights=weights).x + f * gamma
    # the rate made smooth over SPREAD_SMOOTHING of gamma (a jump in it, from the floor to
    # a straight run, made the fit wiggle at 2-3 x the limit)
    step = np.diff(spread)
    width = SPREAD_SMOOTHING / float(np.median(np.diff(gamma)))
    smooth = gaussian_filter1d(step, width, mode="nearest")
    spread = spread[0] + np.concatenate(([0.0], np.cumsum(smooth)))
    sigma = np.clip(spread, 0.0, length)
    out = ring.at(sigma)
    near, nearest = tree.query(out)
    if not moves:
        return out, p[nearest]
    move = late(gamma, sigma, near)
    return out + move, p[nearest] + move


#: the reference's polyline is simplified to this before the closing [m], and the closing's
#: arcs have this many segments a quarter turn: each vertex of the 24-a-gamma polyline made
#: a join, and the buffers and the edge's side test took 2.8 of a build's 4.9 ms (median,
#: 004-ragged-396m seed 0); the targets move by 9 mm (median, 11 mm p95) against the
#: polyline as sampled and 64 segments
SIMPLIFY_M = 0.005
QUAD_SEGS = 32


def _closed_region(line: LineString, distance_m: float, closing_m: float):
    """The buffer of ``line`` by ``distance_m`` closed by a disc of ``closing_m``."""
    line = line.simplify(SIMPLIFY_M)
    region = line.buffer(distance_m + closing_m, quad_segs=QUAD_SEGS)
    return region.buffer(-closing_m, quad_segs=QUAD_SEGS)


def _vessel_side(
    ring: np.ndarray, tree: cKDTree, d1: np.ndarray, distance_m: float
) -> np.ndarray | None:
    """The part of the closed region's edge ``ring`` (vertices, not repeated) on the vessel's
    side of the reference (a k-d tree of its points, their tangents ``d1``): the longest run
    of vertices left of it for ``distance_m`` > 0, right for < 0, as an open polyline; None
    without one. The edge
    runs round both sides, and a normal offset point thrown across the reference by a bend
    tighter than ``distance_m`` projected onto the far side: the spread then pooled, and the
    vessel's path looped (005-fractal-195m seed 0)."""
    _, j = tree.query(ring)
    p = tree.data
    cross = d1[j, 0] * (ring[:, 1] - p[j, 1]) - d1[j, 1] * (ring[:, 0] - p[j, 0])
    ours = np.sign(distance_m) * cross > 0.0
    if not ours.any():
        return None
    if ours.all():  # a ring all on our side (round a path that nearly closes): cut it
        # where its nearest reference point jumps (across the gap between the path's ends)
        k = int(np.argmax(np.abs(np.diff(np.append(j, j[0]))))) + 1
        return np.roll(ring, -k, axis=0)
    start = int(np.flatnonzero(~ours)[0])  # roll so that no run wraps round the end
    ours, ring = np.roll(ours, -start), np.roll(ring, -start, axis=0)
    edges = np.diff(np.concatenate(([0], ours.astype(int), [0])))
    begins, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    k = int(np.argmax(ends - begins))
    run = ring[begins[k] : ends[k]]
    return run if len(run) >= 2 else None


class _Ring:
    """A polyline's arc-length coordinates: where points project onto it, and the
    points at given arc lengths (shapely's line_locate_point took 0.1 ms a point on a
    2000-vertex ring, 19 ms a refit; here the nearest vertices from a k-d tree, then the
    exact foot on the segments either side, as the vertices lie 0.2-0.4 m apart)."""

    def __init__(self, xy: np.ndarray) -> None:
        self.xy = np.asarray(xy, dtype=float)[:, :2]
        seg = np.diff(self.xy, axis=0)
        self.seg = seg
        self.seg_len = np.hypot(*seg.T)
        self.cum = np.concatenate(([0.0], np.cumsum(self.seg_len)))
        self.length = float(self.cum[-1])
        self.tree = cKDTree(self.xy[:-1])

    def locate(self, points: np.ndarray) -> np.ndarray:
        """The arc length of each point's foot on the ring (of the nearest of the segments
        before and after each of its four nearest vertices)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        n = len(self.seg)
        _, idx = self.tree.query(pts, k=min(4, n))
        idx = np.atleast_2d(idx).reshape(len(pts), -1)
        idx = np.minimum(idx, n - 1)
        cand = np.concatenate((np.maximum(idx - 1, 0), idx), axis=1)  # segment indices
        a, d = self.xy[cand], self.seg[cand]
        den = np.maximum(np.einsum("pkd,pkd->pk", d, d), 1e-18)
        t = np.clip(np.einsum("pkd,pkd->pk", pts[:, None, :] - a, d) / den, 0.0, 1.0)
        foot = a + t[..., None] * d
        best = np.argmin(np.sum((foot - pts[:, None, :]) ** 2, axis=2), axis=1)
        rows = np.arange(len(pts))
        k = cand[rows, best]
        return self.cum[k] + t[rows, best] * self.seg_len[k]

    def at(self, s: np.ndarray) -> np.ndarray:
        """The ring's points at arc lengths ``s`` (in [0, length])."""
        return np.column_stack([np.interp(s, self.cum, self.xy[:, k]) for k in range(2)])


class OffsetPathBuilder:
    """Builds (and grows) one vessel's offset path from the planned reference path."""

    def __init__(
        self,
        distance_m: float,
        lag_m: float,
        config: FormationConfig,
        turning_radius_m: float = 0.0,
    ) -> None:
        self.distance_m = float(distance_m)
        self.lag_m = float(lag_m)
        self.config = config
        #: the tightest bend of this vessel's path [m]: the formation's, or the vessel's own
        #: turning radius where that is wider
        self.min_radius_m = max(config.min_radius_m, float(turning_radius_m))
        self._reference: np.ndarray | None = None  # the last reference's control points
        self._reference_offset = 0
        self._points: np.ndarray | None = None  # our control points, aligned with them
        #: charted obstacles to keep clear of (planning/keepout.py); None: open water
        self.keep_out: KeepOut | None = None
        #: refits refused as bending tighter than the limit where the old path did not
        self.refused = 0
        #: each build's wall time [ms] (the latency of the vessel's offset path, issue 16),
        #: and of its fit alone (the closed form and its smoothing, or the curvature QP,
        #: and the keep-out's refits; not the targets)
        self.build_ms: list[float] = []
        self.fit_ms: list[float] = []

    def build(
        self,
        reference: BSplinePath,
        shift_m=(0.0, 0.0),
        boundary: bool = True,
        drift_per_m=(0.0, 0.0),
    ) -> BSplinePath:
        """The offset path of ``reference``, moved by ``shift_m`` (e.g. the spill's drift over
        the time the vessel trails the drone). ``boundary``: the reference runs along the
        spill's edge (not a search pattern), so the closed targets apply. ``drift_per_m``:
        the drift over the travel speed, for the closed targets that run ahead of or behind
        their foot (``level_set_targets``). Its wall time goes to ``build_ms``."""
        t0 = time.perf_counter()
        try:
            return self._build(reference, shift_m, boundary, drift_per_m)
        finally:
            self.build_ms.append(1e3 * (time.perf_counter() - t0))

    def _build(
        self, reference: BSplinePath, shift_m, boundary: bool, drift_per_m=(0.0, 0.0)
    ) -> BSplinePath:
        ref = reference.control_points
        offset = reference.gamma_offset
        k_fit, held = self._refit_from(ref, offset)
        step = 1.0 / self.config.samples_per_segment
        gamma = np.arange(k_fit, reference.gamma_max + 1e-9, step)
        closed = boundary and _closed_targets(self.config)  # see level_set_targets
        shift = np.asarray(shift_m, dtype=float)
        if closed:  # the held points' start, where the unshifted targets would have it
            start = None
            if held is not None:
                at = (held[0] + 4.0 * held[1] + held[2]) / 6.0 - shift
                start = (at, float(np.hypot(*(held[2] - held[0]))) / 2.0)
            target, feet = level_set_targets(
                reference,
                gamma,
                self.distance_m,
                self.lag_m,
                k_fit,
                self.min_radius_m,
                start,
                drift_per_m,
            )
        else:
            # a search pattern's later loops are no bay: only its own bends count there
            # (the whole pattern counted, the targets of 4 missions in the corpus of 120 were
            # 72 % NaN, and the fit's straight extrapolation put a vessel's start up to 292 m
            # from the drone's, outside the operating area)
            local = None if boundary else SEARCH_CLEARANCE_ARCS * abs(self.distance_m)
            # behind the reference's start, on along its start tangent with the curvature
            # constrained, as the closed targets are: clamped to the start, a search
            # pattern's first gammas of targets stood on one point and every fit turned
            # there in a cusp (up to 6e24 x the vessel's limit at the start of 4 of 11
            # corpus missions), which the QP then fought for seconds
            straight = self.config.curvature_limit == "constrain"
            target, feet = offset_points(
                reference, gamma, self.distance_m, self.lag_m, k_fit, True, straight, local_m=local
            )
        target, feet = target + shift, feet + shift
        if closed and held is not None and self._points is not None:
            target = self._ease_in(target, gamma, k_fit, offset)
        keep = np.isfinite(target).all(axis=1)
        n_control = len(ref) - (k_fit - offset)
        target, g_fit, feet = target[keep], gamma[keep] - k_fit, feet[keep]
        t0 = time.perf_counter()
        control = self._fit_clear(target, g_fit, n_control, held, feet)
        self.fit_ms.append(1e3 * (time.perf_counter() - t0))
        kept = k_fit - offset if held is not None and self._points is not None else 0
        if held is not None and self._points is not None and self._keeps_old(control, kept):
            self.refused += 1  # the old path's reference stays: the next build refits more
            return BSplinePath(self._grown(ref, target, g_fit, feet, kept), offset)
        before = self._points[:kept] if self._points is not None else np.zeros((0, 2))
        self._points = np.vstack((before, control))
        self._reference, self._reference_offset = ref.copy(), offset
        return BSplinePath(self._points, offset)

    def _ease_in(
        self, target: np.ndarray, gamma: np.ndarray, k_fit: int, offset: int
    ) -> np.ndarray:
        """The targets of the first ``EASE_IN`` gammas of a refit moved onto the old path and
        eased (a smoothstep) onto the new: the held points fix the path's start, speed and
        turn, and a new reference or a new drift estimate puts the new targets tens of
        centimetres off it, which a fit held there must bend to meet (1.5 x the limit at the
        window's start, refit after refit, on 001-fractal seed 0)."""
        assert self._points is not None
        old = BSplinePath(self._points, offset)
        u = np.clip((gamma - k_fit) / EASE_IN, 0.0, 1.0)
        weight = 1.0 - u * u * (3.0 - 2.0 * u)
        near = (weight > 0.0) & (gamma <= old.gamma_max)
        out = target.copy()
        w = weight[near, None]
        out[near] = w * old.position(gamma[near])[:, :2] + (1.0 - w) * target[near]
        return out

    def _fit_clear(
        self,
        target: np.ndarray,
        g_fit: np.ndarray,
        n_control: int,
        held: np.ndarray | None,
        feet: np.ndarray,
    ) -> np.ndarray:
        """The fit (``_fit``), refitted clear of charted obstacles when there are any."""
        if self.keep_out is None:
            return self._fit(target, g_fit, n_control, held)
        fine = np.arange(0.0, n_control - 3 + 1e-9, 1.0 / 24)
        nearest = np.clip(np.searchsorted(g_fit, fine), 0, max(len(g_fit) - 1, 0))

        def check(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return BSplinePath(c).position(fine)[:, :2], nearest

        return self.keep_out.refit(
            lambda pts: self._fit(pts, g_fit, n_control, held),
            target,
            check,
            feet if self.distance_m != 0.0 else None,
        )

    def _grown(
        self, ref: np.ndarray, target: np.ndarray, g_fit: np.ndarray, feet: np.ndarray, kept: int
    ) -> np.ndarray:
        """The old path kept, and grown from its end to the new reference's (refitted there
        holding its last three points, as Algorithm 4 grows a path): kept alone, it stopped
        where the old reference did, the vessel ran out of path while the drone's grew, and
        eq. 43 held the drone back to it (010-elongated-407m seed 1 under constrain: 39
        refits refused, the pair at 0.14 m/s along the path for 700 s). The new reference's
        control points past the old one's end join the old reference's, so that the next
        build still refits the refused stretch. The grown part is taken whatever it bends:
        there is no other path there, and a later refit is then refused no more."""
        assert self._points is not None and self._reference is not None
        points = self._points
        n_old = len(points)
        if len(ref) <= n_old:
            return points
        start = n_old - 3 - kept  # the first held point, in the refit's local gamma
        mine = g_fit >= start
        if not mine.any():
            return points
        n_control = len(ref) - n_old + 3
        control = self._fit_clear(
            target[mine], g_fit[mine] - start, n_control, points[-3:], feet[mine]
        )
        self._points = np.vstack((points, control[3:]))
        self._reference = np.vstack((self._reference, ref[n_old:]))
        return self._points

    def _keeps_old(self, control: np.ndarray, kept: int) -> bool:
        """With ``curvature_limit: constrain``, a refit that bends tighter than the vessel's
        limit (the QP and the smoothing could not meet it) is refused when the old path, from
        the same held points on, does not: the vessel stays on the path it can follow."""
        if self.config.curvature_limit != "constrain" or self._points is None:
            return False
        limit = (1.0 + TOLERANCE) / self.min_radius_m
        if _max_curvature(control) <= limit:
            return False
        old = self._points[kept:]
        return len(old) >= 4 and _max_curvature(old) <= limit

    def _refit_from(self, ref: np.ndarray, offset: int) -> tuple[int, np.ndarray | None]:
        """The first control index to refit (global) and the three points held there."""
        old, points = self._reference, self._points
        if old is None or points is None or offset < self._reference_offset:
            return offset, None
        drop = offset - self._reference_offset  # points dropped from the front since
        old, points = old[drop:], points[drop:]
        # both trimmed, and the offset moved on with them: after a refused refit (which
        # keeps them), trimming the points alone dropped them again at the next build and
        # the path slid along gamma by as many control points (010-elongated-407m seed 1
        # under constrain: the vessel's gamma jumped 31 -> 52, 38.7 m off its path)
        self._points, self._reference, self._reference_offset = points, old, offset
        n = min(len(old), len(ref))
        changed = np.flatnonzero(np.any(old[:n] != ref[:n], axis=1))
        first = int(changed[0]) if len(changed) else n
        local = first - 4
        if local < 0 or local + 3 > len(points):
            return offset, None
        return offset + local, points[local : local + 3].copy()

    def _fit(
        self, target: np.ndarray, gamma: np.ndarray, n_control: int, held: np.ndarray | None
    ) -> np.ndarray:
        """The offset path's control points through ``target``; under ``constrain``
        remembered for the last ``FIT_MEMORY`` inputs (see ``_FITS``)."""
        if self.config.curvature_limit != "constrain":
            return self._fit_new(target, gamma, n_control, held)
        key = (
            fit_bspline_limited,  # the fitters are part of the key (a test may replace them)
            fit_bspline,
            target.shape,
            target.tobytes(),
            gamma.tobytes(),
            n_control,
            None if held is None else held.tobytes(),
            self.config.smoothing,
            self.min_radius_m,
        )
        known = _FITS.get(key)
        if known is None:
            known = _FITS[key] = self._fit_new(target, gamma, n_control, held)
            if len(_FITS) > FIT_MEMORY:
                _FITS.popitem(last=False)
        else:
            _FITS.move_to_end(key)
        return known.copy()

    def _fit_new(
        self, target: np.ndarray, gamma: np.ndarray, n_control: int, held: np.ndarray | None
    ) -> np.ndarray:
        cfg = self.config
        beta = cfg.smoothing
        limited, limited_worst = None, math.inf
        if cfg.curvature_limit == "constrain":
            # the fit with its curvature bounded by the vessel's turning limit (a QP, issue
            # 16); when it cannot meet it (the held points bend tighter), the smoothed fit
            # below is tried and the one that bends less is kept
            limited = fit_bspline_limited(
                target,
                n_control,
                0.0,
                beta,
                1.0 / self.min_radius_m,
                fixed=held,
                gamma=gamma,
                per_segment=12,
            )
            # met on the QP's grid, and checked where each segment is slowest too: the QP's
            # fit of a drifting search pattern met its grid with a cusp between two samples
            # (paper-encircle seed 0: 1.2e13 x the vessel's limit), and was kept
            limited_worst = _max_curvature(limited.fit.control_points)
            if limited.met and limited_worst <= (1.0 + TOLERANCE) / self.min_radius_m:
                return limited.fit.control_points
        control, worst = None, math.inf
        g = check_gammas(n_control, 12)
        for _ in range(4):  # smooth more until no bend is tighter than min_radius_m
            fit = fit_bspline(target, n_control, 0.0, beta, fixed=held, gamma=gamma)
            control = fit.control_points
            curvature = np.abs(BSplinePath(control).curvature(g))
            if not np.all(np.isfinite(curvature)):
                worst = math.inf
                break
            worst = float(curvature.max())
            if worst <= 1.0 / self.min_radius_m:
                break
            beta = max(4.0 * beta, 0.05)
        assert control is not None
        if limited is not None and limited_worst < _max_curvature(control):
            return limited.fit.control_points
        return control


#: the constrained fits of this process's last ``FIT_MEMORY`` distinct inputs: a pure function
#: of them, and a drifting search pattern's (about 500 control points) takes 0.3-2 s; every
#: mission of a scenario and seed starts with the same one (a sweep over gains, the tests:
#: with constrain as the default the suite took 908 s against 560)
FIT_MEMORY = 8
_FITS: OrderedDict[tuple, np.ndarray] = OrderedDict()


def _max_curvature(control: np.ndarray) -> float:
    """The largest |kappa| of a spline's control points [1/m]: on the curvature QP's check
    grid (12 x REFINE samples per segment) and where each segment's speed |C'| is least (a
    cusp, |C'| -> 0, can sit between two samples: found at 1.2e7 x a vessel's limit between
    samples 1/48 of a segment apart on 003-crescent-431m seed 1); inf when not finite."""
    g = np.concatenate((check_gammas(len(control), 12 * REFINE), _slowest(control)))
    kappa = np.abs(BSplinePath(control).curvature(g))
    return float(kappa.max()) if np.all(np.isfinite(kappa)) else math.inf


def _slowest(control: np.ndarray) -> np.ndarray:
    """Where on each segment of a uniform cubic B-spline |C'|^2 is stationary: with C'(t) =
    A t^2 + B t + C on segment i (t in [0, 1]; A = (-P0 + 3 P1 - 3 P2 + P3) / 2, B = P0 - 2 P1
    + P2, C = (P2 - P0) / 2 from the basis of eq. 6), the real roots in [0, 1] of the cubic
    d|C'|^2/dt = 4 |A|^2 t^3 + 6 A.B t^2 + 2 (|B|^2 + 2 A.C) t + 2 B.C, as gammas."""
    p = np.asarray(control, dtype=float)
    p0, p1, p2, p3 = p[:-3], p[1:-2], p[2:-1], p[3:]
    a = 0.5 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3)
    b = p0 - 2.0 * p1 + p2
    c = 0.5 * (p2 - p0)
    coeffs = np.column_stack(
        (
            4.0 * np.einsum("ij,ij->i", a, a),
            6.0 * np.einsum("ij,ij->i", a, b),
            2.0 * (np.einsum("ij,ij->i", b, b) + 2.0 * np.einsum("ij,ij->i", a, c)),
            2.0 * np.einsum("ij,ij->i", b, c),
        )
    )
    # every segment's cubic at once, as np.roots finds them (the eigenvalues of its companion
    # matrix); a segment with a zero coefficient (a lower degree, or a root at 0) by np.roots
    full = np.all(coeffs != 0.0, axis=1)
    companion = np.zeros((int(full.sum()), 3, 3))
    companion[:, 0, :] = -coeffs[full, 1:] / coeffs[full, :1]
    companion[:, 1, 0] = companion[:, 2, 1] = 1.0
    roots = np.full((len(coeffs), 3), np.nan, dtype=complex)
    roots[full] = np.linalg.eigvals(companion) if len(companion) else roots[full]
    for i in np.flatnonzero(~full):
        r = np.roots(np.trim_zeros(coeffs[i], "f")) if coeffs[i].any() else np.zeros(0)
        roots[i, : len(r)] = r
    real = (np.abs(roots.imag) < 1e-9) & (roots.real >= 0.0) & (roots.real <= 1.0)
    segment = np.broadcast_to(np.arange(len(coeffs))[:, None], roots.shape)
    return segment[real] + roots.real[real]
