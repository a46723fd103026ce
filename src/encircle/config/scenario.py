"""The scenario file: every parameter of a mission, validated, with units (YAML on disk).

A section is the component's own settings model wherever the component has one (the planner's
``PlannerConfig``, a link's ``LinkConfig``, the gains, the vehicle parameters, the camera):
defined once, beside the algorithm. ``encircle scenarios show NAME`` prints a scenario with
every default explicit; ``encircle run`` accepts that file back unchanged. Field descriptions
carry the units.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, ConfigDict, Field, field_validator, model_validator

from encircle.config.faults import FaultSpec
from encircle.config.paths import LawnMowerSpec, PathSpec
from encircle.control.gains import (
    ASVPathFollowingGains,
    CurrentObserverGains,
    DisturbanceObserverGains,
    QuadrotorPathFollowingGains,
)
from encircle.coordination.event_triggered import ETCGains
from encircle.coordination.graph import CommunicationGraph
from encircle.coordination.network import LinkConfig
from encircle.errors import GraphError
from encircle.missions.perimeter import TeamConfig
from encircle.missions.search import SearchConfig
from encircle.perception.camera import CameraConfig
from encircle.perception.rendering import RenderConfig
from encircle.planning.altitude import AltitudeConfig
from encircle.planning.gimbal import GimbalConfig
from encircle.planning.offset import FormationConfig
from encircle.planning.planner import PlannerConfig
from encircle.registry import PluginSpec
from encircle.schema import Section
from encircle.vehicles.asv import ASVLimits, MedusaParams
from encircle.vehicles.params import expand_named
from encircle.vehicles.quadrotor import QuadrotorParams
from encircle.vehicles.sensors import AHRSConfig, BaroConfig, DVLConfig, GNSSConfig, IMUConfig
from encircle.world.dispersant import DispersantConfig
from encircle.world.spill import SpillFieldConfig
from encircle.world.wind import GustConfig

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


def _plugin(value: Any) -> Any:
    """A plug-in may be named by a string alone: ``model: dynamic``."""
    return {"type": value} if isinstance(value, str) else value


Plugin = Annotated[PluginSpec, BeforeValidator(_plugin)]


def plugin_field(default: str, description: str) -> Any:
    return Field(default_factory=lambda: PluginSpec(type=default), description=description)


class SimulationSpec(Section):
    physics_hz: float = Field(100.0, gt=0, le=10000, description="physics integration rate [Hz]")
    record_hz: float = Field(10.0, gt=0, description="rate of the recorded time series [Hz]")
    sensor_noise: bool = Field(True, description="add sensor noise (off: perfect navigation)")
    navigation: Literal["ideal", "realistic"] = Field(
        "realistic",
        description="slow sensor errors where a sensor field is null: 'realistic' (GNSS "
        "Gauss-Markov bias, AHRS heading bias, DVL scale and bias, barometer drift, camera mount "
        "misalignment; vehicles/sensors.py REALISTIC) or 'ideal' (white noise only, the paper's)",
    )
    convergence_threshold_m: float = Field(
        1.0, gt=0, description="path-following error below which a vehicle counts as converged [m]"
    )


class OriginSpec(Section):
    lat: float = Field(ge=-90, le=90, description="latitude of the local frame's origin [deg]")
    lon: float = Field(ge=-180, le=180, description="longitude of the local frame's origin [deg]")


class ObstacleSpec(Section):
    """A charted obstacle the vessels keep clear of (issue 16): a polygon, a circle, or a
    polygon read from a file (a shoreline or quay in lon/lat GeoJSON, as the spill's outline,
    or a CSV of x, y metres)."""

    name: str = Field(min_length=1, description="what it is (a quay, a moored ship, a buoy)")
    points: list[Vec2] | None = Field(
        None, description="polygon vertices [m] (at least 3, in the local ENU frame)"
    )
    center: Vec2 | None = Field(None, description="a circle's centre [m]")
    radius_m: float | None = Field(None, gt=0, le=100000, description="a circle's radius [m]")
    file: str | None = Field(
        None, description="a polygon from a GeoJSON (lon/lat, in the spill's frame) or CSV file"
    )

    @model_validator(mode="after")
    def _one_shape(self) -> ObstacleSpec:
        given = [
            self.points is not None,
            self.center is not None or self.radius_m is not None,
            self.file is not None,
        ]
        if sum(given) != 1:
            raise ValueError("give exactly one of points, center + radius_m, or file")
        if given[1] and (self.center is None or self.radius_m is None):
            raise ValueError("a circle needs both center and radius_m")
        if self.points is not None and len(self.points) < 3:
            raise ValueError("points: a polygon needs at least 3 vertices")
        return self


class WorldSpec(Section):
    current: Vec2 = Field((0.0, 0.0), description="ocean current [east, north] [m/s]")
    current_gradient: tuple[Vec2, Vec2] = Field(
        ((0.0, 0.0), (0.0, 0.0)),
        description="spatially varying current: [[du/dx, du/dy], [dv/dx, dv/dy]] [1/s]; the "
        "current at (x, y) is current + gradient . (x, y); it moves the spill and the vessels",
    )
    wind: Vec2 = Field(
        (0.0, 0.0),
        description="mean wind at 10 m [east, north] [m/s]: it drives the slick (spill."
        "wind_drift_factor) and, stronger at altitude, pushes the drone (its drag)",
    )
    gusts: GustConfig = Field(default_factory=GustConfig, description="gusts on the mean wind")
    origin: OriginSpec | None = Field(
        None, description="WGS84 origin of the ENU frame; null: the outline file's centroid"
    )
    obstacles: list[ObstacleSpec] = Field(
        default_factory=list,
        description="charted obstacles (quays, shorelines, moored ships, buoys): the vessels' "
        "paths keep limits.keep_out_m clear of them (issue 16)",
    )


class MissionSpec(Section):
    kind: str = Field(
        "follow",
        description="follow: the given path; encircle: search and encircle the spill (sec. "
        "8.3); or a mission plug-in ('module:Class')",
    )
    path: PathSpec = Field(default_factory=LawnMowerSpec, description="the reference path C")
    speed_mps: float = Field(
        0.5, gt=0, le=50, description="desired speed V along the reference [m/s]"
    )
    laps: float = Field(1.2, gt=0, le=1000, description="encircling: laps of the spill")
    search: SearchConfig = Field(default_factory=SearchConfig)
    spill_side: Literal["left", "right"] = Field(
        "right", description="encircling: side of the direction of travel where the spill lies"
    )
    formation: FormationConfig = Field(
        default_factory=FormationConfig,
        description="how the vessels' paths follow a planned path (the search path always uses "
        "eq. 67)",
    )
    team: TeamConfig = Field(
        default_factory=TeamConfig,
        description="encircling: the vessels spread round the closed boundary (issue 17)",
    )
    dispersant: DispersantConfig = Field(
        default_factory=DispersantConfig,
        description="encircling: the vessels spray dispersant along the boundary (issue 17)",
    )


class SpillSpec(SpillFieldConfig):
    """The spill: a built-in outline or a user's file, then the field's own settings."""

    model_config = ConfigDict(frozen=False)

    model: Plugin = plugin_field(
        "lagrangian",
        "the spill model: lagrangian (its edge as material points, world/boundary_spill.py), "
        "advection_diffusion (a concentration raster, world/spill.py) or a plug-in",
    )
    outline: str | None = Field(
        None,
        description="outline file: GeoJSON polygon (lon/lat) or CSV of x, y [m]; null: the "
        "built-in irregular shape below",
    )
    length_m: float = Field(60.0, gt=0, description="built-in shape: length [m]")
    width_m: float = Field(40.0, gt=0, description="built-in shape: width [m]")
    center: Vec2 = Field((0.0, 0.0), description="built-in shape: centre [m]")
    rotation_deg: float = Field(0.0, description="built-in shape: rotation [deg]")
    crease_depth: float = Field(
        0.1, ge=0, lt=0.5, description="built-in shape: depth of the crease, share of the radius"
    )

    def field_config(self) -> SpillFieldConfig:
        """The spill field's own settings (the fields this section shares with it)."""
        return SpillFieldConfig(**self.model_dump(include=set(SpillFieldConfig.model_fields)))


