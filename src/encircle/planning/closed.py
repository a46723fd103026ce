"""The closed boundary (issue 17): once the drone has gone round the spill, its growing
spline becomes a periodic cubic B-spline, kept up to date from new frames.

* :func:`fit_periodic_bspline`: the regularised least squares of eq. 59 with the periodic
  basis (segment ``i`` uses ``P_i .. P_{i+3}`` mod ``n``). The normal matrix is banded plus
  the corners that wrap round (cyclic); it is small (one control point per ``rho`` metres of
  perimeter), so it is assembled dense and solved by Cholesky.
* :func:`periodic_chord_parameters`: eq. 55 round a closed chain (the closing chord counts).
* :class:`ClosedBoundary`: the drone's onboard part. Before closing it keeps the boundary it
  planned along (its virtual target's points, carried with the estimated drift) and closes the
  lap when it comes back near where it started; after closing, each frame's boundary points
  replace the stored ones over the stretches they cover (projected onto the curve, so the
  gamma of every point, and of every vehicle, is kept) and the closed spline is refitted.
  The samples are stored where and when they were seen and moved to the time of each refit
  with the boundary's own drift estimate. That estimate starts as the time average of the
  drone's (the growing path's drift only needs to be good for seconds, and it wanders by
  0.02 m/s; the far side of a closed path is a lap old, 8 m at that error); every frame that
  sees the edge where it was seen long before measures it (the normal displacement over the
  age), and over a lap the normals turn round so that both components and a uniform
  spreading are told apart.
* :func:`periodic_offset`: a vessel's path at a set distance from the closed boundary, in the
  same gamma (as ``planning/offset.py`` does for the growing spline).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.linalg import LinAlgError, cho_factor, cho_solve
from scipy.spatial import cKDTree

from encircle.geometry.bspline import basis_columns, segment_gram
from encircle.geometry.periodic import PeriodicBSplinePath
from encircle.planning.keepout import KeepOut

_GRAM1 = segment_gram(1)
_GRAM2 = segment_gram(2)


def periodic_chord_parameters(points: np.ndarray, n_control: int) -> np.ndarray:
    """Chord-length gamma in ``[0, n)`` round the closed chain ``points`` (eq. 55, with the
    chord from the last point back to the first)."""
    pts = np.asarray(points, dtype=float)
    steps = np.hypot(*np.diff(np.vstack((pts, pts[:1])), axis=0).T)
    total = float(steps.sum())
    if total <= 0:
        return np.linspace(0.0, n_control, len(pts), endpoint=False)
    return np.concatenate(([0.0], np.cumsum(steps[:-1]))) / total * n_control


def periodic_normal_matrix(gamma: np.ndarray, n: int, lam: float, beta: float):
    """``B^T B + lambda R1 + beta R2`` (n x n, dense) and B's columns for the periodic basis."""
    g = np.mod(np.asarray(gamma, dtype=float), n)
    first, vt = basis_columns(g, n + 3)
    cols = (first[None, :] + np.arange(4)[:, None]) % n  # (4, q)
    a = np.zeros((n, n))
    for i in range(4):
        for j in range(4):
            np.add.at(a, (cols[i], cols[j]), vt[i] * vt[j])
    reg = lam * _GRAM1 + beta * _GRAM2
    seg = (np.arange(n)[:, None] + np.arange(4)[None, :]) % n  # (n, 4)
    for i in range(4):
        for j in range(4):
            np.add.at(a, (seg[:, i], seg[:, j]), reg[i, j])
    return a, cols, vt


@dataclass
class ClosedFit:
    control_points: np.ndarray  # (n, 2)
    gamma: np.ndarray  # parameters of the points, in [0, n)
    rms_m: float


