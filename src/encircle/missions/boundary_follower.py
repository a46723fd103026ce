"""The drone's onboard part of the encircling mission: frame in, new path out and shared.

At the planner's rate the drone gets a camera frame. It detects the boundary, re-plans with
the pose its navigation gives (never the truth), and, when the planner accepts the new path,
follows it and publishes it to the team. The first accepted plan replaces the search path:
every vehicle's gamma is rebased onto the spline
(``new = gamma_s + (gamma - gamma_drone) |C'_search| / |C'_spline|``), so the formation
carries over. Control points every vehicle has passed (by the drone's estimates of the team's
gammas) are dropped.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from encircle.contracts import Detector
from encircle.coordination.messages import PathUpdate
from encircle.coordination.network import Network
from encircle.coordination.path_sharing import KEEP_BEHIND_SEGMENTS, PathSharing
from encircle.geometry.frames import unit
from encircle.geometry.paths import Path
from encircle.perception.camera import CameraPose
from encircle.perception.detection import Detection
from encircle.planning.altitude import AltitudeGovernor
from encircle.planning.continuation import join_line, search_spiral, turn_towards
from encircle.planning.drift import DriftEstimator, drift_prior, wind_at_10m, wind_from_disturbance
from encircle.planning.gimbal import GimbalGovernor
from encircle.planning.growing import GrowingSpline
from encircle.planning.planner import BoundaryPlanner, PlanResult, refusal_kind

if TYPE_CHECKING:
    from encircle.missions.search import OperatingArea
    from encircle.sim.agents import QuadrotorAgent

log = logging.getLogger(__name__)

APPROACH_HOLD_M = 3.0  # an approach plan is kept while the edge seen stays this near its line
APPROACH_HOLD_DEG = 15.0  # ... and this near its direction
#: refusals of a near edge that a lost drone answers by joining it (see ``_approach``)
REJOIN_NEAR = ("wrong_side",)
REJOIN_MAX_M = 30.0  # a lost drone joins an edge seen at most this far ahead [m]
REJOIN_DEG = 70.0  # the angle at which a lost drone joins the edge it sees again [deg]


def _in_view(result: PlanResult, min_points: int) -> bool:
    """The frame showed the spill: a region inside it and enough of its edge."""
    return result.inside is not None and len(result.points) >= min_points


def _length(path: Path, lo: float, hi: float) -> float:
    """Arc length of ``path`` from gamma ``lo`` to ``hi`` [m] (0 if ``hi <= lo``)."""
    if hi <= lo:
        return 0.0
    g = np.linspace(lo, hi, max(2, int(8 * (hi - lo)) + 2))
    return float(np.sum(np.hypot(*np.diff(path.position(g), axis=0).T)))


@dataclass
class PlanOutcome:
    """One frame's processing: the detection, the planner's answer and what it cost."""

    detection: Detection
    result: PlanResult
    first: bool  # this was the first accepted plan (the switch from the search path)
    detection_ms: float
    planner_ms: float
    #: what the accepted plan is: "boundary" (from the frame), "approach" (towards a spill
    #: seen far ahead), "search" (a turn while the boundary is out of view)
    kind: str = "boundary"
    #: the altitude decided on for this frame [m] (dynamic altitude; None: not asked)
    altitude_target: float | None = None
    #: the camera's tilt decided on for this frame [deg] (its gimbal; None: not asked)
    gimbal_tilt_deg: float | None = None
    #: why the plan from the frame itself was refused ("" when it was accepted): an approach
    #: or a search plan accepted in its place still counts as a refusal of the frame
    boundary_refused: str = ""


MAX_DRIFT_MPS = 2.0  # faster than any slick drifts (about 4 knots) [m/s]


class BoundaryFollower:
    """Detector + planner + path publishing on the drone (its agent gives navigation)."""

    def __init__(
        self,
        drone: QuadrotorAgent,
        detector: Detector,
        planner: BoundaryPlanner,
        sharing: PathSharing,
        area: OperatingArea | None = None,
    ) -> None:
        self.drone = drone
        self.detector = detector
        self.planner = planner
        self.sharing = sharing
        self.area = area
        self.seq = 0
        #: the last plan from the boundary (before first sight: the spill last in view)
        self.last_seen_t: float | None = None
        self.first_sight_t: float | None = None  # the first plan from the boundary
        self.lost_since: float | None = None  # the boundary is out of view since
        self.lost_episodes: list[tuple[float, float]] = []
        self.continuations = 0
        self._approached = False  # an approach plan was made before first sight
        self._rejoining = False  # a lost drone is flying onto an edge it saw (see _approach)
        self._approach_line: tuple[np.ndarray, np.ndarray] | None = None  # the edge it joins
        self.last_inside: np.ndarray | None = None  # where the spill was last seen
        self._last_frame_t: float | None = None
        cfg = planner.config
        self.drift_estimator = DriftEstimator(
            cfg.drift_lag_s,
            memory_s=cfg.drift_memory_s,
            heading_bias_std_deg=cfg.drift_heading_bias_std_deg,
            registration=cfg.drift_registration,
        )
        spec = drone.spec
        camera = planner.camera  # the calibrated camera
        #: the drone's altitude from what it sees (issue 16; inactive when fixed)
        self.altitude = AltitudeGovernor(spec.altitude_control, spec.altitude_m, camera)
        #: the camera's tilt from what it sees (issue 16; inactive when fixed)
        self.gimbal = GimbalGovernor(spec.camera.gimbal, camera)
        self.drift = np.full(2, np.nan)  # the spill's drift [m/s] as the drone estimates it
        #: the same, unbiased and noisier (DriftEstimator.unbiased): for long averages
        self.drift_unbiased = np.full(2, np.nan)

    def on_frame(
        self, image: np.ndarray, t: float, network: Network, stamp: float | None = None
    ) -> PlanOutcome:
        """A camera image: detect the boundary in it, then :meth:`on_detection`."""
        t1 = time.perf_counter()
        detection = self.detector.detect(image)
        return self.on_detection(detection, t, network, 1e3 * (time.perf_counter() - t1), stamp)

    def on_detection(
        self,
        detection: Detection,
        t: float,
        network: Network,
        detection_ms: float = 0.0,
        stamp: float | None = None,
    ) -> PlanOutcome:
        """A detection (from the image, or computed from geometry) handled at time ``t``:
        re-plan, follow, share. ``stamp`` is the frame's time by the camera's clock when it
        arrives late: the pose is the navigation's at that time, not now."""
        drone = self.drone
        t2 = time.perf_counter()
        if stamp is None:
            position, attitude = drone.estimated_pose(t)
        else:
            position, attitude = drone.estimated_pose_at(stamp)
        tilt = drone.gimbal_tilt_at(t if stamp is None else stamp)
        roll, pitch, yaw = attitude
        if drone.spec.camera.gimbal.stabilized:  # the gimbal holds the camera level
            roll = pitch = 0.0
        pose = CameraPose((position[0], position[1], position[2]), roll, pitch, yaw, tilt)
        gamma_d = drone.gamma_at(t)
        first = self.planner.spline is None
        drift = self._drift_now()
        self._drift_area(drift, t)
        result = self.planner.update(
            detection, pose, drone.reference, gamma_d, t=t, drift_mps=drift
        )
        self._observe_drift(t, result, drift)
        seen = result  # the frame's own points (before an approach or a search replaces it)
        kind = "boundary"
        if result.updated:
            self._found(t, result)
        elif self.planner.config.reacquisition:
            refused = result
            if first or self.first_sight_t is None:
                result = self._approach(result, gamma_d, t)
                kind = "approach"
                if self._approached and _in_view(refused, self.planner.config.min_points):
                    # where and when an approaching drone last saw the spill: a search
                    # turns back there if it is lost from view before first sight
                    self.last_seen_t, self.last_inside = t, refused.inside
                if not result.updated and self._approached:
                    if self._near_area_edge(gamma_d):
                        # an approach plan flown past a spill it never reached would leave
                        # the operating area: turn back into it as a lost drone does
                        result = self._continue(refused, gamma_d, t, turn_back=True)
                    else:
                        # the spill out of view for lost_after_s, or the approach plan run
                        # out: search where it was seen, as a lost drone does, rather than
                        # fly the plan's straight extrapolation until the area's edge
                        # (039-ragged-375m seed 0 under constrain: 600 s, out of the area)
                        result = self._continue(refused, gamma_d, t)
                    kind = "search"
            else:
                if self.lost_since is not None and not self._near_area_edge(gamma_d):
                    # lost, and the frame shows the edge: fly onto it the way the encircling
                    # goes, as before first sight, rather than search on past it
                    # a camera tilted down sees the edge beside or behind the drone too
                    beside = pose.gimbal_tilt_deg < 0.0
                    result = self._approach(refused, gamma_d, t, rejoin=True, beside=beside)
                    kind = "approach"
                if not result.updated:
                    result, kind = self._continue(refused, gamma_d, t), "search"
            if not result.updated:
                result, kind = refused, "boundary"
        t3 = time.perf_counter()
        outcome = PlanOutcome(detection, result, first, detection_ms, 1e3 * (t3 - t2), kind)
        outcome.boundary_refused = "" if seen.updated else seen.reason
        if result.updated:
            self._follow_and_share(result, gamma_d, first, t, network)
        if self.altitude.active and self.first_sight_t is not None:
            target = self.altitude.decide(t, seen.points, position, self.lost_since is not None)
            drone.set_altitude(target, self.altitude.config.climb_rate_mps)
            outcome.altitude_target = float(target)
        if self.gimbal.active and self.first_sight_t is not None:
            tilt = self.gimbal.decide(
                t, len(detection.pixels) > 0, seen.points, pose, self.lost_since
            )
            drone.set_gimbal(tilt, t)
            outcome.gimbal_tilt_deg = tilt
        return outcome

    # -- the spill's drift --------------------------------------------------------------------
    def _prior(self) -> np.ndarray:
        """The team's water current plus the assumed share of the wind the drone feels."""
        drone, cfg = self.drone, self.planner.config
        current = np.asarray(drone.current_estimate(), dtype=float)
        params = drone.spec.params
        wind = wind_from_disturbance(
            drone.law.disturbance_estimate,
            drone.nav.velocity,
            params.drag_linear_per_s,
            params.drag_quadratic_per_m,
        )
        wind10 = wind_at_10m(wind, float(drone.nav.position[2]))
        return drift_prior(current, wind10, cfg.assumed_wind_drift_factor)

    def _drift_now(self) -> tuple[float, float]:
        if not self.planner.config.drift_estimation:
            c = self.drone.current_estimate()
            return float(c[0]), float(c[1])
        if not np.all(np.isfinite(self.drift)):
            self.drift = self._prior()
        return float(self.drift[0]), float(self.drift[1])

    def _observe_drift(self, t: float, result: PlanResult, drift: tuple[float, float]) -> None:
        if self.planner.config.drift_estimation and len(result.points) >= 10:
            self.drift = self.drift_estimator.update(
                t, result.points, self._prior(), result.viewpoint
            )
            self.drift_unbiased = self.drift_estimator.unbiased.copy()

    @property
    def map_drift(self) -> np.ndarray:
        """The drift the closed map is carried by and takes its prior from: the unbiased
        estimate (averaged over minutes there, so its noise matters less than its bias),
        else the planner's."""
        u = self.drift_unbiased
        return u if np.all(np.isfinite(u)) else self.drift

    # -- lost boundary: search on, inside the operating area ---------------------------------
    def _found(self, t: float, result: PlanResult) -> None:
        if self.first_sight_t is None:
            self.first_sight_t = t
        if result.inside is not None:
            self.last_inside = result.inside
        if self.lost_since is not None:
            self.lost_episodes.append((self.lost_since, t))
            self.lost_since = None
        self.planner.reacquiring = False
        self._rejoining = False
        self.last_seen_t = t

    def _drift_area(self, drift: tuple[float, float], t: float) -> None:
        """The area drifts with the reported drift until first sight, the estimate after."""
        if self.area is not None and self._last_frame_t is not None:
            velocity = drift if self.detected else self.area.reported_drift
            if not (np.all(np.isfinite(velocity)) and np.hypot(*velocity) <= MAX_DRIFT_MPS):
                # an absurd estimate (the first, with no prior, once (-216, -429) m/s) moved
                # the area 480 m away for good: every vehicle was outside it from then on
                velocity = self.area.reported_drift
            self.area.drift(velocity, t - self._last_frame_t)
        self._last_frame_t = t

    def _approach(
        self,
        refused: PlanResult,
        gamma_d: float,
        t: float,
        rejoin: bool = False,
        beside: bool = False,
    ) -> PlanResult:
        """Before first sight: the spill is in view but too far to start on its edge. Fly onto
        the edge seen ahead, along it the way the encircling goes (the spill on its side), so
        that the first plan on the edge is not a right-angle turn; first sight then comes when
        the edge is close ahead of the re-planning start.

        ``rejoin``: the boundary was lost after first sight and the frame shows it again. The
        same, and also when the edge is near but the planner could not take it: every arm
        it sees has the spill on the wrong side (the drone ran on past a tight bend): the
        join turns onto the right arm. Only an edge within ``REJOIN_MAX_M``.

        ``beside``: the frame was taken with the camera tilted down (a gimbal), so the edge
        may lie beside or behind the drone: the join is made onto it wherever it lies, near
        or far, since the planner refuses an edge behind the re-planning start (with the
        gimbal sweeping while lost, 0 -> 48 such refusals and 139 -> 233 s lost on
        001-inlet-131m seed 2)."""
        cfg = self.planner.config
        if refused.inside is None or len(refused.points) < cfg.min_points:
            return refused
        path = self.drone.reference
        spline = self.planner.spline
        if spline is None:  # the first approach plan starts at the drone's virtual target
            p, d1 = path.derivatives(gamma_d, 1)
        else:
            # a later one from the re-planning start p_s (eq. 60), as every re-plan does:
            # guide points from the drone's own point began behind p_s, and the fit through
            # p_s and them doubled back (encircle-team seed 3: 388 degrees within 6
            # segments), a loop the held control points then kept
            gamma_s, _ = spline.replanning_start(gamma_d)
            p, d1 = spline.path().derivatives(float(gamma_s), 1)
        p, heading = np.asarray(p[:2], dtype=float), math.atan2(d1[1], d1[0])
        edge = _widest_cluster(refused.points)  # the spill's edge, not a small red patch
        ahead = edge if beside else edge[(edge - p) @ np.array([d1[0], d1[1]]) > 0]
        if len(ahead) < cfg.min_points:
            return refused
        d = np.hypot(*(ahead - p).T)
        target = ahead[int(np.argmin(d))]
        distance, limit = float(d.min()), self.planner.acquisition_limit_m()
        near = rejoin and (beside or refusal_kind(refused.reason) in REJOIN_NEAR)
        if distance < limit and not near:
            return refused  # close enough: first sight is the planner's to decide
        if rejoin and distance > REJOIN_MAX_M:
            # farther, it is another part of the spill across a bay or past a tip (a 431 m
            # crescent: chasing the far horn across the bay, 118 s lost against 25 s for the
            # search turn back to where the spill was last seen)
            return refused
        direction = _edge_direction(edge, target, refused.inside, self.planner.spill_side)
        if distance > 2.0 * limit and self._holds_approach(path, gamma_d, target, direction):
            return refused  # the plan flown already leads onto this edge
        if direction is None:
            guide = turn_towards(p, heading, target, cfg.reacquire_radius_m, distance)
        else:
            length = distance + cfg.min_ahead_m
            radius, join_deg = cfg.reacquire_radius_m, 45.0
            if rejoin:
                # the edge may run back past the drone (it overshot a bend): the join must
                # take in the whole turn (R times its angle) and the way back onto the line
                # from up to 2R beyond it at 45 degrees (2.8 R), or the plan ends mid-turn
                turn = math.acos(max(-1.0, min(1.0, float(direction @ unit(heading)))))
                length += cfg.reacquire_radius_m * (turn + 3.0)
                # at 0.5 m/s a 45-degree join from 20 m off takes a minute; the planner takes
                # the edge once it is near (a chain abeam is joined by bounded_join), so a
                # lost drone heads for it more directly, as the search turn does
                radius, join_deg = max(4.0, min(radius, 0.4 * distance)), REJOIN_DEG
            guide = join_line(p, heading, target, direction, radius, length, join_deg)
        led = np.asarray(self._drift_now()) if cfg.approach_drift_lead else None
        result = self.planner.plan_through(guide, gamma_d, t, current_path=path, drift_mps=led)
        if result.updated:
            self.planner.reacquiring = True  # the first plan on the edge meets first-sight rules
            self._approached = True
            self._rejoining = rejoin
            self._approach_line = None if direction is None else (target, direction)
            log.debug("t=%.0f s: approaching the spill seen %.0f m ahead", t, distance)
        return result

    def _holds_approach(
        self, path: Path, gamma_d: float, target: np.ndarray, direction: np.ndarray | None
    ) -> bool:
        """The approach plan being flown joins the line just seen (its point within
        ``APPROACH_HOLD_M`` of it, its direction within ``APPROACH_HOLD_DEG``) and has
        ``min_ahead_m`` left: re-planned every frame from ``p_s``, which its C2 join holds on
        the old plan's curvature, the approach weaves (encircle-team seed 3 at 1 m/s: 8 m
        swings, creeping towards an edge it never reached in 260 s). Asked only while the
        edge is far (over twice the acquisition limit): nearer, the join needs each frame's
        view (held there too, paper-encircle seeds 0 and 3 lost the edge after first sight)."""
        line = self._approach_line
        if line is None or direction is None or self.planner.spline is None:
            return False
        point, old = line
        if float(direction @ old) < math.cos(math.radians(APPROACH_HOLD_DEG)):
            return False
        normal = np.array([-old[1], old[0]])
        if abs(float((target - point) @ normal)) > APPROACH_HOLD_M:
            return False
        return _length(path, gamma_d, path.gamma_max) >= self.planner.config.min_ahead_m

    def _continue(
        self, refused: PlanResult, gamma_d: float, t: float, turn_back: bool = False
    ) -> PlanResult:
        """The plan was refused: if the boundary has been out of view for a while, or the path
        ahead runs out, turn towards where the spill was last seen (the fixed camera looks
        ahead: heading for the spill brings its edge into view), back into the operating area
        when near its edge, and on a widening spiral once that place has been reached."""
        cfg, spline = self.planner.config, self.planner.spline
        assert spline is not None
        path = spline.path()
        ahead_m = _length(path, gamma_d, path.gamma_max)
        since = t - (self.last_seen_t if self.last_seen_t is not None else t)
        just_lost = turn_back  # at the operating area's edge: replace the plan now
        if self._rejoining and len(refused.points) < cfg.min_points:
            # the edge a lost drone was flying onto has left the view (a sliver seen far
            # ahead, or the turn onto it): search again now rather than fly the rest of a
            # long join into empty sea (a 242 m crescent: 160 s out of view that way)
            self._rejoining = False
            just_lost = True
        if self.lost_since is None and (
            turn_back or since >= cfg.lost_after_s or ahead_m < cfg.min_ahead_m
        ):
            self.lost_since = t
            self.planner.reacquiring = True
            just_lost = True  # the rest of the old plan is a guess: replace it now
            log.debug("t=%.0f s: boundary lost (%s)", t, refused.reason)
        if self.lost_since is None or (ahead_m >= cfg.min_ahead_m and not just_lost):
            return refused
        gamma_s, _ = spline.replanning_start(gamma_d)
        p, d1 = path.derivatives(float(gamma_s), 1)
        heading = math.atan2(d1[1], d1[0])
        side = -1.0 if self.planner.spill_side == "right" else 1.0
        target = self._search_target(p, cfg.reacquire_radius_m)
        if target is not None:
            distance = float(np.hypot(*(target - p[:2])))
            radius = max(4.0, min(cfg.reacquire_radius_m, 0.4 * distance))
            guide = turn_towards(p, heading, target, radius, cfg.continuation_m)
        else:
            travelled = self.planner.travel_speed_mps * (t - self.lost_since)
            radius = math.sqrt(
                cfg.reacquire_radius_m**2 + cfg.reacquire_growth_m * travelled / math.pi
            )
            guide = search_spiral(
                p, heading, side, radius, cfg.reacquire_growth_m, cfg.continuation_m
            )
        result = self.planner.plan_through(guide, gamma_d, t)
        if result.updated:
            self.continuations += 1
        return result

    def _near_area_edge(self, gamma_d: float) -> bool:
        """The drone's reference point is within two search radii of the operating area's edge
        (where a lost drone turns back into it)."""
        if self.area is None:
            return False
        p = self.drone.reference.position(gamma_d)[:2]
        return self.area.distance_to_edge(p) < 2.0 * self.planner.config.reacquire_radius_m

    def _search_target(self, p: np.ndarray, radius_m: float) -> np.ndarray | None:
        """Where a lost drone heads: back into the operating area when near its edge, else to
        where the spill was last seen until it gets there (then None: spiral)."""
        if self.area is not None and self.area.distance_to_edge(p) < 2.0 * radius_m:
            return self.area.centre_now()
        if self.last_inside is not None:
            drift = np.asarray(
                self._drift_now()
                if self.planner.config.reacquire_with_drift
                else self.drone.current_estimate(),
                dtype=float,
            )
            since = (
                0.0 if self.last_seen_t is None else (self._last_frame_t or 0.0) - self.last_seen_t
            )
            target = self.last_inside + (drift * since if np.all(np.isfinite(drift)) else 0.0)
            if float(np.hypot(*(target - p[:2]))) > radius_m:
                return target
        return None

    def finish(self, t: float) -> None:
        """The run ends: close an open lost-boundary episode."""
        if self.lost_since is not None:
            self.lost_episodes.append((self.lost_since, t))
            self.lost_since = None

    def _follow_and_share(
        self, result: PlanResult, gamma_d: float, first: bool, t: float, network: Network
    ) -> None:
        drone, spline = self.drone, self.planner.spline
        assert spline is not None and result.path is not None and result.gamma_s is not None
        if first:
            tangent = result.path.first_derivative(float(result.gamma_s))
            scale = drone.tangent_norm(gamma_d) / max(float(np.hypot(*tangent)), 1e-9)
            drone.set_reference(result.path, (gamma_d, float(result.gamma_s), scale))
            rebase: tuple[float, float] | None = (gamma_d, scale)
            points = spline.control_points.copy()
        else:
            drone.set_reference(result.path)
            rebase = None
            points = spline.control_points[result.gamma_s - spline.gamma_offset :].copy()
        self.seq += 1
        drift = (float(self.drift[0]), float(self.drift[1]))
        msg = PathUpdate(drone.agent_id, t, self.seq, int(result.gamma_s), points, rebase, drift)
        self.sharing.publish(msg, network, t)
        self._drop_passed(t)

    def _drop_passed(self, t: float) -> None:
        """Drop the control points behind the slowest vehicle the drone knows of."""
        slowest = self.drone.gamma_at(t)
        coordinator = self.drone.coordinator
        if coordinator is not None:
            for name in coordinator.neighbours:
                slowest = min(slowest, coordinator.estimate(name))
        assert self.planner.spline is not None
        self.planner.spline.drop_passed(slowest, KEEP_BEHIND_SEGMENTS)

    @property
    def detected(self) -> bool:
        return self.planner.spline is not None

    def path_samples(self, per_point: int) -> np.ndarray | None:
        """The planned path sampled ``per_point`` times per control point (for logs)."""
        return spline_samples(self.planner.spline, per_point)