class OutputsSpec(Section):
    mcap: bool = Field(True, description="write the run's log as run.mcap (Foxglove schemas)")
    log_image_every_s: float = Field(
        5.0, gt=0, description="period of the camera images in the log [s]"
    )
    figures: bool = Field(True, description="draw the PNG figures after the run")
    animation: bool = Field(True, description="write an animated GIF of the mission")
    animation_frames: int = Field(60, ge=2, le=2000, description="frames of the GIF")
    video: bool = Field(
        True, description="also write mission.mp4 when ffmpeg is available (imageio-ffmpeg)"
    )
    time_base: Literal["sim", "wall"] = Field(
        "sim",
        description="MCAP stamps: 'sim' counts from 0 at the start of the mission; 'wall' adds "
        "the wall-clock time at which the run started (for logs shown beside real data)",
    )


class InitialSpec(Section):
    """Where a vehicle starts. ``frame: path`` is relative to its desired start point."""

    frame: Literal["path", "world"] = Field(
        "path",
        description="'path': position = [along, left] of the vehicle's desired start point [m] and"
        " heading relative to the path tangent; 'world': absolute east/north [m] and heading",
    )
    position: Vec2 = Field((0.0, 0.0), description="start position [m]")
    heading_deg: float = Field(0.0, description="start heading [deg]")
    gamma: float = Field(0.0, description="initial path parameter of the virtual target")