def fit_periodic_bspline(
    points: np.ndarray,
    n_control: int,
    lam: float = 0.05,
    beta: float = 0.01,
    gamma: np.ndarray | None = None,
) -> ClosedFit:
    """Minimise eq. 59 over a closed spline of ``n_control`` points."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if n_control < 4:
        raise ValueError(f"n_control must be >= 4, got {n_control}")
    if gamma is None:
        gamma = periodic_chord_parameters(pts, n_control)
    a, cols, vt = periodic_normal_matrix(gamma, n_control, float(lam), float(beta))
    rhs = np.zeros((n_control, 2))
    for i in range(4):
        np.add.at(rhs, cols[i], vt[i][:, None] * pts)
    try:
        control = cho_solve(cho_factor(a), rhs)
    except LinAlgError:
        a[np.diag_indices(n_control)] += 1e-9 * max(1.0, float(np.abs(a).max()))
        control = cho_solve(cho_factor(a), rhs)
    fitted = np.einsum("kq,kqd->qd", vt, control[cols])
    rms = math.sqrt(float(np.mean(np.sum((fitted - pts) ** 2, axis=1)))) if len(pts) else 0.0
    return ClosedFit(control, np.mod(gamma, n_control), rms)


def unevenness(path: PeriodicBSplinePath, per_segment: int = 8) -> float:
    """The ratio of the largest to the smallest ``|C'|`` round ``path``."""
    g = np.arange(0.0, path.period, 1.0 / per_segment)
    d1 = path.first_derivative(g)[:, :2]
    speed = np.hypot(*d1.T)
    return float(speed.max() / max(float(speed.min()), 1e-9))


def arc_length_shift(path: PeriodicBSplinePath, per_segment: int = 16):
    """``delta(gamma)``: moved by it, a gamma of ``path`` becomes proportional to the arc
    length (``n s(gamma) / P``), plus the constant that keeps the mean shift zero (the
    curve's gammas stay on average where they were)."""
    n = path.period
    g = np.arange(0.0, n + 0.5 / per_segment, 1.0 / per_segment)
    xy = path.position(g)[:, :2]
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))))
    delta = n * s / s[-1] - g
    delta = delta - float(np.mean(delta[:-1]))

    def shift(gamma):
        return np.interp(np.mod(gamma, n), g, delta)

    return shift


def gamma_shift(old: PeriodicBSplinePath, new: PeriodicBSplinePath, per_segment: int = 4):
    """For a vehicle that had ``old`` and receives ``new`` (the same period): the map of a
    gamma of ``old`` to the gamma of ``new`` nearest its point (by projection), as a
    function of unwrapped gamma; the identity where the projection jumps by more than a
    quarter of the period (the curve's other side)."""
    n = old.period
    g = np.arange(0.0, n + 0.5 / per_segment, 1.0 / per_segment)
    g_new, _ = new.nearest_gamma(old.position(g)[:, :2])
    delta = np.remainder(g_new - g + n / 2, n) - n / 2
    delta = np.where(np.abs(delta) <= n / 4, delta, 0.0)
    delta[-1] = delta[0]

    def mapped(gamma: float) -> float:
        return float(gamma + np.interp(gamma % n, g, delta))

    return mapped


def _simple(path: PeriodicBSplinePath, per_segment: int = 8) -> bool:
    """Whether the closed curve does not cross itself."""
    g = np.linspace(0.0, path.period, int(path.period) * per_segment, endpoint=False)
    return bool(shapely.LinearRing(path.position(g)[:, :2]).is_simple)


def _loops(path: PeriodicBSplinePath, per_segment: int = 8) -> list[tuple[float, float]]:
    """The stretches of gamma that a closed curve's crossings cut off: for each pair of
    polyline segments that cross, the shorter way round between them, as ``(start, length)``
    in gamma (``start`` in ``[0, n)``). Empty when the curve is simple."""
    n = path.period
    g = np.linspace(0.0, n, int(n) * per_segment, endpoint=False)
    xy = path.position(g)[:, :2]
    segments = shapely.linestrings(np.stack((xy, np.roll(xy, -1, axis=0)), axis=1))
    tree = shapely.STRtree(segments)
    i, j = tree.query(segments, predicate="intersects")
    m = len(g)
    apart = (j > i + 1) & ~((i == 0) & (j == m - 1))  # neighbours share an end point
    out = []
    for a, b in zip(i[apart], j[apart], strict=True):
        inner = g[b] - g[a]  # the loop is the shorter way round from one to the other
        out.append((float(g[a]), float(inner)) if inner <= n / 2 else (float(g[b]), n - inner))
    return out


