"""The scenario file: every parameter of a mission, validated, with units (YAML on disk).

``encircle scenarios show NAME`` prints a scenario with every default explicit; ``encircle run``
accepts that file back unchanged. Field descriptions carry the units.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from encircle.control.gains import (
    ASVPathFollowingGains,
    CurrentObserverGains,
    DisturbanceObserverGains,
    QuadrotorPathFollowingGains,
)
from encircle.coordination.event_triggered import ETCGains
from encircle.coordination.graph import CommunicationGraph, GraphError
from encircle.sim.faults import FaultSpec
from encircle.sim.paths_spec import LawnMowerSpec, PathSpec
from encircle.vehicles.asv import ASVLimits, MedusaParams
from encircle.vehicles.quadrotor import QuadrotorParams
from encircle.vehicles.sensors import AHRSConfig, DVLConfig, GNSSConfig, IMUConfig

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SimulationSpec(_Model):
    physics_hz: float = Field(100.0, gt=0, description="physics integration rate [Hz]")
    record_hz: float = Field(10.0, gt=0, description="rate of the recorded time series [Hz]")
    sensor_noise: bool = Field(True, description="add sensor noise (off: ideal navigation)")
    convergence_threshold_m: float = Field(
        1.0, gt=0, description="path-following error below which a vehicle counts as converged [m]"
    )


class OriginSpec(_Model):
    lat: float = Field(ge=-90, le=90, description="latitude of the local frame's origin [deg]")
    lon: float = Field(ge=-180, le=180, description="longitude of the local frame's origin [deg]")


class WorldSpec(_Model):
    current: Vec2 = Field((0.0, 0.0), description="ocean current [east, north] [m/s]")
    current_gradient: tuple[Vec2, Vec2] = Field(
        ((0.0, 0.0), (0.0, 0.0)),
        description="spatially varying current: [[du/dx, du/dy], [dv/dx, dv/dy]] [1/s]; the "
        "current at (x, y) is current + gradient . (x, y); it moves the spill and the vessels",
    )
    wind: Vec2 = Field((0.0, 0.0), description="wind at 10 m [east, north] [m/s]")
    origin: OriginSpec | None = Field(
        None, description="WGS84 origin of the ENU frame; null: the outline file's centroid"
    )


class SearchSpec(_Model):
    """The drone's search pattern before it first sees the spill (encircling missions)."""

    auto: bool = Field(
        True,
        description="derive a lawn-mower from the spill: it starts outside the spill, near it, "
        "and crosses it; false: fly mission.path",
    )
    standoff_m: float = Field(
        40.0, gt=0, description="how far outside the spill's extent the search starts [m]"
    )
    spacing_m: float = Field(26.5, gt=0, description="distance between legs [m]")
    n_legs: int = Field(4, ge=1, description="number of legs")
    heading_deg: float = Field(0.0, description="direction of the first leg [deg from east]")


class MissionSpec(_Model):
    kind: Literal["follow", "encircle"] = Field(
        "follow", description="follow the given path, or search and encircle the spill (sec. 8.3)"
    )
    path: PathSpec = Field(default_factory=LawnMowerSpec, description="the reference path C")
    speed_mps: float = Field(0.5, gt=0, description="desired speed V along the reference [m/s]")
    laps: float = Field(1.2, gt=0, description="encircling: laps of the spill before the end")
    search: SearchSpec = Field(default_factory=SearchSpec)
    spill_side: Literal["left", "right"] = Field(
        "right", description="encircling: side of the direction of travel where the spill lies"
    )


class SpillSpec(_Model):
    """The spill: a built-in outline or a user's file, then advection and diffusion."""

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
    resolution_m: float = Field(0.25, gt=0, description="raster cell size [m]")
    threshold: float = Field(0.5, gt=0, lt=1, description="concentration seen as spill")
    diffusivity_m2ps: float = Field(0.002, ge=0, description="diffusivity K [m^2/s]")
    wind_drift_factor: float = Field(0.03, ge=0, le=0.2, description="share of the wind drift")
    update_hz: float = Field(1.0, gt=0, description="rate at which the field evolves [Hz]")