class ASVSensorsSpec(Section):
    gnss: GNSSConfig = Field(default_factory=GNSSConfig)
    dvl: DVLConfig = Field(default_factory=DVLConfig)
    ahrs: AHRSConfig = Field(default_factory=AHRSConfig)


class ASVRatesSpec(Section):
    control_hz: float = Field(10.0, gt=0, description="path-following law and observer [Hz]")
    inner_loop_hz: float = Field(10.0, gt=0, description="surge and yaw-rate PI loops [Hz]")


class ASVSpec(Section):
    """An autonomous surface vessel (Medusa class)."""

    kind: Literal["asv"] = "asv"
    name: str = Field(min_length=1, description="unique vehicle name")
    model: Plugin = plugin_field(
        "dynamic", "kinematic (eqs. 8-9), dynamic (Medusa 3-DOF) or a vessel-model plug-in"
    )
    guidance: Plugin = plugin_field(
        "lyapunov", "path-following law: lyapunov (eqs. 13-22) or a plug-in"
    )
    mu: Vec3 = Field((0.0, 0.0, 0.0), description="formation vector [along, left, up] [m]")
    initial: InitialSpec = Field(default_factory=InitialSpec)
    gains: ASVPathFollowingGains = Field(default_factory=ASVPathFollowingGains)
    observer: CurrentObserverGains = Field(default_factory=CurrentObserverGains)
    limits: ASVLimits = Field(default_factory=ASVLimits)
    medusa: Annotated[MedusaParams, BeforeValidator(expand_named("vessel"))] = Field(
        "medusa", validate_default=True, description="the dynamic model's parameters, or a set"
    )
    sensors: ASVSensorsSpec = Field(default_factory=ASVSensorsSpec)
    rates: ASVRatesSpec = Field(default_factory=ASVRatesSpec)


class QuadSensorsSpec(Section):
    gnss: GNSSConfig = Field(default_factory=lambda: GNSSConfig(position_std_m=0.1))
    imu: IMUConfig = Field(default_factory=IMUConfig)
    ahrs: AHRSConfig = Field(default_factory=lambda: AHRSConfig(rate_hz=50.0, angle_std_deg=0.2))
    baro: BaroConfig = Field(default_factory=BaroConfig, description="barometric altimeter")


class QuadRatesSpec(Section):
    control_hz: float = Field(50.0, gt=0, description="path-following law and observers [Hz]")


class CameraSpec(CameraConfig):
    """The drone's fixed camera (paper sec. 7, eq. 71) and how the simulation renders it."""

    render: RenderConfig = Field(default_factory=RenderConfig)
    gimbal: GimbalConfig = Field(
        default_factory=GimbalConfig,
        description="a tilt joint on the mount (issue 16; fixed: the paper's camera)",
    )
    misalignment_deg: float | None = Field(
        None,
        ge=0,
        le=10,
        description="std of the true mount's pitch error against the calibrated mount, drawn once "
        "per run [deg] (the planner uses the calibrated one); null: the navigation profile",
    )
    time_offset_s: float | None = Field(
        None,
        ge=-1,
        le=1,
        description="the camera's clock against the IMU's [s]: a frame taken at t is stamped t + "
        "offset, and the planner takes the pose at the stamp; null: the navigation profile",
    )
    latency_s: float | None = Field(
        None,
        ge=0,
        le=5,
        description="from exposure to the planner [s] (transfer, decoding): the frame is "
        "handled that much later, with the pose at its stamp; null: the navigation profile",
    )