def _turning(chain: np.ndarray) -> float:
    """The total turn of a polyline's direction [rad] (steps under 1 cm skipped)."""
    steps = np.diff(chain, axis=0)
    steps = steps[np.hypot(*steps.T) > 0.01]
    if len(steps) < 2:
        return 0.0
    heading = np.unwrap(np.arctan2(steps[:, 1], steps[:, 0]))
    return float(heading[-1] - heading[0])


def _covered(gamma: np.ndarray, seen: np.ndarray, max_gap: float) -> np.ndarray:
    """Which of ``gamma`` lie within the stretches that the sorted ``seen`` cover (runs of
    points no more than ``max_gap`` apart; the same unwrapped frame as ``gamma``)."""
    if len(seen) == 0:
        return np.zeros(len(gamma), dtype=bool)
    breaks = np.flatnonzero(np.diff(seen) > max_gap)
    starts = seen[np.concatenate(([0], breaks + 1))]
    ends = seen[np.concatenate((breaks, [len(seen) - 1]))]
    k = np.searchsorted(starts, gamma, side="right") - 1  # the run starting at or before
    inside = k >= 0
    inside[inside] = gamma[inside] <= ends[k[inside]]
    return inside


def periodic_offset(
    reference: PeriodicBSplinePath,
    distance_m: float,
    samples_per_segment: int = 8,
    smoothing: float = 0.05,
    keep_out: KeepOut | None = None,
) -> PeriodicBSplinePath:
    """The closed curve ``distance_m`` along its left normal (> 0: left of the direction of
    travel), fitted in the reference's gamma; points that land closer than ``distance_m`` to
    another part of the curve (a bay narrower than the offset) are left out, so the fit
    bridges its mouth. With ``keep_out`` the points are moved out of its zone and the path
    refitted until it keeps clear (planning/keepout.py)."""
    n = reference.n_control
    g = np.arange(0.0, n, 1.0 / samples_per_segment)
    p, d1 = reference.derivatives(g, 1)
    t = d1[:, :2] / np.maximum(np.hypot(*d1[:, :2].T), 1e-9)[:, None]
    out = p[:, :2] + distance_m * np.column_stack((-t[:, 1], t[:, 0]))
    feet = p[:, :2]
    if distance_m != 0.0:
        dense = reference.position(np.arange(0.0, n, 1.0 / 24))[:, :2]
        near, _ = cKDTree(dense).query(out)
        keep = near >= 0.8 * abs(distance_m)
        if keep.sum() >= 2 * n:
            out, g, feet = out[keep], g[keep], feet[keep]

    def fit(points: np.ndarray) -> PeriodicBSplinePath:
        return PeriodicBSplinePath(
            fit_periodic_bspline(points, n, 0.0, smoothing, gamma=g).control_points
        )

    if keep_out is None:
        return fit(out)
    fine = np.arange(0.0, n, 1.0 / 24)
    nearest = np.clip(np.searchsorted(g, fine), 0, len(g) - 1)

    def check(path: PeriodicBSplinePath) -> tuple[np.ndarray, np.ndarray]:
        return path.position(fine)[:, :2], nearest

    return keep_out.refit(fit, out, check, feet if distance_m != 0.0 else None)


