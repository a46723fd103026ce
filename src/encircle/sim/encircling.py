"""The encircling mission (paper sec. 8.3): search, first sight, 1 Hz re-planning, path sharing.

The drone flies its search pattern with the team in formation. At the planner's rate it takes a
frame (rendered from its true pose), detects the boundary and re-plans with the pose its
navigation gives. The first successful plan replaces the search path: every vehicle's gamma is
rebased onto the spline (``new = gamma_s + (gamma - gamma_drone) * |C'_search| / |C'_spline|``),
so the formation carries over. Every later plan grows the spline; the drone sends the control
points from ``gamma_s`` on (the held three first) to its neighbours, who keep their own copy and
pass the update on. The spill evolves at its own rate; its true boundary serves the metrics and
the stopping rule (laps about the spill) only.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import shapely

from encircle.coordination.messages import PathUpdate
from encircle.geometry.paths import Path, lawn_mower
from encircle.io.outline import read_outline
from encircle.perception.camera import Camera, CameraPose, Intrinsics, Mount
from encircle.perception.detection import RedThresholdCanny
from encircle.perception.rendering import FrameRenderer
from encircle.planning.growing import GrowingSpline
from encircle.planning.planner import BoundaryPlanner, PlannerConfig
from encircle.sim.scenario import QuadrotorSpec, Scenario, SearchSpec
from encircle.world.shapes import irregular_spill
from encircle.world.spill import SpillConfig, SpillField

KEEP_BEHIND_SEGMENTS = 4  # spline segments kept behind the slowest vehicle


def spill_outline(scenario: Scenario) -> tuple[np.ndarray, tuple[float, float] | None]:
    """The initial outline in the local frame and the WGS84 origin used (if any)."""
    spill = scenario.spill
    origin = scenario.world.origin
    if spill.outline is not None:
        given = (origin.lat, origin.lon) if origin is not None else None
        return read_outline(spill.outline, given)
    outline = irregular_spill(
        spill.length_m,
        spill.width_m,
        spill.center,
        crease_depth=spill.crease_depth,
        rotation=math.radians(spill.rotation_deg),
    )
    return outline, (origin.lat, origin.lon) if origin is not None else None


def auto_search(outline: np.ndarray, spec: SearchSpec) -> Path:
    """A lawn-mower that starts ``standoff_m`` outside the spill's extent and crosses it.

    In the frame of the legs (``heading_deg``), the first leg runs at a quarter of the spill's
    width, from ``standoff_m`` before its extent to ``standoff_m`` past it.
    """
    h = math.radians(spec.heading_deg)
    c, s = math.cos(h), math.sin(h)
    along = outline @ np.array([c, s])
    across = outline @ np.array([-s, c])
    lo_u, hi_u = along.min(), along.max()
    lo_v, hi_v = across.min(), across.max()
    u0, v0 = lo_u - spec.standoff_m, lo_v + 0.25 * (hi_v - lo_v)
    start = u0 * np.array([c, s]) + v0 * np.array([-s, c])
    length = (hi_u - lo_u) + 2.0 * spec.standoff_m
    return lawn_mower(start, h, length, spec.spacing_m, spec.n_legs, "left")


def camera_of(spec: QuadrotorSpec) -> Camera:
    cam = spec.camera
    return Camera(
        Intrinsics(cam.width_px, cam.height_px, cam.fx, cam.fy, cam.cx, cam.cy),
        Mount(tuple(cam.mount_offset_m), cam.mount_pitch_deg),
    )


@dataclass
class EncirclingRecord:
    """What the mission adds to a run's record."""

    detected_at_s: float | None = None
    boundary_times: list[float] = field(default_factory=list)
    boundaries: list[np.ndarray] = field(default_factory=list)  # true boundary snapshots
    signed_distance: dict[str, list[float]] = field(default_factory=dict)  # > 0 outside
    desired_offset_m: dict[str, float] = field(default_factory=dict)
    laps: float = 0.0
    covered_bins: np.ndarray = field(default_factory=lambda: np.zeros(360, dtype=bool))
    replans: list[dict] = field(default_factory=list)
    snapshots: list[dict] = field(default_factory=list)  # point cloud + spline at instants
    frame: dict | None = None  # one camera frame with its detected pixels
    path_messages: int = 0
    path_bytes: int = 0
    path_gaps: int = 0
    final_path: np.ndarray | None = None


