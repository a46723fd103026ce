"""The encircling mission (paper sec. 8.3): search, first sight, 1 Hz re-planning, path sharing.

The world's part: the spill evolves at its own rate; at the planner's rate the drone's camera
takes a frame from the drone's true pose (the only use of the truth for a vehicle: what its
camera sees). The onboard parts (``missions/boundary_follower.py`` on the drone,
``coordination/path_sharing.py`` on every vehicle) plan, follow and share the path from what
the drone's sensors give. The true boundary serves the metrics (boundary distances, laps) and
the stopping rule only.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
import shapely

from encircle import registry
from encircle.analysis.laps import LapCounter
from encircle.config.scenario import QuadrotorSpec, Scenario, obstacle_shapes, spill_outline
from encircle.coordination.messages import PathUpdate
from encircle.coordination.path_sharing import PathSharing
from encircle.geometry.paths import Path
from encircle.missions.boundary_follower import BoundaryFollower, PlanOutcome
from encircle.missions.perimeter import PerimeterTeam
from encircle.missions.reported_planner import ReportedPlanner
from encircle.missions.search import OperatingArea, Report, search_pattern
from encircle.perception.camera import Camera, CameraPose, drone_camera
from encircle.perception.rendering import CameraSensor
from encircle.planning.keepout import union
from encircle.planning.planner import BoundaryPlanner
from encircle.records import PATH_HISTORY_S, CameraFrame, EncirclingRecord, WorldSample
from encircle.sim.clock import period
from encircle.sim.context import Environment, TickContext
from encircle.vehicles.sensors import PROFILES, or_profile
from encircle.world.dispersant import SprayTracker

log = logging.getLogger(__name__)

BOUNDARY_SNAPSHOT_S = 60.0  # true boundary kept for the figures this often [s]


class EncirclingMission:
    def __init__(self, scenario: Scenario, environment: Environment, seed: int) -> None:
        self.scenario = sc = scenario
        assert sc.spill is not None
        #: wall time of the mission's own parts [s] (the engine reports them by name)
        self.spent_s = {"spill": 0.0, "camera": 0.0, "planner": 0.0}
        self.outline, self.origin = spill_outline(sc)
        spill = sc.spill
        self.spill = registry.build(
            "spill_model",
            spill.model,
            "spill.model",
            outline=self.outline,
            config=spill.field_config(),
            current=environment.spill_current(),
            wind=environment.wind,
        )
        self.target_laps = sc.mission.laps
        self.search = search = sc.mission.search
        drift = np.asarray(getattr(self.spill, "drift", np.zeros(2)), dtype=float)
        self.report = Report.of(self.outline, search, seed, drift)
        if search.auto:
            self._reference, loop = search_pattern(self.report, search, sc.mission.speed_mps)
        else:
            self._reference = loop = sc.mission.path.build()
        self.area = OperatingArea(self.report, loop, search.operating_margin_m)
        self.drone_spec: QuadrotorSpec = next(
            v for v in sc.vehicles if isinstance(v, QuadrotorSpec)
        )  # the vehicle with the camera
        # the calibrated camera (what the planner knows)
        self.camera = drone_camera(self.drone_spec.camera, sc.simulation.navigation)
        sensor_camera = self._true_camera(sc)
        #: a stabilised camera's (roll, pitch) off the level in the current frame [rad]
        self._level_error: tuple[float, float] | None = None
        self._level_rng = np.random.default_rng(np.random.SeedSequence([seed, 60013]))
        rng = np.random.default_rng(np.random.SeedSequence([seed, 7919]))
        min_area = int(self.drone_spec.detector.params.get("min_area_px", 30))
        self.camera_sensor = CameraSensor(
            sensor_camera, rng, self.drone_spec.camera.render, min_area_px=min_area
        )
        hz = sc.simulation.physics_hz
        self.physics_hz = hz
        profile = PROFILES[sc.simulation.navigation]
        cam = self.drone_spec.camera
        # what the scenario leaves null comes from the profile; a noiseless world's camera
        # clock is perfect unless the scenario says otherwise
        noisy = sc.simulation.sensor_noise
        self.time_offset_s = or_profile(cam.time_offset_s, profile.camera_time_offset_s * noisy)
        latency = or_profile(cam.latency_s, profile.camera_latency_s * noisy)
        self.latency_ticks = round(latency * hz)  # frames reach the planner this many ticks on
        #: frames taken, not yet handled: (tick due, capture time, image or detection, render ms)
        self._in_flight: deque[tuple[int, float, Any, float]] = deque()
        self.p_field = period(hz, spill.update_hz)
        self.p_plan = period(hz, sc.planner.rate_hz)
        self.record = EncirclingRecord()
        if self.drone_spec.camera.gimbal.mode != "fixed":
            self.record.camera_tilts = []
        self.laps = LapCounter(sc.mission.spill_side)
        self.boundary_version = 0
        self.path_version = 0
        self._path_samples: tuple[int, np.ndarray | None] = (-1, None)
        self.last_frame: CameraFrame | None = None
        self._outside: set[str] = set()  # vehicles outside the operating area now
        self._entered: set[str] = set()  # vehicles that have been inside it
        self.team: PerimeterTeam | None = None
        #: set when the drone plans in its own process (``distributed/world.py``): the frame
        #: goes to it, ``(ctx, taken, frame, render_ms, late, stamp)``, and its report comes
        #: back through :meth:`take_plan`
        self.remote: Callable[..., None] | None = None
        #: the charted obstacles (the world's, for the metrics: clearance, keep-out breaches)
        shapes = obstacle_shapes(sc)
        self.chart = union(shapes)
        self.record.obstacles = [np.asarray(g.exterior.coords) for g in shapes]
        self._update_boundary(0.0)
        #: the perimeter team's and the spray model's settings (each built only when on)
        self.team_config = sc.mission.team
        self.dispersant_config = dispersant = sc.mission.dispersant
        self.spray = SprayTracker(dispersant, self.boundary) if dispersant.enabled else None
        self.min_vessel_separation_m = math.inf
        self.min_distance_to_dropped_m = math.inf
        self.perimeter_at_switch_m: float | None = None  # the true perimeter when it closed
        self._last_record_t: float | None = None

    # -- wiring ----------------------------------------------------------------------------
    def _true_camera(self, sc: Scenario) -> Camera:
        """The camera as mounted: its pitch off the calibrated one by a misalignment drawn once
        per run (from its own seeded stream); the planner keeps the calibrated camera."""
        spec = self.drone_spec.camera
        std = spec.misalignment_deg
        if std is None:
            std = PROFILES[sc.simulation.navigation].camera_misalignment_deg
        if not std > 0 or not sc.simulation.sensor_noise:
            return self.camera
        rng = np.random.default_rng(np.random.SeedSequence([sc.seed, 50471]))
        pitch = float(np.clip(spec.mount.pitch_deg + rng.normal(0.0, std), -90.0, 90.0))
        mount = spec.mount.model_copy(update={"pitch_deg": pitch})
        return Camera(spec.intrinsics, mount, self.camera.distortion)

    def reference(self) -> Path:
        return self._reference

    def attach(self, agents: list) -> None:
        """Every vehicle shares the path; the drone gets its detector and planner."""
        self.agents = agents
        side = 1.0 if self.scenario.mission.spill_side == "right" else -1.0
        for agent in agents:
            sharing = PathSharing(agent)
            agent.path_sharing = sharing
            agent.handlers[PathUpdate] = lambda msg, src, ctx, s=sharing: s.on_update(
                msg, src, ctx.network, ctx.t
            )
            self.record.signed_distance[agent.name] = []
            self.record.desired_offset_m[agent.name] = side * float(agent.spec.mu[1])
        self.vessels = [a for a in agents if a.kind == "asv"]
        drone = next((a for a in agents if a.spec is self.drone_spec), None)
        #: the drone's detector and planner, or (in another process than the drone's) what
        #: the drone reports of them
        self.follower: BoundaryFollower | ReportedPlanner
        if drone is None:  # a vessel's own process: the drone plans elsewhere
            self.follower = ReportedPlanner()
            return
        self.drone = drone
        spec = drone.spec
        detector = registry.build("detector", spec.detector, f"vehicles.{spec.name}.detector")
        planner = BoundaryPlanner(
            self.scenario.planner,
            self.camera,
            spill_side=self.scenario.mission.spill_side,
            travel_speed_mps=self.scenario.mission.speed_mps,
        )
        self.follower = BoundaryFollower(
            self.drone, detector, planner, self.drone.path_sharing, self.area
        )
        team = self.team_config
        if team.spread:
            self.team = PerimeterTeam(
                team,
                agents,
                self.drone,
                self.scenario.mission.spill_side,
                self.scenario.planner.rho_m,
                self.scenario.mission.speed_mps,
            )

    # -- the world -------------------------------------------------------------------------
    def _update_boundary(self, t: float) -> None:
        lines = self.spill.boundary()
        if self.chart is not None:
            lines = _ashore_removed(lines, self.chart)
        self.boundaries = lines
        self.boundary = lines[0] if lines else np.zeros((0, 2))
        self.boundary_version += 1
        if len(self.boundary) >= 4:
            self.ring = shapely.LinearRing(self.boundary)
            self.polygon = shapely.Polygon(self.boundary)
            self.centroid = np.array(self.polygon.centroid.coords[0])
        rec = self.record
        if not rec.boundary_times or t - rec.boundary_times[-1] >= BOUNDARY_SNAPSHOT_S:
            rec.boundary_times.append(t)
            rec.boundaries.append(self.boundary.copy())

    def signed_distance(self, xy: tuple[float, float]) -> float:
        """Horizontal distance to the true boundary [m], negative inside the spill."""
        point = shapely.Point(float(xy[0]), float(xy[1]))
        d = float(self.ring.distance(point))
        return -d if self.polygon.contains(point) else d

    def on_tick(self, ctx: TickContext) -> None:
        k, t = ctx.k, ctx.t
        if k > 0 and k % self.p_field == 0:
            t0 = time.perf_counter()
            dt_field = self.p_field / self.physics_hz
            if self.spray is not None and hasattr(self.spill, "velocity"):
                velocity = self.spill.velocity(self.spray.points)
            else:
                velocity = getattr(self.spill, "drift", np.zeros(2))
            self.spill.step(dt_field)
            self._update_boundary(t)
            if self.spray is not None and len(self.boundary) >= 4:
                self.spray.move(
                    np.broadcast_to(velocity, self.spray.points.shape), dt_field, self.boundary
                )
            self.spent_s["spill"] += time.perf_counter() - t0
        if k % self.p_plan == 0:
            self._take_frame(ctx)
        while self._in_flight and self._in_flight[0][0] <= k:
            self._handle_frame(ctx, *self._in_flight.popleft()[1:])

    def _true_pose(self) -> CameraPose:
        """The camera's true pose: the drone's, with the gimbal's tilt (which it holds exactly:
        its own loop); on a stabilised mount, level but for the gimbal's error (drawn per
        frame), whatever the drone's roll and pitch."""
        s = self.drone.state
        roll, pitch = s.roll, s.pitch
        if self._level_error is not None:
            roll, pitch = self._level_error
        return CameraPose(tuple(s.position), roll, pitch, s.yaw, self.drone.gimbal_tilt_deg)

    def _take_frame(self, ctx: TickContext) -> None:
        """The camera exposes a frame from the drone's true pose; it reaches the planner
        ``latency_ticks`` later (at once without latency)."""
        t = ctx.t
        gimbal = self.drone_spec.camera.gimbal
        if gimbal.stabilized:
            std = math.radians(gimbal.level_error_deg)
            draw = self._level_rng.normal(0.0, std, 2) if std > 0 else np.zeros(2)
            self._level_error = (float(draw[0]), float(draw[1]))
        true_pose = self._true_pose()
        sensor = self.camera_sensor
        t0 = time.perf_counter()
        if sensor.geometric:
            frame: Any = sensor.detect_geometric(true_pose, t, self.boundaries)
        else:
            frame = sensor.capture(true_pose, t, self.boundaries)
        render_ms = 1e3 * (time.perf_counter() - t0)
        self.spent_s["camera"] += 1e-3 * render_ms
        self._in_flight.append((ctx.k + self.latency_ticks, t, frame, render_ms))

    def _handle_frame(self, ctx: TickContext, taken: float, frame: Any, render_ms: float) -> None:
        """The planner gets a frame: detection (image mode), then a re-plan with the pose the
        navigation gave at the frame's stamp (by the camera's clock)."""
        t = ctx.t
        late = self.latency_ticks > 0 or self.time_offset_s != 0.0
        stamp = taken + self.time_offset_s if late else None
        self.drone.keep_pose_log = late
        if self.remote is not None:
            self.remote(ctx, taken, frame, render_ms, late, stamp)
            return
        t0 = time.perf_counter()
        team = self.team
        follower = self.follower
        assert isinstance(follower, BoundaryFollower)
        if isinstance(frame, np.ndarray):
            image: np.ndarray | None = frame
            outcome = follower.on_frame(frame, t, ctx.network, stamp)
            self.last_frame = CameraFrame(taken, frame, outcome.detection.pixels)
        else:
            image = None
            outcome = follower.on_detection(frame, t, ctx.network, 0.0, stamp)
        spent = time.perf_counter() - t0
        # the camera: rendering (or its geometric stand-in) and detection; the rest is planning
        self.spent_s["camera"] += 1e-3 * outcome.detection_ms
        self.spent_s["planner"] += max(spent - 1e-3 * outcome.detection_ms, 0.0)
        self._note(outcome, image, render_ms, t)
        if team is not None:
            t1 = time.perf_counter()
            self._team_frame(ctx, outcome)
            self.spent_s["planner"] += time.perf_counter() - t1

    def take_plan(
        self, plan: Any, image: np.ndarray | None, render_ms: float, taken: float, t: float
    ) -> None:
        """The drone's report on a frame handled at ``t`` in its own process
        (``distributed.camera.Plan``): what ``_handle_frame`` does after the follower, with
        the drone's path set on the world's copy of it as the follower set it onboard."""
        follower = self.follower
        assert isinstance(follower, ReportedPlanner)
        follower.take(plan)
        self.area.offset = plan.area_offset.copy()
        outcome = plan.outcome
        if image is not None:
            self.last_frame = CameraFrame(taken, image, outcome.detection.pixels)
        self.spent_s["camera"] += 1e-3 * outcome.detection_ms
        self.spent_s["planner"] += 1e-3 * outcome.planner_ms
        if outcome.result.updated:
            self.drone.set_reference(outcome.result.path, plan.rebase)
        if outcome.altitude_target is not None:  # as the follower ramps it onboard
            climb = self.drone_spec.altitude_control.climb_rate_mps
            self.drone.set_altitude(outcome.altitude_target, climb)
        if outcome.gimbal_tilt_deg is not None:
            self.drone.set_gimbal(outcome.gimbal_tilt_deg, t)
        self._note(outcome, image, render_ms, t)

    def _team_frame(self, ctx: TickContext, outcome: PlanOutcome) -> None:
        """The closed boundary's part of a frame: the drone keeps following the boundary with
        its planner (the live path is the best near it); before closing, its target point
        joins the lap; after, the frame's boundary points refit the closed spline."""
        team, t = self.team, ctx.t
        assert team is not None
        assert isinstance(self.follower, BoundaryFollower)
        drift = self.follower.map_drift
        team.drift = (float(drift[0]), float(drift[1]))
        team.advect(drift, t)
        team.keep_stations(t)
        if not team.closed:
            if outcome.result.updated and outcome.kind == "boundary":
                team.trace(t, ctx.network)
                if team.closed:
                    self.path_version += 1
                    self.perimeter_at_switch_m = float(self.ring.length)
        elif outcome.kind == "boundary":
            result = outcome.result
            if team.refine(result.points, t, ctx.network, result.viewpoint):
                self.path_version += 1

    def _note(
        self, outcome: PlanOutcome, image: np.ndarray | None, render_ms: float, t: float
    ) -> None:
        """Keep account of a frame's outcome for the metrics and the figures."""
        rec, result = self.record, outcome.result
        encircling = self.follower.first_sight_t is not None
        rec.altitudes.append((t, float(self.drone.state.position[2])))
        if rec.camera_tilts is not None:
            rec.camera_tilts.append((t, float(self.drone.gimbal_tilt_deg)))
        if encircling and len(outcome.detection.pixels) == 0:
            rec.out_of_view_s += 1.0 / self.scenario.planner.rate_hz
        if not result.updated:
            if encircling:
                rec.replans.append({"t": t, "updated": False, "refused": result.reason})
            log.debug("t=%.1f s: plan refused: %s", t, result.reason)
            return
        spline = self.follower.planner.spline
        assert spline is not None
        self.path_version += 1
        if rec.detected_at_s is None and self.follower.first_sight_t is not None:
            rec.detected_at_s = self.follower.first_sight_t
        rec.replans.append(
            {
                "t": t,
                "updated": True,
                "kind": outcome.kind,
                "latency_ms": outcome.planner_ms,
                "detection_ms": outcome.detection_ms,
                "render_ms": render_ms,
                "fit_rms_m": result.fit_rms_m,
                "points": len(result.points),
                "control_points": len(spline.control_points),
                "gamma_offset": spline.gamma_offset,
                # after first sight, an approach or search flown instead of the frame's plan
                "refused": outcome.boundary_refused if encircling else "",
            }
        )
        since = t - (t if rec.detected_at_s is None else rec.detected_at_s)
        if outcome.kind != "boundary":
            return
        if (len(rec.snapshots) == 0 and since >= 30.0) or (
            len(rec.snapshots) == 1 and since >= 150.0
        ):
            assert result.path is not None
            rec.snapshots.append(
                {
                    "t": t,
                    "points": result.points.copy(),
                    "ordered": result.ordered.copy(),
                    "path": result.path.position(np.linspace(*result.seen_span, 200)),
                }
            )
        if rec.frame is None and since >= 20.0:
            if image is None:  # geometry mode: one rendered frame for the figure
                image = self.camera_sensor.renderer.render_polygons(
                    self._true_pose(), self.boundaries
                )
            rec.frame = {"t": t, "image": image, "pixels": outcome.detection.pixels.copy()}

    # -- records ---------------------------------------------------------------------------
    def on_record(self, t: float) -> WorldSample:
        rec = self.record
        for a in self.agents:
            rec.signed_distance[a.name].append(self.signed_distance(a.position_xy))
            outside = not self.area.contains(a.position_xy)
            if not outside:
                self._entered.add(a.name)
            elif a.name not in self._entered:
                # launched outside (the area is drawn round the report, not the team's
                # start): the transit in is not an excursion, and is reported as such
                if a.name not in rec.started_outside:
                    rec.started_outside.append(a.name)
                    log.warning("t=%.1f s: %s starts outside the operating area", t, a.name)
                continue
            if outside:
                rec.operating_area_excursions += 1
                if a.name not in self._outside:  # said once per excursion, not every tick
                    log.warning("t=%.1f s: %s left the operating area", t, a.name)
                    self._outside.add(a.name)
            elif a.name in self._outside:
                log.warning("t=%.1f s: %s is back in the operating area", t, a.name)
                self._outside.discard(a.name)
        self._t = t
        encircling = self.follower.first_sight_t is not None
        for a in self.vessels if encircling else ():
            # how tight the path a vessel is on bends where it is, against its turning limit
            # (issue 16: the paths it flies must not bend tighter than it can turn). A vessel
            # still short of its path's start (5 m behind the drone at first sight, gamma
            # below gamma_min) is not on it: the end polynomial's extrapolation there bends
            # at hundreds of times the limit, a curve nobody follows; it counts the start
            kappa = float(np.abs(a.path.curvature(_on_path(a.path, a.law.gamma))).reshape(-1)[0])
            ratio = kappa * a.offset_builder.min_radius_m
            rec.offset_paths_refused[a.name] = a.offset_builder.refused
            rec.offset_build_ms[a.name] = a.offset_builder.build_ms
            rec.offset_fit_ms[a.name] = a.offset_builder.fit_ms
            if math.isfinite(ratio):
                rec.path_curvature.setdefault(a.name, []).append((t, ratio))
                rec.path_curvature_ratio[a.name] = max(
                    rec.path_curvature_ratio.get(a.name, 0.0), ratio
                )
        if self.chart is not None and self.vessels:
            xy = np.array([a.position_xy for a in self.vessels])
            clear = shapely.distance(self.chart, shapely.points(xy))
            for a, c in zip(self.vessels, clear, strict=True):
                rec.obstacle_clearance_m[a.name] = min(
                    rec.obstacle_clearance_m.get(a.name, math.inf), float(c)
                )
                if c < a.spec.limits.keep_out_m:
                    rec.keep_out_violations += 1
        if len(self.vessels) >= 2:
            # between working vessels; a dropped-out one is an obstacle the others do not
            # avoid (that is issue 16's keep-out), counted apart
            xy = np.array([a.position_xy for a in self.vessels])
            d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
            d[np.diag_indices(len(xy))] = np.inf
            working = np.array([a.available(t) for a in self.vessels])
            both = d[np.ix_(working, working)]
            if both.size:
                self.min_vessel_separation_m = min(self.min_vessel_separation_m, float(both.min()))
            if (~working).any() and working.any():
                near = float(d[np.ix_(working, ~working)].min())
                self.min_distance_to_dropped_m = min(self.min_distance_to_dropped_m, near)
        if self.spray is not None and len(self.boundary) >= 4:
            dt = 0.0 if self._last_record_t is None else t - self._last_record_t
            spraying = [a.position_xy for a in self.vessels if a.available(t)]
            self.spray.spray(t, dt, spraying, self.boundary)
        self._last_record_t = t
        if rec.detected_at_s is not None:
            self.laps.update(self.drone.state.position[:2], self.centroid)
        path = self._path()
        history = rec.path_history
        if path is not None and (not history or t - history[-1][0] >= PATH_HISTORY_S):
            history.append((t, path))
        return WorldSample(
            self.boundary,
            self.boundary_version,
            path,
            self.path_version,
            self.last_frame,
            # a vessel's own process has no drone (attach: the drone plans elsewhere)
            self.drone.gimbal_tilt_deg if hasattr(self, "drone") else 0.0,
        )

    def _path(self) -> np.ndarray | None:
        version, samples = self._path_samples
        if version != self.path_version:
            team = self.team
            if team is not None and team.closed:
                samples = team.samples(10)
            else:
                samples = self.follower.path_samples(10)
            self._path_samples = (self.path_version, samples)
        return samples

    def done(self) -> bool:
        laps = self.laps.laps >= self.target_laps
        team = self.scenario.mission.team
        if self.spray is not None and team.spread and team.stop_at_coverage:
            return laps and self.spray.first_full_s is not None
        return laps

    def status(self, t: float) -> tuple[str, float]:
        """The phase (search, encircling) and the share of the laps done."""
        if self.follower.first_sight_t is None:
            return "search", 0.0
        return "encircling", self.laps.laps / self.target_laps

    def events(self) -> dict[str, float]:
        t = self.follower.first_sight_t
        return {} if t is None else {"first_sight": t}

    def result(self) -> EncirclingRecord:
        rec = self.record
        self.follower.finish(getattr(self, "_t", 0.0))
        rec.lost_episodes = list(self.follower.lost_episodes)
        rec.continuations = self.follower.continuations
        rec.laps = self.laps.laps
        rec.covered_bins = self.laps.covered_bins
        rec.path_messages = sum(a.path_sharing.messages_sent for a in self.agents)
        rec.path_bytes = sum(a.path_sharing.bytes_sent for a in self.agents)
        rec.path_gaps = sum(a.path_sharing.gaps for a in self.agents)
        if len(self.vessels) >= 2:
            rec.min_vessel_separation_m = self.min_vessel_separation_m
        if self.team is not None:
            rec.team = self.team.summary()
            if math.isfinite(self.min_distance_to_dropped_m):
                rec.team["min_distance_to_dropped_vessel_m"] = self.min_distance_to_dropped_m
        if self.spray is not None:
            rec.dispersant = self._dispersant_summary()
        spline = self.follower.planner.spline
        if spline is not None:
            path = spline.path()
            n = 40 * int(path.gamma_max - path.gamma_min + 1)
            rec.final_path = path.position(np.linspace(path.gamma_min, path.gamma_max, n))
        return rec

    def _dispersant_summary(self) -> dict:
        """Coverage against the physical bound: the switch to the closed boundary, then each
        of the N vessels sprays P / N at its speed v (P: the true perimeter at the switch)."""
        spray = self.spray
        assert spray is not None
        team = self.team
        closed_at = None if team is None else team.closed_at_s
        speed = self.scenario.mission.speed_mps if team is None else team.vessel_speed
        n = max(len(self.vessels), 1)
        perimeter = self.perimeter_at_switch_m or float(self.ring.length)
        bound = None if closed_at is None else closed_at + perimeter / (n * speed)
        first = spray.first_full_s
        return {
            "first_full_coverage_s": first,
            "switch_s": closed_at,
            "perimeter_m": perimeter,
            "bound_s": bound,
            "coverage_over_bound": None if first is None or bound is None else first / bound,
            "sprayed_share": spray.sprayed_share(),
            "largest_unsprayed_m": spray.largest_unsprayed_m(),
            "dispersant_l": spray.litres,
            "history": [list(h) for h in spray.history],
            "points": spray.points.copy(),
            "last_sprayed_s": spray.last_sprayed.copy(),
            "snapshots": spray.snapshots,
            "full_share": spray.config.full_share,
        }


def _ashore_removed(lines: list[np.ndarray], chart: Any) -> list[np.ndarray]:
    """The spill's outlines less what lies on a charted obstacle (a slick stops at a quay or a
    ship's hull: the spill models move its edge through them), largest first."""
    parts = []
    for ring in lines:
        if len(ring) < 4:
            continue
        shape = shapely.Polygon(ring)
        if not shape.is_valid:
            shape = shape.buffer(0)
        if not shape.intersects(chart):
            parts.append(shape)
            continue
        rest = shape.difference(chart)
        parts.extend(getattr(rest, "geoms", [rest]))
    parts = [p for p in parts if isinstance(p, shapely.Polygon) and not p.is_empty]
    parts.sort(key=lambda p: -p.area)
    return [np.asarray(p.exterior.coords)[:-1] for p in parts] or lines


def _on_path(path: Path, gamma: float) -> float:
    """``gamma`` clamped to a non-periodic path's domain: where on it a vehicle is."""
    if path.periodic:
        return float(gamma)
    return min(max(float(gamma), path.gamma_min), path.gamma_max)