def spline_samples(spline: GrowingSpline | None, per_point: int) -> np.ndarray | None:
    """A growing spline sampled ``per_point`` times per control point (None: no spline)."""
    if spline is None:
        return None
    path = spline.path()
    g = np.linspace(path.gamma_min, path.gamma_max, per_point * len(spline.control_points))
    return path.position(g)


def _widest_cluster(points: np.ndarray, link_m: float = 3.0) -> np.ndarray:
    """The points of the widest connected group (points within ``link_m`` linked): a frame may
    hold buoys, debris or glint beside the spill, and their few metres of edge must not be
    mistaken for the spill's when the drone decides where to head."""
    if len(points) < 2:
        return points
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    graph = cKDTree(points).sparse_distance_matrix(
        cKDTree(points), link_m, output_type="coo_matrix"
    )
    n, labels = connected_components(graph, directed=False)
    if n == 1:
        return points
    spans = [float(np.ptp(points[labels == k], axis=0).max()) for k in range(n)]
    return points[labels == int(np.argmax(spans))]


def _edge_direction(
    edge: np.ndarray, point: np.ndarray, inside: np.ndarray, spill_side: str, reach_m: float = 8.0
) -> np.ndarray | None:
    """The edge's direction at ``point`` (the principal axis of the edge points within
    ``reach_m``), pointing the way the encircling goes: with ``inside`` on ``spill_side``."""
    near = edge[np.hypot(*(edge - point).T) <= reach_m]
    if len(near) < 3:
        return None
    centred = near - near.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    if sv[0] <= 1e-9:
        return None
    t = vt[0]
    to_inside = np.asarray(inside, dtype=float) - point
    left = t[0] * to_inside[1] - t[1] * to_inside[0] > 0  # inside lies left of t
    if left == (spill_side == "right"):
        t = -t
    return t
