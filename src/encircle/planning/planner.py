"""The onboard boundary planner (paper sec. 6): pixels or points in, a new path (or a reason) out.

One call of :meth:`BoundaryPlanner.update` does what the paper's quadrotor does at 1 Hz: boundary
pixels to sea-surface points (eq. 52), Algorithm 2, Algorithm 3, the fit of eqs. 54-62 and the
concatenation of Algorithm 4. It takes numbers and returns numbers (no simulator, clock or file),
so a real drone can feed it its images and navigation poses. It never returns a path with a NaN
or a kink: a fit that is not finite, or that bends tighter than ``max_curvature_per_m``, is
refused and the old path kept, with the reason (or, with ``curvature_limit: constrain``,
fitted again with its curvature bounded, a QP, :mod:`encircle.planning.curvature`, and refused
only when that cannot meet the bound).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import Field

from encircle.geometry.frames import unit
from encircle.geometry.paths import BSplinePath, Path
from encircle.perception.camera import Camera, CameraPose
from encircle.perception.detection import Detection
from encircle.planning.curvature import fit_bspline_limited
from encircle.planning.fitting import (
    chord_length,
    chord_parameters,
    fit_bspline,
    number_of_control_points,
)
from encircle.planning.growing import GrowingSpline
from encircle.planning.pointcloud import bounded_join, finite_points, order_points, remove_behind
from encircle.schema import Settings

#: the kind of each refusal, by how its reason begins (for the metrics: which stage refuses)
REFUSAL_KINDS = (
    ("too few boundary points", "no_edge"),  # the frame shows (almost) no edge
    ("too few points ahead", "behind"),  # the edge seen lies behind the re-planning point
    ("ordered chain too short", "wrong_side"),  # no arm with the spill on the chosen side
    ("boundary seen", "too_far_to_start"),  # (re)acquiring: the edge is not close enough
    ("region of", "small_region"),  # (re)acquiring: a patch too small to be the spill
    ("boundary", "off_path"),  # "boundary X m from the path" / "from the last plan"
    ("kink", "kink"),
    ("rate", "rate"),
)


def refusal_kind(reason: str) -> str:
    """``reason`` of a refused plan as one of :data:`REFUSAL_KINDS`'s kinds, or ``other``."""
    for prefix, kind in REFUSAL_KINDS:
        if reason.startswith(prefix):
            return kind
    return "other"