@dataclass
class ClosedBoundaryConfig:
    rho_m: float = 4.0  # metres of perimeter per control point (eq. 56)
    lam: float = 0.05
    beta: float = 0.01
    close_m: float = 12.0  # the lap closes when the drone comes back this near its start [m]
    min_lap_m: float = 60.0  # ... after at least this much boundary [m]
    max_step_m: float = 20.0  # a step longer than this between frames starts the lap again
    #: ... and when the path between has turned by at least this [rad] (a full loop turns by
    #: 2 pi; two sides of a narrow neck come near each other after turning half as much)
    min_turn_rad: float = 1.5 * math.pi
    #: a frame's points this far from the curve are not used [m], unless the frame as a whole
    #: sits off it (its median distance, up to three times this): a stretch the map has wrong
    #: must still be corrected by what the camera sees there
    max_jump_m: float = 8.0
    #: only a frame's points within this distance of the camera's ground point are used [m]
    #: (0: all). A heading bias turns the projected points about the drone (1.5 deg is 2 m at
    #: 80 m) and a frame first sees a stretch far ahead, so lap-old samples re-seen at the far
    #: edge of the view read as the edge having moved out by the bias: 0.004-0.009 m/s of
    #: spreading where there was none, the map 2-4 m out after 1500 s
    map_range_m: float = 15.0
    min_points: int = 10
    #: a frame's points further apart than this in gamma (segments) leave what is stored
    #: between them: a frame that sees two stretches of the edge (a crease's two sides, a
    #: corner) says nothing of the part it does not see
    max_gap: float = 1.0
    #: gamma either side of a loop in a refit within which older samples are let go of
    #: (see ClosedBoundary._untangled): two segments, so that fresh samples are in it
    untangle_margin: float = 2.0
    bins_per_segment: int = 6  # stored samples per segment (the newest average per bin)
    #: the drift: the drone's own estimate averaged over this time is the prior [s]; its
    #: standard deviation [m/s]; the spreading's prior (none) [m/s]; a frame's error over
    #: samples at least ``min_revisit_age_s`` old [m]; forgetting per frame (about 200
    #: frames, half a lap of a 400-500 m spill at 1 m/s)
    #: the fit is re-parameterised by arc length when its |C'| varies by more than this
    #: ratio round the curve (0: never); see :func:`arc_length_shift`
    reparameterise_ratio: float = 1.5
    prior_tau_s: float = 300.0
    drift_sigma_mps: float = 0.02
    spreading_sigma_mps: float = 0.005
    frame_error_m: float = 1.5
    min_revisit_age_s: float = 60.0
    forget: float = 0.995