class PlannerSpec(_Model):
    """The drone's online planner (sec. 6; Table A1)."""

    rate_hz: float = Field(1.0, gt=0, description="re-planning rate [Hz]")
    neighbour_radius_m: float = Field(0.6, gt=0, description="N_J of Algorithm 3 [m]")
    lam: float = Field(0.05, ge=0, description="lambda: weight of int |C'|^2 (eq. 58)")
    beta: float = Field(0.01, ge=0, description="beta: weight of int |C''|^2 (eq. 58)")
    rho_m: float = Field(4.0, gt=0, description="metres per control point (eq. 56)")
    min_points: int = Field(15, ge=4, description="fewest ordered points for a re-plan")
    max_range_m: float = Field(80.0, gt=0, description="farther boundary points are dropped [m]")
    max_curvature_per_m: float = Field(1.0, gt=0, description="a tighter bend is refused [1/m]")
    held_control_points_extra: int = Field(
        3, ge=0, le=3, description="add eq. 62's held points back to N_C (0: eq. 56 literally)"
    )
    max_control_points: int = Field(60, ge=4, description="cap on N_C per fit")
    acquisition_range_m: float = Field(
        10.0, gt=0, description="first sight: start once the boundary is this close ahead [m]"
    )
    acquisition_min_area_m2: float = Field(
        50.0, ge=0, description="first sight: the red region must cover this much sea [m^2]"
    )
    consistency_m: float = Field(
        3.0,
        gt=0,
        description="encircling: a new boundary farther than this from the last plan "
        "(median, where they overlap) is another red patch and is refused [m]",
    )
    drift_compensation: bool = Field(
        True,
        description="move each boundary point by the team's current estimate times the time "
        "until the drone gets there (beyond the paper; false: the paper's planner)",
    )


class OutputsSpec(_Model):
    mcap: bool = Field(True, description="write the run's log as run.mcap (Foxglove schemas)")
    log_image_every_s: float = Field(
        5.0, gt=0, description="period of the camera images in the log [s]"
    )
    animation: bool = Field(True, description="write an animated GIF of the mission")
    animation_frames: int = Field(60, ge=2, description="frames of the GIF")


class InitialSpec(_Model):
    """Where a vehicle starts. ``frame: path`` is relative to its desired start point."""

    frame: Literal["path", "world"] = Field(
        "path",
        description="'path': position = [along, left] of the vehicle's desired start point [m] and"
        " heading relative to the path tangent; 'world': absolute east/north [m] and heading",
    )
    position: Vec2 = Field((0.0, 0.0), description="start position [m]")
    heading_deg: float = Field(0.0, description="start heading [deg]")
    gamma: float = Field(0.0, description="initial path parameter of the virtual target")


class ASVSensorsSpec(_Model):
    gnss: GNSSConfig = Field(default_factory=GNSSConfig)
    dvl: DVLConfig = Field(default_factory=DVLConfig)
    ahrs: AHRSConfig = Field(default_factory=AHRSConfig)


class ASVRatesSpec(_Model):
    control_hz: float = Field(10.0, gt=0, description="path-following law and observer [Hz]")
    inner_loop_hz: float = Field(10.0, gt=0, description="surge and yaw-rate PI loops [Hz]")


class ASVSpec(_Model):
    """An autonomous surface vessel (Medusa class)."""

    kind: Literal["asv"] = "asv"
    name: str = Field(min_length=1, description="unique vehicle name")
    model: Literal["kinematic", "dynamic"] = Field(
        "dynamic", description="kinematic (eqs. 8-9) or Medusa 3-DOF dynamics"
    )
    mu: Vec3 = Field((0.0, 0.0, 0.0), description="formation vector [along, left, up] [m]")
    initial: InitialSpec = Field(default_factory=InitialSpec)
    gains: ASVPathFollowingGains = Field(default_factory=ASVPathFollowingGains)
    observer: CurrentObserverGains = Field(default_factory=CurrentObserverGains)
    limits: ASVLimits = Field(default_factory=ASVLimits)
    medusa: MedusaParams = Field(default_factory=MedusaParams)
    sensors: ASVSensorsSpec = Field(default_factory=ASVSensorsSpec)
    rates: ASVRatesSpec = Field(default_factory=ASVRatesSpec)


class QuadSensorsSpec(_Model):
    gnss: GNSSConfig = Field(default_factory=lambda: GNSSConfig(position_std_m=0.1))
    imu: IMUConfig = Field(default_factory=IMUConfig)
    ahrs: AHRSConfig = Field(default_factory=lambda: AHRSConfig(rate_hz=50.0, angle_std_deg=0.2))


class CameraSpec(_Model):
    """The drone's fixed camera (paper sec. 7, eq. 71)."""

    width_px: int = Field(640, gt=0)
    height_px: int = Field(480, gt=0)
    fx: float = Field(381.4, gt=0, description="f_d s_x [px]")
    fy: float = Field(381.4, gt=0, description="f_d s_y [px]")
    cx: float = Field(320.5, description="[px]")
    cy: float = Field(240.5, description="[px]")
    mount_offset_m: Vec3 = Field((0.0, 0.0, -0.021), description="position in the body [m]")
    mount_pitch_deg: float = Field(-45.0, ge=-90, le=90, description="optical-axis pitch [deg]")


class QuadRatesSpec(_Model):
    control_hz: float = Field(50.0, gt=0, description="path-following law and observers [Hz]")