class PlannerConfig(Settings):
    """The online planner's settings (sec. 6; Table A1), the scenario's ``planner`` section."""

    rate_hz: float = Field(1.0, gt=0, le=100, description="re-planning rate [Hz]")
    neighbour_radius_m: float = Field(0.6, gt=0, description="N_J of Algorithm 3 [m]")
    lam: float = Field(0.05, ge=0, description="lambda: weight of int |C'|^2 (eq. 58)")
    beta: float = Field(0.01, ge=0, description="beta: weight of int |C''|^2 (eq. 58)")
    rho_m: float = Field(
        4.0, gt=0, description="metres per control point (eq. 56; Table A1's '1/rho = 4.0')"
    )
    min_points: int = Field(15, ge=4, description="fewest ordered points for a re-plan")
    max_range_m: float = Field(
        80.0, gt=0, description="farther boundary points are dropped (grazing pixels) [m]"
    )
    max_curvature_per_m: float = Field(
        1.0, gt=0, description="the tightest bend a plan may have [1/m] (see curvature_limit)"
    )
    curvature_limit: Literal["refuse", "constrain"] = Field(
        "refuse",
        description="a fit that bends tighter than max_curvature_per_m: refuse (the paper's "
        "planner, with kink_smoothing first) or constrain (fitted again with the curvature "
        "bounded, a QP, issue 16; refused only when that fails; experimental: on a crescent "
        "it cut the refusals from 20 to 1 but doubled the drone's boundary-distance p95)",
    )
    kink_smoothing: float = Field(
        10.0,
        ge=1.0,
        description="beyond the paper: a fit that bends tighter than max_curvature_per_m is "
        "fitted again with beta this many times larger before it is refused (1: refused at once)",
    )
    held_control_points_extra: int = Field(
        3,
        ge=0,
        le=3,
        description="add eq. 62's three held control points back to N_C, which carry no new "
        "freedom: one free point per rho metres (0: eq. 56 literally)",
    )
    max_control_points: int = Field(60, ge=4, le=10000, description="cap on N_C per fit")
    acquisition_range_m: float = Field(
        10.0,
        gt=0,
        description="first sight: start once the boundary is this close ahead of p_s, so that "
        "the first path is not a long approach to a far edge seen at a grazing angle [m]",
    )
    acquisition_min_area_m2: float = Field(
        50.0,
        ge=0,
        description="first sight: the red region must cover this much sea (a buoy or a small "
        "red patch is not the spill to encircle) [m^2]",
    )
    max_join_deg: float = Field(
        45.0,
        gt=0,
        le=180,
        description="beyond the paper: a chain that starts abeam of p_s (the chord to it more "
        "than this off the edge) starts instead at its first point whose chord is within this "
        "of both the heading and the edge; nearer ones make the plan a hairpin (180: off) [deg]",
    )
    max_link_m: float = Field(
        15.0,
        gt=0,
        description="while encircling, the boundary's nearest point must be this close to the "
        "re-planning point p_s; farther, it is another part of the spill (across a bay or a "
        "tip) and the plan is refused [m]",
    )
    consistency_m: float = Field(
        3.0,
        gt=0,
        description="encircling: a new boundary farther than this from the last plan "
        "(median, where they overlap) is another red patch and is refused [m]",
    )
    consistency_span_m: float = Field(
        20.0, gt=0, description="the consistency check compares the chain's first metres [m]"
    )
    reacquisition: bool = Field(
        True,
        description="when the boundary is out of view, continue on a search spiral towards the "
        "spill's side (and back into the operating area) instead of a stale path's straight "
        "end (beyond the paper)",
    )
    reacquire_with_drift: bool = Field(
        False,
        description="a lost drone's search turn aims where the spill's estimated drift (wind "
        "drift included) has taken the place it was last seen; false: moved by the team's "
        "water-current estimate alone, which misses the wind drift (beyond the paper; "
        "experimental: in docs/results.md, session 18, the lost time fell from 1117 to 879 s "
        "on the 36 hard missions but rose from 2417 to 2966 s on the whole corpus)",
    )
    approach_drift_lead: bool = Field(
        False,
        description="an approach onto an edge seen ahead (before first sight, or a lost drone "
        "rejoining it) leads the edge by the drift until the drone gets there, as a re-plan's "
        "points are led (beyond the paper; experimental: with reacquire_with_drift on the 36 "
        "hard missions of docs/results.md, session 18, it lengthened the lost time by 43 %)",
    )
    lost_after_s: float = Field(
        6.0, gt=0, description="no accepted plan for this long: the boundary is lost [s]"
    )
    min_ahead_m: float = Field(
        12.0, gt=0, description="a lost drone with less planned path ahead extends it [m]"
    )
    continuation_m: float = Field(40.0, gt=0, description="length of each continuation [m]")
    reacquire_radius_m: float = Field(
        12.0, gt=0, description="radius of the search spiral's first turn [m]"
    )
    reacquire_growth_m: float = Field(
        25.0, ge=0, description="the search spiral's radius grows this much per turn [m]"
    )
    drift_estimation: bool = Field(
        True,
        description="estimate the spill's own drift (the boundary against the boundary seen "
        "drift_lag_s earlier, fused with the team's current estimate and the drone's wind "
        "estimate); false: the team's current estimate alone (beyond the paper)",
    )
    assumed_wind_drift_factor: float = Field(
        0.03,
        ge=0,
        le=0.2,
        description="the share of the 10 m wind the planner assumes a slick drifts at (the "
        "prior of the drift estimate)",
    )
    drift_lag_s: float = Field(
        10.0, gt=0, description="the boundary is compared with the one seen this long ago [s]"
    )
    drift_memory_s: float = Field(
        120.0, gt=0, description="old drift observations fade with this time constant [s]"
    )
    drift_registration: Literal["nearest", "predicted", "prior", "iterated"] = Field(
        "nearest",
        description="how the boundary is matched against the one seen drift_lag_s earlier "
        "(beyond the paper): nearest (each point against the nearest old point: the "
        "planner's estimate reads a fifth short at 0.1-0.2 m/s), predicted (against the old "
        "boundary moved on by the last estimate: unbiased, but an estimate off by more than "
        "the 2 m gate never corrects) or prior (moved on by the prior, the team's current "
        "and the wind's share: short by a fifth of the prior's error). Over the corpus's 44 "
        "fastest-drifting missions, paired with nearest: predicted worse (boundary lost 202 "
        "-> 1474 s, drone p95 p90 2.89 -> 4.62 m), prior vessel p95 median -0.19 [-0.28, "
        "-0.09] m but lost 202 -> 537 s and the vessel's p90 3.38 -> 3.83 m (docs/results.md, "
        "session 27); iterated (from the prior, moved on by the pair's own shift and matched "
        "again, three matches a pair: no feedback, short by a fifth of a fifth)",
    )
    drift_heading_bias_std_deg: float = Field(
        2.0,
        ge=0,
        le=20,
        description="prior std of the drone's heading bias [deg], estimated with the unbiased "
        "drift that the closed map is carried by (a bias b makes a still edge appear to move "
        "by b times the drone's speed across its track); 0: not estimated. The planner's own "
        "drift estimate never carries it",
    )
    drift_compensation: bool = Field(
        True,
        description="move each boundary point by the given drift times the time until the "
        "drone gets there (beyond the paper; false: the paper's planner)",
    )
    drift_lead_from_drone: bool = Field(
        False,
        description="the drift lead (drift_compensation) counted from the drone, not from the "
        "re-planning point p_s, at the speed the drone makes good along the moved points "
        "(|dp + d dL| = v dL), not the travel speed (experimental: on the 36 hard missions of "
        "docs/results.md, session 18, alone it lengthened the lost time by 60 %; with "
        "gap_from_plan it lowered the medians)",
    )
    gap_from_plan: bool = Field(
        False,
        description="fill the stretch between the re-planning point p_s and the first point "
        "in view (the camera sees nothing nearer) with what earlier frames saw there, moved "
        "by the drift since, instead of a chord (beyond the paper: a chord cuts inside a curving "
        "edge, and a drone tilted back by a tail wind sees 10 m or more ahead of it; "
        "experimental: on the 36 hard missions of docs/results.md it lowered the medians and "
        "lengthened the inlets' lost episodes)",
    )
    gap_max_off_m: float = Field(
        1.5,
        gt=0,
        description="an earlier frame's chain fills the gap only if it passes this close to "
        "p_s and to the first point in view [m]",
    )
    gap_memory_s: float = Field(
        40.0, gt=0, description="how long the chains seen are kept to fill the gap [s]"
    )