class EncirclingMission:
    def __init__(self, sim) -> None:
        self.sim = sim
        sc: Scenario = sim.scenario
        self.scenario = sc
        outline, _ = spill_outline(sc)
        sp = sc.spill
        self.field = SpillField(
            outline,
            SpillConfig(
                sp.resolution_m, 30.0, sp.threshold, sp.diffusivity_m2ps, sp.wind_drift_factor
            ),
            current=tuple(sc.world.current) if sim.uniform_current else sim.current_field,
            wind=tuple(sc.world.wind),
        )
        self.drone = next(a for a in sim.agents if a.kind == "quadrotor")
        self.camera = camera_of(self.drone.spec)
        seed = np.random.SeedSequence([sc.seed, 7919])
        self.renderer = FrameRenderer(self.camera, np.random.default_rng(seed))
        # every red region goes to the planner: a concave spill can show as several (a crescent's
        # horns); Algorithm 3 and the consistency check keep the boundary joined to the path
        self.detector = RedThresholdCanny(largest_only=False)
        p = sc.planner
        self.planner = BoundaryPlanner(
            PlannerConfig(
                neighbour_radius_m=p.neighbour_radius_m,
                lam=p.lam,
                beta=p.beta,
                rho_m=p.rho_m,
                rate_hz=p.rate_hz,
                min_points=p.min_points,
                max_range_m=p.max_range_m,
                max_curvature_per_m=p.max_curvature_per_m,
                spill_side=sc.mission.spill_side,
                max_control_points=p.max_control_points,
                held_control_points_extra=p.held_control_points_extra,
                acquisition_range_m=p.acquisition_range_m,
                acquisition_min_area_m2=p.acquisition_min_area_m2,
                consistency_m=p.consistency_m,
                travel_speed_mps=sc.mission.speed_mps,
            ),
            self.camera,
        )
        hz = sim.physics_hz
        self.p_field = max(1, round(hz / sp.update_hz))
        self.p_plan = max(1, round(hz / p.rate_hz))
        self.seq = 0
        self.copies: dict[str, GrowingSpline] = {}
        self.seen_seq: dict[str, int] = {a.name: 0 for a in sim.agents}
        self.record = EncirclingRecord()
        side = 1.0 if sc.mission.spill_side == "right" else -1.0
        for a in sim.agents:
            self.record.signed_distance[a.name] = []
            self.record.desired_offset_m[a.name] = side * float(a.spec.mu[1])
        self._last_angle = None
        self.boundary_version = 0
        self.path_version = 0
        self.last_frame: dict | None = None  # the latest camera frame (for the log)
        self._update_boundary(0.0)

    # -- the world -------------------------------------------------------------------------
    def _update_boundary(self, t: float) -> None:
        lines = self.field.boundary()
        self.boundary = lines[0] if lines else np.zeros((0, 2))
        self.boundary_version = getattr(self, "boundary_version", 0) + 1
        if len(self.boundary) >= 4:
            self.ring = shapely.LinearRing(self.boundary)
            self.polygon = shapely.Polygon(self.boundary)
            self.centroid = np.array(self.polygon.centroid.coords[0])
        rec = self.record
        if not rec.boundary_times or t - rec.boundary_times[-1] >= 60.0:
            rec.boundary_times.append(t)
            rec.boundaries.append(self.boundary.copy())

    def signed_distance(self, xy) -> float:
        point = shapely.Point(float(xy[0]), float(xy[1]))
        d = float(self.ring.distance(point))
        return -d if self.polygon.contains(point) else d

    # -- each tick -------------------------------------------------------------------------
    def tick(self, k: int, t: float) -> None:
        if k > 0 and k % self.p_field == 0:
            self.field.step(self.p_field / self.sim.physics_hz)
            self._update_boundary(t)
        if k % self.p_plan == 0:
            self._plan(t)

    def _plan(self, t: float) -> None:
        drone, rec = self.drone, self.record
        s = drone.state
        true_pose = CameraPose(tuple(s.position), s.roll, s.pitch, s.yaw)
        t0 = time.perf_counter()
        frame = self.renderer.render_field(
            true_pose, self.field.c, self.field.grid_to_world(), self.field.config.threshold
        )
        if self.sim.faults is not None:
            frame = self.sim.faults.spoil_frame(frame, t, self.camera, true_pose)
        t1 = time.perf_counter()
        detection = self.detector.detect(frame)
        t2 = time.perf_counter()
        self.last_frame = {"t": t, "image": frame, "pixels": detection.pixels}
        position, attitude = drone.estimated_pose()
        est_pose = CameraPose(position, *attitude)
        gamma_d = drone.gamma_at(t)
        first = self.planner.spline is None
        old_reference = drone.reference
        drift = drone.current_estimate() if self.scenario.planner.drift_compensation else None
        result = self.planner.update(
            detection, est_pose, old_reference, gamma_d, t=t, drift_mps=drift
        )
        t3 = time.perf_counter()
        if not result.updated:
            if not first:
                rec.replans.append({"t": t, "updated": False, "reason": result.reason})
            return
        spline = self.planner.spline
        self.path_version += 1
        if first:
            scale = drone.tangent_norm(gamma_d) / max(
                float(np.hypot(*result.path.first_derivative(float(result.gamma_s)))), 1e-9
            )
            drone.set_reference(result.path, (gamma_d, float(result.gamma_s), scale))
            rebase = (gamma_d, scale)
            points = spline.control_points.copy()
            rec.detected_at_s = t
        else:
            drone.set_reference(result.path)
            rebase = None
            points = spline.control_points[result.gamma_s - spline.gamma_offset :].copy()
        self.seq += 1
        self.seen_seq[drone.name] = self.seq
        msg = PathUpdate(self.sim.ids[drone.name], t, self.seq, int(result.gamma_s), points, rebase)
        self._send(drone.name, msg, exclude=None, t=t)
        self._drop_passed(drone, spline)
        rec.replans.append(
            {
                "t": t,
                "updated": True,
                "latency_ms": 1e3 * (t3 - t2),
                "detection_ms": 1e3 * (t2 - t1),
                "render_ms": 1e3 * (t1 - t0),
                "fit_rms_m": result.fit_rms_m,
                "points": len(result.points),
                "control_points": len(spline.control_points),
                "gamma_offset": spline.gamma_offset,
            }
        )
        since = t - rec.detected_at_s
        if (len(rec.snapshots) == 0 and since >= 30.0) or (
            len(rec.snapshots) == 1 and since >= 150.0
        ):
            rec.snapshots.append(
                {
                    "t": t,
                    "points": result.points.copy(),
                    "ordered": result.ordered.copy(),
                    "path": result.path.position(np.linspace(*result.seen_span, 200)),
                }
            )
        if rec.frame is None and since >= 20.0:
            rec.frame = {"t": t, "image": frame, "pixels": detection.pixels.copy()}

    def _send(self, src: str, msg: PathUpdate, exclude: str | None, t: float) -> None:
        net = self.sim.network
        if net is None:
            return
        data = msg.encode()
        for dst in net.neighbours(src):
            if dst != exclude:
                self.record.path_messages += 1
                self.record.path_bytes += len(data)
                net.send(src, dst, data, t)

    def _drop_passed(self, agent, spline: GrowingSpline) -> None:
        slowest = agent.gamma_at(self.sim._t)
        if agent.coordinator is not None:
            for name in agent.coordinator.others:
                slowest = min(slowest, agent.coordinator.estimate(name))
        spline.drop_passed(slowest, KEEP_BEHIND_SEGMENTS)

    def on_path_update(self, agent, msg: PathUpdate, src: str, t: float) -> None:
        """A vehicle receives a path: update its copy, follow it, pass it on once."""
        if msg.seq <= self.seen_seq[agent.name]:
            return
        copy = self.copies.get(agent.name)
        if copy is None:
            if msg.rebase is None:
                self.record.path_gaps += 1
                return
            copy = self.copies[agent.name] = GrowingSpline(msg.control_points, msg.gamma_s)
            old, scale = msg.rebase
            agent.set_reference(copy.path(), (old, float(msg.gamma_s), scale))
        else:
            i = msg.gamma_s - copy.gamma_offset
            if not 0 <= i <= len(copy.control_points) - 3 or len(msg.control_points) < 4:
                self.record.path_gaps += 1
                return
            copy.control_points = np.vstack((copy.control_points[:i], msg.control_points))
            agent.set_reference(copy.path())
            copy.drop_passed(agent.gamma_at(t), KEEP_BEHIND_SEGMENTS)
        self.seen_seq[agent.name] = msg.seq
        self._send(agent.name, msg, exclude=src, t=t)

    # -- metrics ---------------------------------------------------------------------------
    def on_record(self, t: float) -> None:
        rec = self.record
        for a in self.sim.agents:
            rec.signed_distance[a.name].append(self.signed_distance(a.position_xy))
        if rec.detected_at_s is None:
            return
        p = self.drone.state.position[:2] - self.centroid
        angle = math.atan2(p[1], p[0])
        if self._last_angle is not None:
            step = (angle - self._last_angle + math.pi) % (2 * math.pi) - math.pi
            # laps in the direction of travel: clockwise with the spill on the right
            rec.laps += (-step if self.scenario.mission.spill_side == "right" else step) / (
                2 * math.pi
            )
        self._last_angle = angle
        rec.covered_bins[int((math.degrees(angle) % 360.0) // 1.0)] = True

    def done(self) -> bool:
        return self.record.laps >= self.scenario.mission.laps