@dataclass
class ClosedBoundary:
    """The drone's closed estimate of the boundary (see the module's docstring)."""

    config: ClosedBoundaryConfig = field(default_factory=ClosedBoundaryConfig)
    path: PeriodicBSplinePath | None = None
    epoch: int = 0  # refits so far (0: not closed)
    rms_m: float = math.nan
    _trace: list[np.ndarray] = field(default_factory=list)  # points planned along, before closing
    _travelled_m: float = 0.0
    _arc: list[float] = field(default_factory=list)
    _trace_t: list[float] = field(default_factory=list)
    _raw: list[np.ndarray] = field(default_factory=list)  # ... where each was when planned
    _gamma: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: the stored samples where they were seen (not carried: they are moved to the time of a
    #: refit with the drift estimate, so that a better estimate moves the whole map)
    _xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    _seen: np.ndarray = field(default_factory=lambda: np.zeros(0))  # when each was seen [s]
    #: 1 where a sample is of the lap traced before closing (the drone's planned path), not
    #: a frame's point
    _traced: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: the boundary's drift [m/s] and uniform outward speed (spreading, along the curve's
    #: left normal) [m/s], estimated from the revisits; before any, the drift follows the
    #: drone's own estimate (its time average, the prior)
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    spreading_mps: float = 0.0
    revisits: int = 0  # frames that measured the drift (over samples seen long before)
    _prior: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    _prior_samples: deque = field(default_factory=deque)  # (time, drift) over prior_tau_s
    _clock: float = 0.0  # time carried so far [s]
    _info: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    _vec: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def closed(self) -> bool:
        return self.path is not None

    def carry(self, drift, dt: float) -> None:
        """The drone's estimate of the spill's drift over one step of ``dt`` seconds: the
        lap being traced moves with it, and its median over the last ``prior_tau_s`` is the
        prior of the closed boundary's drift. A median, not a mean: the drone's first
        estimates, with a frame or two behind them, can be absurd (encircle-team seed 9:
        (-216, -429) m/s at 6 s), and a mean carried that for minutes (the prior still
        (-0.04, -0.17) at 578 s, against 0.05 east)."""
        v = np.asarray(drift, dtype=float)[:2]
        if not np.all(np.isfinite(v)) or dt <= 0:
            return
        self._trace = [p + v * dt for p in self._trace]
        self._clock += dt
        samples = self._prior_samples
        samples.append((self._clock, v.copy()))
        while samples and samples[0][0] < self._clock - self.config.prior_tau_s:
            samples.popleft()
        self._prior = np.median(np.array([x for _, x in samples]), axis=0)
        if self.revisits == 0:
            self.velocity = self._prior.copy()
            self._solve()

    def trace(self, point, t: float = 0.0) -> bool:
        """Before closing: one more point of the boundary planned along (the drone's virtual
        target). Returns True when the lap has closed with it (:attr:`path` is then set)."""
        p = np.asarray(point, dtype=float)[:2]
        if self.closed or not np.all(np.isfinite(p)):
            return False
        step = float(np.hypot(*(p - self._trace[-1]))) if self._trace else 0.0
        if step > self.config.max_step_m:  # not the same path (a rebase, a jump): start again
            self._trace, self._arc, self._trace_t, self._raw = [], [], [], []
            self._travelled_m = step = 0.0
        self._travelled_m += step
        self._arc.append(self._travelled_m)
        self._trace.append(p)
        self._raw.append(p)
        self._trace_t.append(float(t))
        cfg = self.config
        if self._travelled_m < cfg.min_lap_m:
            return False
        # the lap closes where the path comes back near a part at least min_lap_m behind (not
        # only its first point: the first plans start from the search path, off the edge)
        early = np.searchsorted(self._arc, self._travelled_m - cfg.min_lap_m, side="right")
        trace = np.array(self._trace)
        d = np.hypot(*(trace[:early] - p).T)
        for j in np.argsort(d)[:8]:  # the nearest few, as long as near enough
            if d[j] > cfg.close_m:
                break
            if abs(_turning(trace[j:])) >= cfg.min_turn_rad:
                self._close(int(j))
                return True
        return False

    def _close(self, start: int) -> None:
        chain = np.array(self._trace[start:])
        length = float(np.sum(np.hypot(*np.diff(np.vstack((chain, chain[:1])), axis=0).T)))
        n = max(8, round(length / self.config.rho_m))
        fit = fit_periodic_bspline(chain, n, self.config.lam, self.config.beta)
        self.path = PeriodicBSplinePath(fit.control_points)
        self._gamma, self._xy = fit.gamma, np.array(self._raw[start:])
        self._seen = np.array(self._trace_t[start:])
        self._traced = np.ones(len(self._seen))
        self._bin()
        self.rms_m = fit.rms_m
        self.epoch = 1
        self._trace, self._arc, self._trace_t, self._raw = [], [], [], []

    def stored_at(self, t: float) -> np.ndarray:
        """The stored samples moved to time ``t`` with the drift and spreading estimates."""
        assert self.path is not None
        age = (t - self._seen)[:, None]
        moved = self._xy + self.velocity * age
        if self.spreading_mps != 0.0 and len(self._gamma):
            moved = moved + self.spreading_mps * age * self._normals(self._gamma)
        return moved

    def _normals(self, gamma: np.ndarray) -> np.ndarray:
        assert self.path is not None
        d1 = self.path.first_derivative(gamma)[:, :2]
        tangent = d1 / np.maximum(np.hypot(*d1.T), 1e-9)[:, None]
        return np.column_stack((-tangent[:, 1], tangent[:, 0]))

    def update(self, points, t: float = 0.0, viewpoint=None) -> bool:
        """After closing: a frame's boundary points (world, on the sea, at time ``t``; those
        within ``map_range_m`` of ``viewpoint``, the camera's ground point, when given)
        replace the stored ones over the stretches of gamma they cover (a gap of more than
        ``max_gap`` between them keeps what is stored there: a frame that saw both sides of
        a corner once erased the corner, and the refit cut across it); the spline is refitted
        in the same gamma. Returns True when the curve changed."""
        if self.path is None:
            return False
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        cfg = self.config
        if viewpoint is not None and cfg.map_range_m > 0:
            camera = np.asarray(viewpoint, dtype=float).reshape(-1)[:2]
            if np.all(np.isfinite(camera)):
                pts = pts[np.hypot(*(pts - camera).T) <= cfg.map_range_m]
        if len(pts) < cfg.min_points:
            return False
        gamma, dist = self.path.nearest_gamma(pts)
        gate = min(max(cfg.max_jump_m, 1.5 * float(np.median(dist))), 3.0 * cfg.max_jump_m)
        near = dist <= gate
        if near.sum() < cfg.min_points:
            return False
        gamma, pts = gamma[near], pts[near]
        n = self.path.period
        # the span covered, round the seam if need be: centred on the points' circular mean
        angle = 2 * math.pi * gamma / n
        centre = math.atan2(np.sin(angle).mean(), np.cos(angle).mean()) * n / (2 * math.pi)
        rel = np.remainder(gamma - centre + n / 2, n) - n / 2
        lo, hi = float(rel.min()), float(rel.max())
        if hi - lo > n / 2:
            return False  # a frame cannot see half the spill: something is wrong
        old = np.remainder(self._gamma - centre + n / 2, n) - n / 2
        keep = ~_covered(old, np.sort(rel), cfg.max_gap)
        self._observe_drift(pts, gamma, t)
        stored = (self._gamma, self._xy, self._seen, self._traced)
        self._gamma = np.concatenate((self._gamma[keep], gamma))
        self._xy = np.vstack((self._xy[keep], pts))
        self._seen = np.concatenate((self._seen[keep], np.full(len(pts), float(t))))
        self._traced = np.concatenate((self._traced[keep], np.zeros(len(pts))))
        self._bin()
        now = self.stored_at(t)
        fit = fit_periodic_bspline(now, int(n), cfg.lam, cfg.beta, gamma=self._gamma)
        if not np.all(np.isfinite(fit.control_points)):
            return False
        path = PeriodicBSplinePath(fit.control_points)
        if cfg.reparameterise_ratio > 0 and unevenness(path) > cfg.reparameterise_ratio:
            # each sample keeps the gamma it was projected at, so over laps the gammas bunch
            # where the curve moved and |C'| ran from 0.5 to 23 m per unit after 900 s (the
            # one-vessel team): curls of 5-10 m formed where it was small. The samples are
            # moved to arc-length gammas (on average where they were; every vehicle maps its
            # own gamma by projection when it receives the curve) and the curve refitted
            self._gamma = np.mod(self._gamma + arc_length_shift(path)(self._gamma), n)
            fit = fit_periodic_bspline(now, int(n), cfg.lam, cfg.beta, gamma=self._gamma)
            if not np.all(np.isfinite(fit.control_points)):
                return False
            path = PeriodicBSplinePath(fit.control_points)
        untangled = self._untangled(path, t, fit.rms_m)
        if untangled is None:
            # a refit that crosses itself traps a vessel: its target runs round the loop
            # while it stays, and the one behind, which carries its reported position with
            # its gamma, ran into it (deploy follow, seed 0: 0.04 m). When no older samples
            # can be let go of, the frame is not taken
            self._gamma, self._xy, self._seen, self._traced = stored
            return False
        self.path, self.rms_m = untangled
        self.epoch += 1
        return True

    def _untangled(self, path: PeriodicBSplinePath, t: float, rms: float):
        """``(path, rms)``, or when it crosses itself, a refit that does not. Within each
        loop (and ``untangle_margin`` of gamma either side) the samples seen more than
        ``min_revisit_age_s`` before the freshest there are let go of, and the gammas of
        those left are spaced by the chord lengths between them (from the samples either
        side of the stretch, which keep theirs).

        Found on encircle-team seed 7: two samples of the lap's first plans (seen at 156 s,
        off the edge) lay 6 m outside the edge that frames at 630 s saw either side of them;
        the curve went out to them and back in a loop, and as a frame's points never project
        onto a loop's far side, no frame replaced them: every frame for 300 s was refused and
        the map froze. Without them the fresh samples either side were 3.1 units of gamma
        apart for 1.3 m, and the fit still looped: hence the re-spacing. None when three
        rounds leave it crossing."""
        cfg = self.config
        n = path.period
        for _ in range(3):
            if _simple(path):
                return path, rms
            windows = []
            drop = np.zeros(len(self._gamma), dtype=bool)
            for start, length in _loops(path):
                lo = start - cfg.untangle_margin
                inside = np.remainder(self._gamma - lo, n) <= length + 2 * cfg.untangle_margin
                if inside.any():
                    freshest = float(self._seen[inside].max())
                    drop |= inside & (self._seen < freshest - cfg.min_revisit_age_s)
                windows.append((lo, length + 2 * cfg.untangle_margin))
            if not windows:  # GEOS found no two segments that cross: a touch
                return None
            keep = ~drop
            self._gamma, self._xy = self._gamma[keep], self._xy[keep]
            self._seen, self._traced = self._seen[keep], self._traced[keep]
            now = self.stored_at(t)
            for lo, length in windows:
                self._respace(now, lo, length, n)
            fit = fit_periodic_bspline(now, int(n), cfg.lam, cfg.beta, gamma=self._gamma)
            if not np.all(np.isfinite(fit.control_points)):
                return None
            path, rms = PeriodicBSplinePath(fit.control_points), fit.rms_m
        return (path, rms) if _simple(path) else None

    def _respace(self, now: np.ndarray, lo: float, length: float, n: float) -> None:
        """The gammas of the samples within ``[lo, lo + length]`` (round the seam if need
        be) spaced by the chord lengths between them, from the nearest sample before the
        stretch to the nearest after it, which keep their gammas."""
        rel = np.remainder(self._gamma - lo, n)  # [0, n): the stretch is [0, length]
        inside = np.flatnonzero(rel <= length)
        outside = np.flatnonzero(rel > length)
        if len(inside) == 0 or len(outside) < 2:
            return
        before = outside[np.argmax(rel[outside])]  # just before the stretch (rel near n)
        after = outside[np.argmin(rel[outside])]
        order = inside[np.argsort(rel[inside])]
        chain = np.vstack((now[before], now[order], now[after]))
        s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(chain, axis=0).T))))
        if s[-1] <= 0.0:
            return
        g0 = rel[before] - n  # unwrapped: before < stretch < after
        g1 = rel[after]
        self._gamma[order] = np.remainder(lo + g0 + (g1 - g0) * s[1:-1] / s[-1], n)

    def _stored_bins(self, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The stored sample in the bin of each gamma: where and when it was seen (NaN where
        none is stored), and whether it is of the traced lap."""
        assert self.path is not None
        n = int(self.path.period)
        nb = n * self.config.bins_per_segment
        seen, xy, traced = np.full(nb, np.nan), np.full((nb, 2), np.nan), np.zeros(nb)
        b = np.minimum((self._gamma / n * nb).astype(int), nb - 1)
        seen[b], xy[b], traced[b] = self._seen, self._xy, self._traced
        k = np.minimum((np.mod(gamma, n) / n * nb).astype(int), nb - 1)
        return xy[k], seen[k], traced[k] > 0.5

    def _observe_drift(self, pts: np.ndarray, gamma: np.ndarray, t: float) -> None:
        """What a frame finds where the edge was seen long ago: each point's displacement
        from the sample stored in its bin, along the curve's normal, over the sample's age,
        is ``n . v + s`` (drift ``v``, spreading ``s``). The frame's points share its pose
        error, so a frame counts as one measurement of a few metres (weighted by its mean
        age squared); the normal equations forget per frame (``forget``) and a prior holds
        the drift to the drone's own estimate and the spreading to none. Over a lap the
        normals turn round, so both components and the spreading are told apart."""
        cfg = self.config
        xy, seen, traced = self._stored_bins(gamma)
        age = t - seen
        old = np.isfinite(age) & (age >= cfg.min_revisit_age_s)
        if old.sum() < 3:  # a frame sees about 1 m of edge it has not seen for a lap
            return
        pts, gamma, age, xy, traced = pts[old], gamma[old], age[old], xy[old], traced[old]
        normal = self._normals(gamma)
        rate = np.einsum("ij,ij->i", pts - xy, normal) / age  # [m/s] along the normal
        # against the traced lap (the drone's planned path, fitted from points far ahead: a
        # heading bias puts it off the edge seen near) only the drift is measured: its offset
        # is the same at every age and would read as spreading (+0.004 m/s on encircle-team
        # seed 0 over the first lap after closing); over a lap its normals cancel in the drift
        rows = np.column_stack((normal, (~traced).astype(float)))
        # an innovation gate: a point whose displacement the estimate so far cannot explain
        # (three sigmas of the frame's error and of the estimate's own uncertainty over the
        # age) compares unrelated things, e.g. a stretch of the lap traced off the edge: one
        # such frame, with more weight than the prior, once set the drift to 0.18 m/s
        # (encircle-team seed 9) and the map walked 25 m off
        theta = np.append(self.velocity, self.spreading_mps)
        cov = np.linalg.inv(self._info + self._prior_information())
        spread = cfg.frame_error_m**2 + age**2 * np.einsum("ij,jk,ik->i", rows, cov, rows)
        fits = np.abs((rate - rows @ theta) * age) <= 3.0 * np.sqrt(spread)
        if fits.sum() < 3:
            return
        rate, rows, age = rate[fits], rows[fits], age[fits]
        weight = (float(np.mean(age)) / cfg.frame_error_m) ** 2 / len(rate)
        self._info = cfg.forget * self._info + weight * rows.T @ rows
        self._vec = cfg.forget * self._vec + weight * rows.T @ rate
        self.revisits += 1
        self._solve()

    def _prior_information(self) -> np.ndarray:
        cfg = self.config
        return np.diag([cfg.drift_sigma_mps**-2] * 2 + [cfg.spreading_sigma_mps**-2])

    def _solve(self) -> None:
        prior = np.zeros(3)
        if np.all(np.isfinite(self._prior)):
            prior[:2] = self._prior
        p = self._prior_information()
        solution = np.linalg.solve(self._info + p, self._vec + p @ prior)
        self.velocity, self.spreading_mps = solution[:2], float(solution[2])

    def _bin(self) -> None:
        """One averaged sample per bin of gamma: bounded memory over many laps."""
        assert self.path is not None
        n = int(self.path.period)
        nb = n * self.config.bins_per_segment
        b = np.minimum((self._gamma / n * nb).astype(int), nb - 1)
        count = np.bincount(b, minlength=nb)
        used = count > 0
        c = count[used]
        # average gamma on the circle within a bin is the plain mean (a bin is tiny)
        g = np.bincount(b, weights=self._gamma, minlength=nb)[used] / c
        seen = np.bincount(b, weights=self._seen, minlength=nb)[used] / c
        self._traced = np.bincount(b, weights=self._traced, minlength=nb)[used] / c
        x = np.bincount(b, weights=self._xy[:, 0], minlength=nb)[used] / c
        y = np.bincount(b, weights=self._xy[:, 1], minlength=nb)[used] / c
        self._gamma, self._xy, self._seen = g, np.column_stack((x, y)), seen