class QuadrotorSpec(_Model):
    """A quadrotor (Iris class) flying at constant altitude."""

    kind: Literal["quadrotor"] = "quadrotor"
    name: str = Field(min_length=1, description="unique vehicle name")
    altitude_m: float = Field(30.0, gt=0, description="flight altitude above the sea [m]")
    mu: Vec3 = Field((0.0, 0.0, 0.0), description="formation vector [along, left, up] [m]")
    initial: InitialSpec = Field(default_factory=InitialSpec)
    disturbance_mps2: Vec3 = Field(
        (0.0, 0.0, 0.0), description="constant wind disturbance d of eq. 10 [m/s^2]"
    )
    gains: QuadrotorPathFollowingGains = Field(default_factory=QuadrotorPathFollowingGains)
    observer: DisturbanceObserverGains = Field(default_factory=DisturbanceObserverGains)
    params: QuadrotorParams = Field(default_factory=QuadrotorParams)
    sensors: QuadSensorsSpec = Field(default_factory=QuadSensorsSpec)
    rates: QuadRatesSpec = Field(default_factory=QuadRatesSpec)
    camera: CameraSpec = Field(default_factory=CameraSpec)


VehicleSpec = Annotated[ASVSpec | QuadrotorSpec, Field(discriminator="kind")]


class LinkSpec(_Model):
    """One radio link (both directions)."""

    latency_s: float = Field(0.05, ge=0, description="transport delay [s]")
    jitter_s: float = Field(0.0, ge=0, description="extra uniform delay in [0, jitter_s] [s]")
    loss: float = Field(0.0, ge=0, le=1, description="independent loss probability")
    burst_enter: float = Field(
        0.0, ge=0, le=1, description="bursty loss (Gilbert-Elliott): P(good -> bad) per message"
    )
    burst_exit: float = Field(0.3, ge=0, le=1, description="P(bad -> good) per message")
    burst_loss: float = Field(1.0, ge=0, le=1, description="loss probability in the bad state")
    max_rate_hz: float | None = Field(
        None, gt=0, description="most messages per second; faster ones are dropped (null: none)"
    )


class LinkOverride(LinkSpec):
    between: tuple[str, str] = Field(description="the two vehicles this link joins")


class NetworkSpec(_Model):
    default_link: LinkSpec = Field(default_factory=LinkSpec, description="every link's settings")
    links: list[LinkOverride] = Field(
        default_factory=list, description="settings of particular links, overriding the default"
    )


Edge = tuple[str, str] | tuple[str, str, float]


class CoordinationSpec(_Model):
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
    if rate_hz > physics_hz or abs(ratio - round(ratio)) > 1e-9:
        raise ValueError(
            f"{where}: must divide simulation.physics_hz = {physics_hz:g} Hz into whole steps,"
            f" got {rate_hz:g} Hz"
        )


class Scenario(_Model):
    """A complete mission."""

    name: str = Field(min_length=1, description="scenario name (used for the output folder)")
    description: str = Field("", description="what this scenario is")
    seed: int = Field(0, ge=0, description="random seed (sensor noise); same seed, same metrics")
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
    planner: PlannerSpec = Field(default_factory=PlannerSpec)
    outputs: OutputsSpec = Field(default_factory=OutputsSpec)
    faults: list[FaultSpec] = Field(
        default_factory=list, description="faults injected during the run (see --faults)"
    )

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        names = [v.name for v in self.vehicles]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise ValueError(
                    f"vehicles[{i}].name: {name!r} is used twice; names must be unique"
                )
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
        for k, fault in enumerate(self.faults):
            for name in (getattr(fault, "vehicle", None), *(getattr(fault, "between", None) or ())):
                if name is not None and name not in names:
                    raise ValueError(
                        f"faults[{k}]: unknown vehicle {name!r} (vehicles: {', '.join(names)})"
                    )
        if self.mission.kind == "encircle":
            if self.spill is None:
                raise ValueError("spill: an encircling mission needs a spill")
            if not any(isinstance(v, QuadrotorSpec) for v in self.vehicles):
                raise ValueError("vehicles: an encircling mission needs a quadrotor with a camera")
            if len(self.vehicles) > 1 and self.coordination is None:
                raise ValueError("coordination: a team encircling needs a communication graph")
            _check_rate(phys, self.planner.rate_hz, "planner.rate_hz")
        if self.coordination is not None:
            _check_rate(phys, self.coordination.trigger_rate_hz, "coordination.trigger_rate_hz")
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
        return self

    def graph(self) -> CommunicationGraph | None:
        if self.coordination is None:
            return None
        return CommunicationGraph([v.name for v in self.vehicles], self.coordination.edges)

    def link_config(self, a: str, b: str) -> LinkSpec:
        for link in self.network.links:
            if set(link.between) == {a, b}:
                return link
        return self.network.default_link