class QuadrotorSpec(Section):
    """A quadrotor (Iris class) flying at constant altitude."""

    kind: Literal["quadrotor"] = "quadrotor"
    name: str = Field(min_length=1, description="unique vehicle name")
    model: Plugin = plugin_field("px4_lag", "px4_lag (eq. 10 + lagged attitude) or a plug-in")
    guidance: Plugin = plugin_field(
        "lyapunov", "path-following law: lyapunov (eqs. 23-38) or a plug-in"
    )
    altitude_m: float = Field(30.0, gt=0, le=10000, description="flight altitude above the sea [m]")
    altitude_control: AltitudeConfig = Field(
        default_factory=AltitudeConfig,
        description="fixed at altitude_m (the paper) or chosen from what the camera sees "
        "(dynamic, issue 16)",
    )
    mu: Vec3 = Field((0.0, 0.0, 0.0), description="formation vector [along, left, up] [m]")
    initial: InitialSpec = Field(default_factory=InitialSpec)
    disturbance_mps2: Vec3 = Field(
        (0.0, 0.0, 0.0), description="constant wind disturbance d of eq. 10 [m/s^2]"
    )
    gains: QuadrotorPathFollowingGains = Field(default_factory=QuadrotorPathFollowingGains)
    observer: DisturbanceObserverGains = Field(default_factory=DisturbanceObserverGains)
    params: Annotated[QuadrotorParams, BeforeValidator(expand_named("aircraft"))] = Field(
        "iris", validate_default=True, description="the airframe's parameters, or a set"
    )
    sensors: QuadSensorsSpec = Field(default_factory=QuadSensorsSpec)
    rates: QuadRatesSpec = Field(default_factory=QuadRatesSpec)
    camera: CameraSpec = Field(default_factory=CameraSpec)
    detector: Plugin = Field(
        default_factory=lambda: PluginSpec.model_validate(
            {"type": "red_hsv_canny", "largest_only": False}
        ),
        description="boundary detector: red_hsv_canny (sec. 7) or a plug-in; every red region "
        "goes on by default (a concave spill can show as several: a crescent's horns)",
    )


VehicleSpec = Annotated[ASVSpec | QuadrotorSpec, Field(discriminator="kind")]


class LinkOverride(LinkConfig):
    between: tuple[str, str] = Field(description="the two vehicles this link joins")

    def config(self) -> LinkConfig:
        return LinkConfig(**self.model_dump(exclude={"between"}))


class NetworkSpec(Section):
    default_link: LinkConfig = Field(default_factory=LinkConfig, description="every link")
    links: list[LinkOverride] = Field(
        default_factory=list, description="settings of particular links, overriding the default"
    )
    transport: Literal["memory", "cyclonedds"] = Field(
        "memory",
        description="what carries the team's messages: the simulated bus in memory, or Cyclone"
        " DDS as ROS 2 topics (rt/<vehicle>/gamma, ...; needs the dds extra); the links above"
        " apply at each receiver either way",
    )
    dds_domain: int = Field(0, ge=0, le=232, description="the DDS domain (ROS_DOMAIN_ID)")


Edge = tuple[str, str] | tuple[str, str, float]


class CoordinationSpec(Section):
    """Cooperative path following (sec. 5): who talks to whom, and how often."""

    mode: Literal["event_triggered", "continuous"] = Field(
        "event_triggered", description="Algorithm 1, or a broadcast at every check (comparison)"
    )
    edges: list[Edge] = Field(
        min_length=1, description="undirected links [a, b] or [a, b, weight] between vehicles"
    )
    trigger_rate_hz: float = Field(10.0, gt=0, description="rate of the trigger check [Hz]")
    gains: ETCGains = Field(default_factory=ETCGains)
    separation_threshold_m: float = Field(
        1.0, gt=0, description="along-path separation error below which a pair is coordinated [m]"
    )


def _check_rate(physics_hz: float, rate_hz: float, where: str) -> None:
    ratio = physics_hz / rate_hz
    if not math.isfinite(ratio) or rate_hz > physics_hz or abs(ratio - round(ratio)) > 1e-9:
        raise ValueError(
            f"{where}: must divide simulation.physics_hz = {physics_hz:g} Hz into whole steps,"
            f" got {rate_hz:g} Hz"
        )


