"""The onboard boundary planner (paper sec. 6): pixels or points in, a new path (or a reason) out.

One call of :meth:`BoundaryPlanner.update` does what the paper's quadrotor does at 1 Hz: boundary
pixels to sea-surface points (eq. 52), Algorithm 2, Algorithm 3, the fit of eqs. 54-62 and the
concatenation of Algorithm 4. It takes numbers and returns numbers (no simulator, clock or file),
so a real drone can feed it its images and navigation poses. It never returns a path with a NaN
or a kink: a fit that is not finite, or that bends tighter than ``max_curvature_per_m``, is
refused and the old path kept, with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from encircle.geometry.paths import BSplinePath, Path
from encircle.perception.camera import Camera, CameraPose
from encircle.perception.detection import Detection
from encircle.planning.fitting import (
    chord_length,
    chord_parameters,
    fit_bspline,
    number_of_control_points,
)
from encircle.planning.growing import GrowingSpline
from encircle.planning.pointcloud import order_points, remove_behind


@dataclass(frozen=True)
class PlannerConfig:
    neighbour_radius_m: float = 0.6  # N_J (Table A1)
    lam: float = 0.05  # lambda, weight of int |C'|^2 (Table A1)
    beta: float = 0.01  # beta, weight of int |C''|^2 (Table A1)
    rho_m: float = 4.0  # metres per control point (eq. 56; "1/rho = 4.0", see facts.md)
    rate_hz: float = 1.0  # re-planning rate
    min_points: int = 15  # fewer ordered points than this: no update
    max_range_m: float = 150.0  # farther points are dropped (grazing pixels are inaccurate)
    max_curvature_per_m: float = 1.0  # a tighter bend is a kink: refused
    spill_side: str = "right"  # side of the direction of travel where the spill lies
    max_control_points: int = 60  # cap per fit (long visible spans)
    # Eq. 56 counts the three held control points of eq. 62, which add no freedom to the new
    # fit: adding them back gives one free control point per rho metres (0: eq. 56 literally).
    held_control_points_extra: int = 3
    # First sight: start encircling only once the boundary is this close ahead of p_s, so that
    # the first path is not a long straight approach to a far edge seen at a grazing angle.
    acquisition_range_m: float = 10.0
    # First sight: the detected region must cover at least this much sea [m^2]; a buoy or a
    # small red patch is not the spill to encircle.
    acquisition_min_area_m2: float = 50.0
    # While encircling, a new chain must agree with the last plan where they overlap (median
    # distance below this [m]): a jump means another red patch, not the spill's boundary moved.
    consistency_m: float = 3.0
    consistency_span_m: float = 20.0  # compared over the chain's first metres
    # Speed the drone flies the path at [m/s]: with a drift estimate, a point seen s metres
    # ahead is moved by drift * s / speed, where the spill will be when the drone gets there.
    travel_speed_mps: float = 0.5

    def __post_init__(self) -> None:
        for name in (
            "neighbour_radius_m",
            "rho_m",
            "rate_hz",
            "max_range_m",
            "max_curvature_per_m",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"planner.{name}: must be > 0, got {value!r}")
        if self.lam < 0 or self.beta < 0:
            raise ValueError("planner.lam and planner.beta must be >= 0")
        if self.spill_side not in ("left", "right"):
            raise ValueError(
                f"planner.spill_side: must be 'left' or 'right', got {self.spill_side!r}"
            )
        if self.max_control_points < 4:
            raise ValueError("planner.max_control_points: must be >= 4")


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

    @property
    def updated(self) -> bool:
        return self.path is not None


class BoundaryPlanner:
    def __init__(self, config: PlannerConfig | None = None, camera: Camera | None = None) -> None:
        self.config = config or PlannerConfig()
        self.camera = camera or Camera()
        self.spline: GrowingSpline | None = None
        self._last_t: float | None = None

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
        if self.spline is None and detection.region_centroid is not None:
            area = self._ground_area(detection, pose)
            if not area >= self.config.acquisition_min_area_m2:
                return PlanResult(None, f"region of {area:.0f} m^2 too small to be the spill")
        points, _ = self.camera.pixel_to_plane(pixels, pose, self.config.max_range_m)
        inside = None
        if detection.region_centroid is not None:
            c, ok = self.camera.pixel_to_plane(
                np.asarray(detection.region_centroid)[None], pose, 10 * self.config.max_range_m
            )
            inside = c[0] if ok[0] else None
        return self.update_from_points(
            points,
            current_path,
            gamma_drone,
            inside,
            t,
            first_gamma,
            drift_mps,
            check_consistency=detection.regions > 1,
        )

    def _jump_from_last_plan(self, chain: np.ndarray, gamma_s: int) -> float:
        """Median distance from the chain's points to the last plan ahead of ``gamma_s``, over
        the part of the chain the last plan covers (0 when they do not overlap)."""
        from scipy.spatial import cKDTree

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
        pts = (
            np.asarray(points, dtype=float).reshape(-1, 2) if np.size(points) else np.zeros((0, 2))
        )
        pts = pts[np.isfinite(pts).all(axis=1)]
        if not math.isfinite(gamma_drone):
            return PlanResult(None, "gamma of the drone is not finite", points=pts)
        if len(pts) < cfg.min_points:
            return PlanResult(None, f"too few boundary points ({len(pts)})", points=pts)
        if self.spline is None:
            p, d1 = current_path.derivatives(gamma_drone, 1)
            p_s, heading = np.asarray(p[:2], dtype=float), math.atan2(d1[1], d1[0])
            tangent = np.array([math.cos(heading), math.sin(heading)])
            fixed = np.vstack((p_s - cfg.rho_m * tangent, p_s, p_s + cfg.rho_m * tangent))
            gamma_s = int(first_gamma)
        else:
            gamma_s, fixed = self.spline.replanning_start(gamma_drone)
            path = self.spline.path()
            p, d1 = path.derivatives(float(gamma_s), 1)
            p_s, heading = p[:2], math.atan2(d1[1], d1[0])
        if not (np.all(np.isfinite(fixed)) and math.isfinite(heading)):
            return PlanResult(None, "the re-planning point is not finite", points=pts)
        # only points the camera could have seen from near p_s (this also keeps absurd
        # coordinates out of the KD-tree)
        with np.errstate(over="ignore", invalid="ignore"):
            near = np.hypot(pts[:, 0] - p_s[0], pts[:, 1] - p_s[1]) <= cfg.max_range_m + 50.0
        ahead = remove_behind(pts[near], p_s, heading)
        if len(ahead) < cfg.min_points:
            return PlanResult(None, f"too few points ahead of p_s ({len(ahead)})", points=pts)
        chain = order_points(ahead, p_s, cfg.neighbour_radius_m, inside_point, cfg.spill_side)
        if self.spline is None and chain.link_m > cfg.acquisition_range_m:
            reason = (
                f"boundary seen {chain.link_m:.0f} m ahead; closer than "
                f"{cfg.acquisition_range_m:g} m needed to start"
            )
            return PlanResult(None, reason, points=pts)
        ordered = chain.points
        if check_consistency and self.spline is not None and len(ordered) > 2:
            jump = self._jump_from_last_plan(ordered[1:], gamma_s)
            if jump > cfg.consistency_m:
                return PlanResult(
                    None,
                    f"boundary {jump:.1f} m from the last plan: not the same region",
                    points=pts,
                    ordered=ordered,
                )
        if len(ordered) - 1 < cfg.min_points:
            return PlanResult(
                None,
                f"ordered chain too short ({len(ordered) - 1} points)",
                points=pts,
                ordered=ordered,
            )
        if drift_mps is not None and np.all(np.isfinite(drift_mps)):
            ahead_m = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(ordered, axis=0).T))))
            lead_s = ahead_m / cfg.travel_speed_mps
            ordered = ordered.copy()
            ordered[1:] += lead_s[1:, None] * np.asarray(drift_mps, dtype=float)[None, :]
        n_control = min(
            number_of_control_points(chord_length(ordered), cfg.rho_m)
            + cfg.held_control_points_extra,
            cfg.max_control_points,
        )
        fit = fit_bspline(
            ordered,
            n_control,
            cfg.lam,
            cfg.beta,
            fixed=fixed,
            gamma=chord_parameters(ordered, n_control),
        )
        control = fit.control_points
        if not np.all(np.isfinite(control)):
            return PlanResult(None, "fit is not finite", points=pts, ordered=ordered)
        check = BSplinePath(control)
        g = np.linspace(0.0, check.gamma_max, 20 * (len(control) - 3) + 1)
        curvature = np.abs(check.curvature(g))
        if not np.all(np.isfinite(curvature)) or curvature.max() > cfg.max_curvature_per_m:
            reason = f"kink: curvature {curvature.max():.2f} 1/m > {cfg.max_curvature_per_m:g}"
            return PlanResult(None, reason, points=pts, ordered=ordered)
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