@dataclass
class PlanResult:
    """A new path, or ``path is None`` and ``reason`` says why the old one stays."""

    path: BSplinePath | None
    reason: str
    gamma_s: int | None = None
    new_control_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # all projected points
    ordered: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # the fitted chain
    fit_rms_m: float = math.nan
    #: gamma of the first and last fitted (seen) points: the span the camera actually saw
    seen_span: tuple[float, float] = (math.nan, math.nan)
    #: a point inside the spill (the detected region's centroid on the sea), when known
    inside: np.ndarray | None = None
    #: where the camera was (its estimated ground point, east-north) when the frame's points
    #: were projected; None for points given directly
    viewpoint: np.ndarray | None = None

    @property
    def updated(self) -> bool:
        return self.path is not None


class BoundaryPlanner:
    """The 1 Hz planner. ``spill_side`` is the side of the direction of travel where the spill
    lies; ``travel_speed_mps`` the speed the drone flies the path at (drift compensation: a
    point seen s metres ahead is moved by drift * s / speed, where the spill will be when the
    drone gets there)."""

    def __init__(
        self,
        config: PlannerConfig | None = None,
        camera: Camera | None = None,
        *,
        spill_side: Literal["left", "right"] = "right",
        travel_speed_mps: float = 0.5,
    ) -> None:
        if spill_side not in ("left", "right"):
            raise ValueError(f"spill_side: must be 'left' or 'right', got {spill_side!r}")
        if not (math.isfinite(travel_speed_mps) and travel_speed_mps > 0):
            raise ValueError(f"travel_speed_mps: must be > 0, got {travel_speed_mps!r}")
        self.config = config or PlannerConfig()
        self.camera = camera or Camera()
        self.spill_side = spill_side
        self.travel_speed_mps = float(travel_speed_mps)
        self.spline: GrowingSpline | None = None
        self._last_t: float | None = None
        #: the boundary was lost: a plan must meet the first-sight rules again (close ahead,
        #: enough red, the spill on its side), not only continue the old path
        self.reacquiring = False
        self._near_view_m = 0.0  # where the last frame's view of the sea began [m]
        self.constrained_fits = 0  # fits that bent too tight and were refitted under the bound
        #: the chains of earlier frames, as seen (time, points): what fills the gap ahead
        self._seen: deque[tuple[float, np.ndarray]] = deque()

    @property
    def path(self) -> BSplinePath | None:
        return None if self.spline is None else self.spline.path()

    def update(
        self,
        detection: Detection,
        pose: CameraPose,
        current_path: Path,
        gamma_drone: float,
        t: float | None = None,
        first_gamma: int = 0,
        drift_mps=None,
    ) -> PlanResult:
        """Re-plan from one camera frame's detection and the pose it was taken at.

        ``drift_mps`` (east, north), when known (e.g. the team's current estimate), predicts
        where the boundary will be when the drone reaches each point (beyond the paper)."""
        pixels = np.asarray(detection.pixels, dtype=float).reshape(-1, 2)
        acquiring = self.spline is None or self.reacquiring
        if acquiring and detection.region_centroid is not None:
            area = self._ground_area(detection, pose)
            if not area >= self.config.acquisition_min_area_m2:
                return PlanResult(None, f"region of {area:.0f} m^2 too small to be the spill")
        points, _ = self.camera.pixel_to_plane(pixels, pose, self.config.max_range_m)
        self._near_view_m = self._nearest_visible_m(pose)
        inside = None
        if detection.region_centroid is not None:
            c, ok = self.camera.pixel_to_plane(
                np.asarray(detection.region_centroid)[None], pose, 10 * self.config.max_range_m
            )
            inside = c[0] if ok[0] else None
        result = self.update_from_points(
            points,
            current_path,
            gamma_drone,
            inside,
            t,
            first_gamma,
            drift_mps,
            check_consistency=detection.regions > 1,
        )
        result.inside = inside
        result.viewpoint = np.array(pose.position[:2], dtype=float)
        return result

    def _jump_from_last_plan(self, chain: np.ndarray, gamma_s: int) -> float:
        """Median distance from the chain's points to the last plan ahead of ``gamma_s``, over
        the part of the chain the last plan covers (0 when they do not overlap)."""
        from scipy.spatial import cKDTree

        assert self.spline is not None
        path = self.spline.path()
        if path.gamma_max - gamma_s < 1.0:
            return 0.0
        g = np.linspace(gamma_s, path.gamma_max, int(20 * (path.gamma_max - gamma_s)) + 2)
        old = path.position(g)
        d, _ = cKDTree(old).query(chain)
        covered = d < 10.0 * self.config.consistency_m  # farther: beyond what was planned
        reach = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(old, axis=0).T))))[-1]
        along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(chain, axis=0).T))))
        # only the chain's first metres: a wrong start is what a stray patch causes, and far
        # points move with the drift prediction, whose lead time amplifies the current's noise
        near = along <= min(reach, self.config.consistency_span_m)
        sel = d[near] if near.any() else d[:1]
        return float(np.median(sel)) if covered.any() or near.any() else 0.0

    def _nearest_visible_m(self, pose: CameraPose) -> float:
        """How far ahead the camera's view of the sea begins (the bottom of the image): the
        drone's tilt in a wind moves it by metres, and nothing nearer can be seen."""
        return self.camera.nearest_visible_m(pose) or 0.0

    def _ground_area(self, detection: Detection, pose: CameraPose) -> float:
        """Sea area of the detected region: its pixels times the ground area of one pixel at
        its centroid (the plane homography's local Jacobian)."""
        c = np.asarray(detection.region_centroid, dtype=float)
        probe = c[None, :] + np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        pts, keep = self.camera.pixel_to_plane(probe, pose, 10 * self.config.max_range_m)
        if not keep.all():
            return math.inf  # the centroid is far away: area unknown, do not refuse on it
        du, dv = pts[1] - pts[0], pts[2] - pts[0]
        return float(detection.region_area_px * abs(du[0] * dv[1] - du[1] * dv[0]))

    def update_from_points(
        self,
        points,
        current_path: Path,
        gamma_drone: float,
        inside_point=None,
        t: float | None = None,
        first_gamma: int = 0,
        drift_mps=None,
        check_consistency: bool = True,
    ) -> PlanResult:
        """Re-plan from boundary points on the sea surface (world, metres).

        ``check_consistency``: refuse a chain that starts far from the last plan (another red
        patch); :meth:`update` asks for it only when the frame held more than one red region.

        ``current_path`` and ``gamma_drone`` locate the drone's virtual target; before the first
        plan they give the start point and heading (first acquisition), and the first spline
        starts at ``gamma = first_gamma``.
        """
        cfg = self.config
        if t is not None and self._last_t is not None and t - self._last_t < 1.0 / cfg.rate_hz:
            return PlanResult(None, "rate: too soon since the last re-plan")
        pts = finite_points(points)
        try:
            if not math.isfinite(gamma_drone):
                raise _Refused("gamma of the drone is not finite")
            if len(pts) < cfg.min_points:
                raise _Refused(f"too few boundary points ({len(pts)})")
            start = self._replanning_start(current_path, gamma_drone, first_gamma)
            ahead = self._algorithm_2(pts, start)
            ordered = self._algorithm_3(ahead, start, inside_point)
            if check_consistency and self.spline is not None and len(ordered) > 2:
                self._check_consistency(ordered, start)
            if len(ordered) - 1 < cfg.min_points:
                raise _Refused(f"ordered chain too short ({len(ordered) - 1} points)", ordered)
            self._remember(ordered, t)
            ordered, filled = self._fill_gap(ordered, start, t, drift_mps)
            # how far the drone is short of p_s: only the lead from the drone needs it
            behind = self._behind_p_s_m(gamma_drone, start) if cfg.drift_lead_from_drone else 0.0
            ordered = self._predict_drift(ordered, drift_mps, behind)
            head = self._gammas_on_plan(ordered[1 : 1 + filled], start) if filled else None
            fit = self._fit(ordered, start, head=head)
            try:
                self._check_curvature(fit.control_points, ordered)
            except _Refused:
                if cfg.curvature_limit == "constrain":
                    limited = self._fit_limited(ordered, start, head)
                    if limited is not None:
                        return self._grow(limited, start, pts, ordered, t)
                if cfg.kink_smoothing <= 1.0:
                    raise
                # a crease a little sharper than the limit is smoothed, not refused frame
                # after frame (the drone then flies the old plan's end and loses the edge)
                fit = self._fit(ordered, start, cfg.kink_smoothing, head)
                self._check_curvature(fit.control_points, ordered)
        except _Refused as refusal:
            return PlanResult(None, refusal.reason, points=pts, ordered=refusal.ordered)
        return self._grow(fit, start, pts, ordered, t)

    def plan_through(
        self,
        guide: np.ndarray,
        gamma_drone: float,
        t: float | None,
        current_path: Path | None = None,
        drift_mps=None,
    ) -> PlanResult:
        """A path that continues the current one through ``guide`` points (a search turn while
        the boundary is out of view, an approach to a spill seen far ahead), joined C2 like any
        re-plan (eqs. 60-66); before any plan, it starts from ``current_path``. With
        ``drift_mps`` (an approach onto an edge seen), each guide point is moved as a
        re-plan's boundary points are (:meth:`_predict_drift`)."""
        if self.spline is None and current_path is None:
            return PlanResult(None, "no path to continue")
        try:
            start = self._replanning_start(current_path, gamma_drone, 0)
            ordered = np.vstack((start.p_s, np.asarray(guide, dtype=float).reshape(-1, 2)))
            if drift_mps is not None:
                ordered = self._predict_drift(ordered, drift_mps)
            fit = self._fit(ordered, start)
        except _Refused as refusal:
            return PlanResult(None, refusal.reason)
        return self._grow(fit, start, ordered[1:], ordered, t)

    def _replanning_start(self, current_path: Path | None, gamma_drone: float, first_gamma: int):
        """``gamma_s`` (eq. 60), ``p_s``, its heading and the three held points (eq. 62); at
        first sight, the drone's virtual target on its current path starts the spline."""
        cfg = self.config
        if self.spline is None:
            assert current_path is not None
            with np.errstate(over="ignore", invalid="ignore"):  # a huge gamma: checked below
                p, d1 = current_path.derivatives(gamma_drone, 1)
            p_s, heading = np.asarray(p[:2], dtype=float), math.atan2(d1[1], d1[0])
            tangent = unit(heading)
            fixed = np.vstack((p_s - cfg.rho_m * tangent, p_s, p_s + cfg.rho_m * tangent))
            gamma_s = int(first_gamma)
        else:
            gamma_s, fixed = self.spline.replanning_start(gamma_drone)
            p, d1 = self.spline.path().derivatives(float(gamma_s), 1)
            p_s, heading = p[:2], math.atan2(d1[1], d1[0])
        if not (np.all(np.isfinite(fixed)) and math.isfinite(heading)):
            raise _Refused("the re-planning point is not finite")
        return _Start(gamma_s, fixed, p_s, heading)

    def _algorithm_2(self, pts: np.ndarray, start: _Start) -> np.ndarray:
        """Algorithm 2: the points ahead of ``p_s`` (eq. 53), among those the camera could have
        seen from near ``p_s`` (this also keeps absurd coordinates out of the KD-tree)."""
        cfg, p_s = self.config, start.p_s
        with np.errstate(over="ignore", invalid="ignore"):
            near = np.hypot(pts[:, 0] - p_s[0], pts[:, 1] - p_s[1]) <= cfg.max_range_m + 50.0
        ahead = remove_behind(pts[near], p_s, start.heading)
        if len(ahead) < cfg.min_points:
            raise _Refused(f"too few points ahead of p_s ({len(ahead)})")
        return ahead

    def _algorithm_3(self, ahead: np.ndarray, start: _Start, inside_point) -> np.ndarray:
        """Algorithm 3: the chain ordered from ``p_s``; at first sight, only a boundary close
        enough ahead starts the encircling."""
        cfg = self.config
        chain = order_points(
            ahead, start.p_s, cfg.neighbour_radius_m, inside_point, self.spill_side
        )
        near = self._near_view_m  # nothing nearer than this can be seen: allow for it
        if self.spline is None or self.reacquiring:
            limit = self.acquisition_limit_m()
            if chain.link_m > limit:
                raise _Refused(
                    f"boundary seen {chain.link_m:.0f} m ahead; closer than {limit:.0f} m "
                    "needed to start"
                )
        elif chain.link_m > max(cfg.max_link_m, near + 8.0):
            raise _Refused(f"boundary {chain.link_m:.0f} m from the path: another part of it")
        return bounded_join(chain.points, start.heading, cfg.max_join_deg)

    def acquisition_limit_m(self) -> float:
        """How close ahead the boundary must be for a first plan on it [m]: the configured
        range, or just beyond where the last frame's view of the sea began."""
        return max(self.config.acquisition_range_m, self._near_view_m + 3.0)

    def _check_consistency(self, ordered: np.ndarray, start: _Start) -> None:
        jump = self._jump_from_last_plan(ordered[1:], start.gamma_s)
        if jump > self.config.consistency_m:
            raise _Refused(
                f"boundary {jump:.1f} m from the last plan: not the same region", ordered
            )

    def _predict_drift(self, ordered: np.ndarray, drift_mps, behind_m: float = 0.0) -> np.ndarray:
        """Beyond the paper: each point moved to where the drift will have taken it when the
        drone gets there. The drone is ``behind_m`` short of ``p_s`` and flies the moved
        points at the travel speed ``v``: the time ``dL`` to the next point solves
        ``|dp + d dL| = v dL`` (``dp``: the step along the chain seen, ``d``: the drift), so
        a drone running with the drift takes ``|dp| / (v - |d|)``, not ``|dp| / v``. That
        is ``drift_lead_from_drone``; by default the lead is ``s / v`` for the point ``s``
        metres along the chain from ``p_s``."""
        if not (
            self.config.drift_compensation
            and drift_mps is not None
            and np.all(np.isfinite(drift_mps))
        ):
            return ordered
        if not self.config.drift_lead_from_drone:  # from p_s at the travel speed
            ahead_m = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(ordered, axis=0).T))))
            lead_s = ahead_m / self.travel_speed_mps
            ordered = ordered.copy()
            ordered[1:] += lead_s[1:, None] * np.asarray(drift_mps, dtype=float)[None, :]
            return ordered
        v = self.travel_speed_mps
        d = np.asarray(drift_mps, dtype=float)
        size = float(np.hypot(*d))
        if size > 0.8 * v:  # a drift near the drone's speed: the lead would diverge
            d = d * (0.8 * v / size)
        step = np.diff(ordered, axis=0)
        # the first step runs from p_s, which the last plan placed and which stays: the
        # drone's time to reach p_s moves the chain's first point, so it lengthens that step
        step[0] += d * (behind_m / v)
        along = step @ d
        a = v * v - float(d @ d)
        dl = (along + np.sqrt(along * along + a * np.einsum("ij,ij->i", step, step))) / a
        lead_s = np.concatenate(([0.0], np.cumsum(dl))) + behind_m / v
        ordered = ordered.copy()
        ordered[1:] += lead_s[1:, None] * np.asarray(drift_mps, dtype=float)[None, :]
        return ordered

    def _behind_p_s_m(self, gamma_drone: float, start: _Start) -> float:
        """How far the drone's virtual target is short of ``p_s`` along the last plan [m]
        (0 at first sight, when the spline starts at the drone)."""
        if self.spline is None or not math.isfinite(gamma_drone):
            return 0.0
        path = self.spline.path()
        g = min(max(gamma_drone, path.gamma_min), float(start.gamma_s))
        here = path.position(g)[:2]
        return float(np.hypot(*(start.p_s - here)))

    def _fill_gap(
        self, ordered: np.ndarray, start: _Start, t: float | None, drift_mps
    ) -> tuple[np.ndarray, int]:
        """Beyond the paper (``gap_from_plan``): the stretch between ``p_s`` and the chain's
        first point, which this frame could not see (its view begins metres ahead), filled
        with what an earlier frame saw there, moved by the drift since. The newest frame
        whose chain passed within ``gap_max_off_m`` of both ends gives its points between
        them, bent to meet both. Observations only, never the last plan: a plan refitted to
        its own points frame after frame drifts (the regularisation shrinks it each time).
        Nothing changes at first sight or reacquisition, without a time, or when the gap is
        shorter than two spacings of the chain. Returns the points and how many were filled in
        (after ``p_s``)."""
        cfg = self.config
        if not cfg.gap_from_plan or t is None or self.reacquiring or len(ordered) < 3:
            return ordered, 0
        p_s, first = ordered[0], ordered[1]
        spacing = float(np.median(np.hypot(*np.diff(ordered[1:], axis=0).T)))
        if not (spacing > 0 and np.hypot(*(first - p_s)) > 2.0 * spacing):
            return ordered, 0
        drift = (
            np.asarray(drift_mps, dtype=float)
            if drift_mps is not None and np.all(np.isfinite(drift_mps))
            else np.zeros(2)
        )
        for seen_t, chain in reversed(self._seen):
            moved = chain + drift * (t - seen_t)
            to_start = np.hypot(*(moved - p_s).T)
            to_first = np.hypot(*(moved - first).T)
            i, j = int(np.argmin(to_start)), int(np.argmin(to_first))
            if to_start[i] > cfg.gap_max_off_m or to_first[j] > cfg.gap_max_off_m:
                continue
            if j - i < 3:
                return ordered, 0  # that frame saw next to nothing between them either
            # its shape, its ends pinned to p_s and the first point: the offsets at the two
            # ends (noise, a drift estimate a little off) blended along it, so no step
            w = np.linspace(0.0, 1.0, j - i + 1)[:, None]
            fill = moved[i : j + 1] + (1.0 - w) * (p_s - moved[i]) + w * (first - moved[j])
            return np.vstack((p_s, fill[1:-1], ordered[1:])), j - i - 1
        return ordered, 0

    def _gammas_on_plan(self, pts: np.ndarray, start: _Start) -> np.ndarray | None:
        """``p_s``'s gamma (0) and those (from ``gamma_s``) of the last plan's nearest points
        to ``pts``, which lie along it (made non-decreasing: noise moves neighbours'
        projections back a little); None when the last plan is too short to hold them."""
        assert self.spline is not None
        path = self.spline.path()
        g0 = float(start.gamma_s)
        g1 = path.gamma_max
        if g1 - g0 < 0.5:
            return None
        g = np.linspace(g0, g1, int(50 * (g1 - g0)) + 2)
        from scipy.spatial import cKDTree

        _, idx = cKDTree(path.position(g)[:, :2]).query(pts)
        head = np.maximum.accumulate(g[idx] - g0)
        return np.concatenate(([0.0], head)) if len(head) and head[-1] < g1 - g0 else None

    def _remember(self, ordered: np.ndarray, t: float | None) -> None:
        """Keep this frame's chain as seen (for :meth:`_fill_gap`), for ``gap_memory_s``."""
        if t is None or not self.config.gap_from_plan:
            return
        self._seen.append((t, ordered[1:].copy()))
        while self._seen and t - self._seen[0][0] > self.config.gap_memory_s:
            self._seen.popleft()

    def _n_control(self, ordered: np.ndarray) -> int:
        """N_C of eq. 56 for the chain, plus the held points' extra, capped."""
        cfg = self.config
        return min(
            number_of_control_points(chord_length(ordered), cfg.rho_m)
            + cfg.held_control_points_extra,
            cfg.max_control_points,
        )

    def _parameters(self, ordered: np.ndarray, n_control: int, head) -> np.ndarray:
        """Eq. 55's chord-length gammas; with a filled gap (``head``: the gammas of ``p_s``
        and the fill on the last plan, from ``gamma_s``), those first and chord length on
        from there, so that the points the held control points shape sit where the last plan
        put them (chord-length gammas there pull the first free point off: the control
        polygon zigzags, frame after frame)."""
        if head is None or len(head) >= len(ordered) or head[-1] >= n_control - 4:
            return chord_parameters(ordered, n_control)
        k = len(head)
        rest = chord_parameters(ordered[k - 1 :], 4)  # 0..1 by chord length from the last
        return np.concatenate((head, head[-1] + rest[1:] * (n_control - 3 - head[-1])))

    def _fit(self, ordered: np.ndarray, start: _Start, smoothing: float = 1.0, head=None):
        """Eqs. 54-59 and 62: chord-length parameters, N_C, the constrained regularised fit
        (``smoothing``: beta multiplied by it)."""
        cfg = self.config
        n_control = self._n_control(ordered)
        fit = fit_bspline(
            ordered,
            n_control,
            cfg.lam,
            cfg.beta * smoothing,
            fixed=start.fixed,
            gamma=self._parameters(ordered, n_control, head),
        )
        if not np.all(np.isfinite(fit.control_points)):
            raise _Refused("fit is not finite", ordered)
        return fit

    def _fit_limited(self, ordered: np.ndarray, start: _Start, head=None):
        """The fit of :meth:`_fit` with its curvature bounded by ``max_curvature_per_m`` at the
        points :meth:`_check_curvature` checks (a QP, :mod:`encircle.planning.curvature`);
        None when the bound cannot be met (e.g. the held points already bend tighter)."""
        cfg = self.config
        n_control = self._n_control(ordered)
        limited = fit_bspline_limited(
            ordered,
            n_control,
            cfg.lam,
            cfg.beta,
            cfg.max_curvature_per_m,
            fixed=start.fixed,
            gamma=self._parameters(ordered, n_control, head),
        )
        self.constrained_fits += 1
        if not limited.met or not np.all(np.isfinite(limited.fit.control_points)):
            return None
        return limited.fit

    def _check_curvature(self, control: np.ndarray, ordered: np.ndarray) -> None:
        """A fit that bends tighter than ``max_curvature_per_m`` is a kink: refused."""
        check = BSplinePath(control)
        g = np.linspace(0.0, check.gamma_max, 20 * (len(control) - 3) + 1)
        curvature = np.abs(check.curvature(g))
        limit = self.config.max_curvature_per_m
        if not np.all(np.isfinite(curvature)) or curvature.max() > limit:
            raise _Refused(f"kink: curvature {curvature.max():.2f} 1/m > {limit:g}", ordered)

    def _grow(self, fit, start: _Start, pts, ordered, t) -> PlanResult:
        """Algorithm 4 (eqs. 63-66): the first spline, or the old one grown from ``gamma_s``."""
        control, gamma_s = fit.control_points, start.gamma_s
        if self.spline is None:
            self.spline = GrowingSpline(control, gamma_offset=gamma_s)
            appended = control.copy()
        else:
            appended = self.spline.extend(gamma_s, control)
        self._last_t = t
        span = (gamma_s + float(fit.gamma[1]), gamma_s + float(fit.gamma[-1]))
        return PlanResult(
            self.spline.path(), "updated", gamma_s, appended, pts, ordered, fit.rms_m, span
        )


@dataclass(frozen=True)
class _Start:
    """Where a re-plan starts: ``gamma_s``, the held control points, ``p_s`` and its heading."""

    gamma_s: int
    fixed: np.ndarray
    p_s: np.ndarray
    heading: float


class _Refused(Exception):
    """A stage refused the re-plan; the old path stays."""

    def __init__(self, reason: str, ordered: np.ndarray | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.ordered = np.zeros((0, 2)) if ordered is None else ordered