class Scenario(Section):
    """A complete mission."""

    name: str = Field(min_length=1, description="scenario name (used for the output folder)")
    description: str = Field("", description="what this scenario is")
    seed: int = Field(0, ge=0, lt=2**63, description="random seed; same seed, same metrics")
    duration_s: float = Field(gt=0, description="simulated time [s]")
    simulation: SimulationSpec = Field(default_factory=SimulationSpec)
    world: WorldSpec = Field(default_factory=WorldSpec)
    mission: MissionSpec = Field(default_factory=MissionSpec)
    vehicles: list[VehicleSpec] = Field(min_length=1, description="the team")
    coordination: CoordinationSpec | None = Field(
        None, description="cooperative path following; null: each vehicle on its own"
    )
    network: NetworkSpec = Field(default_factory=NetworkSpec)
    spill: SpillSpec | None = Field(None, description="the spill; needed by encircling missions")
    planner: PlannerConfig = Field(default_factory=PlannerConfig)
    outputs: OutputsSpec = Field(default_factory=OutputsSpec)
    faults: list[FaultSpec] = Field(
        default_factory=list, description="faults injected during the run (see --faults)"
    )

    @field_validator("name")
    @classmethod
    def _plain_name(cls, v: str) -> str:
        if any(ch in v for ch in "/\\\0") or v in (".", ".."):
            raise ValueError("must not contain '/', '\\' or be '.' or '..' (it names a folder)")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        names = [v.name for v in self.vehicles]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise ValueError(
                    f"vehicles[{i}].name: {name!r} is used twice; names must be unique"
                )
        self._check_rates()
        self._check_moving_bases(names)
        for i, v in enumerate(self.vehicles):
            if isinstance(v, QuadrotorSpec) and v.altitude_control.mode == "dynamic":
                a = v.altitude_control
                if not a.min_m <= v.altitude_m <= a.max_m:
                    raise ValueError(
                        f"vehicles[{i}].altitude_control: altitude_m {v.altitude_m:g} m must lie "
                        f"within [min_m, max_m] = [{a.min_m:g}, {a.max_m:g}] m"
                    )
            if isinstance(v, QuadrotorSpec) and v.camera.gimbal.mode == "tilt":
                pitch, tilt = v.camera.mount.pitch_deg, v.camera.gimbal.max_tilt_deg
                if pitch - tilt < -90.0:
                    raise ValueError(
                        f"vehicles[{i}].camera.gimbal.max_tilt_deg: {tilt:g} deg below the "
                        f"mount's {pitch:g} deg would look behind the drone; at most "
                        f"{pitch + 90.0:g}"
                    )
        from encircle.config.faults import resolve_faults

        self.faults = resolve_faults(self.faults, self)
        for k, fault in enumerate(self.faults):
            for who in (getattr(fault, "vehicle", None), *(getattr(fault, "between", None) or ())):
                if who is not None and who not in names:
                    raise ValueError(
                        f"faults[{k}]: unknown vehicle {who!r} (vehicles: {', '.join(names)})"
                    )
        if self.mission.kind == "encircle":
            if self.spill is None:
                raise ValueError("spill: an encircling mission needs a spill")
            if not any(isinstance(v, QuadrotorSpec) for v in self.vehicles):
                raise ValueError("vehicles: an encircling mission needs a quadrotor with a camera")
            if len(self.vehicles) > 1 and self.coordination is None:
                raise ValueError("coordination: a team encircling needs a communication graph")
            _check_rate(self.simulation.physics_hz, self.planner.rate_hz, "planner.rate_hz")
        if self.coordination is not None:
            self._check_graph(names)
        return self

    def _check_moving_bases(self, names: list[str]) -> None:
        gnss = {v.name: getattr(getattr(v, "sensors", None), "gnss", None) for v in self.vehicles}
        for i, v in enumerate(self.vehicles):
            base = getattr(gnss[v.name], "moving_base", None)
            if base is None:
                continue
            where = f"vehicles[{i}].sensors.gnss.moving_base"
            if base not in names or base == v.name:
                others = ", ".join(n for n in names if n != v.name) or "none"
                raise ValueError(f"{where}: {base!r} is not another vehicle (others: {others})")
            base_gnss = gnss[base]
            if base_gnss is None:
                raise ValueError(f"{where}: {base!r} has no GNSS receiver")
            if base_gnss.moving_base is not None:
                raise ValueError(
                    f"{where}: {base!r} takes its own fix from {base_gnss.moving_base!r}; "
                    "a moving base must be a standalone receiver"
                )

    def _check_rates(self) -> None:
        phys = self.simulation.physics_hz
        _check_rate(phys, self.simulation.record_hz, "simulation.record_hz")
        for i, v in enumerate(self.vehicles):
            rates = {
                "rates.control_hz": v.rates.control_hz,
                "sensors.gnss.rate_hz": v.sensors.gnss.rate_hz,
                "sensors.ahrs.rate_hz": v.sensors.ahrs.rate_hz,
            }
            if isinstance(v, ASVSpec):
                rates["rates.inner_loop_hz"] = v.rates.inner_loop_hz
                rates["sensors.dvl.rate_hz"] = v.sensors.dvl.rate_hz
            for key, rate in rates.items():
                _check_rate(phys, rate, f"vehicles[{i}].{key}")
        if self.spill is not None:
            _check_rate(phys, self.spill.update_hz, "spill.update_hz")
        if self.coordination is not None:
            _check_rate(phys, self.coordination.trigger_rate_hz, "coordination.trigger_rate_hz")

    def _check_graph(self, names: list[str]) -> None:
        assert self.coordination is not None
        try:
            graph = CommunicationGraph(names, self.coordination.edges)
        except GraphError as exc:
            raise ValueError(f"coordination.edges: {exc}") from None
        linked = {frozenset(e[:2]) for e in graph.edges}
        for k, link in enumerate(self.network.links):
            if frozenset(link.between) not in linked:
                raise ValueError(
                    f"network.links[{k}].between: {list(link.between)} is not an edge of "
                    "coordination.edges"
                )

    def graph(self) -> CommunicationGraph | None:
        if self.coordination is None:
            return None
        return CommunicationGraph([v.name for v in self.vehicles], self.coordination.edges)

    def link_config(self, a: str, b: str) -> LinkConfig:
        for link in self.network.links:
            if set(link.between) == {a, b}:
                return link.config()
        return self.network.default_link

    def current_gradient(self) -> np.ndarray:
        return np.asarray(self.world.current_gradient, dtype=float)


def spill_outline(
    scenario: Scenario, notes: list[str] | None = None
) -> tuple[np.ndarray, tuple[float, float] | None]:
    """The spill's initial outline in the local frame and the WGS84 origin used (if any);
    warnings about an outline file go to ``notes``."""

    from encircle.io.outline import read_outline
    from encircle.world.shapes import irregular_spill

    spill = scenario.spill
    if spill is None:
        raise ValueError("spill: the scenario has no spill")
    origin = scenario.world.origin
    given = (origin.lat, origin.lon) if origin is not None else None
    if spill.outline is not None:
        return read_outline(spill.outline, given, notes)
    outline = irregular_spill(
        spill.length_m,
        spill.width_m,
        spill.center,
        crease_depth=spill.crease_depth,
        rotation=math.radians(spill.rotation_deg),
    )
    return outline, given


def obstacle_shapes(scenario: Scenario, notes: list[str] | None = None) -> list[Any]:
    """The charted obstacles as shapely polygons in the local frame (files in lon/lat are
    placed with the spill's origin, so that both share one frame)."""
    import shapely

    from encircle.io.outline import read_outline

    shapes = []
    origin = None
    for obstacle in scenario.world.obstacles:
        if obstacle.points is not None:
            shapes.append(shapely.Polygon(obstacle.points))
        elif obstacle.file is not None:
            if origin is None and scenario.spill is not None:
                origin = spill_outline(scenario, notes)[1]
            if origin is None and scenario.world.origin is not None:
                origin = (scenario.world.origin.lat, scenario.world.origin.lon)
            ring, _ = read_outline(obstacle.file, origin, notes)
            shapes.append(shapely.Polygon(ring))
        else:
            assert obstacle.center is not None and obstacle.radius_m is not None
            shapes.append(shapely.Point(obstacle.center).buffer(obstacle.radius_m, quad_segs=32))
    return [s if s.is_valid else s.buffer(0) for s in shapes]
