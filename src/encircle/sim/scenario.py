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


class WorldSpec(_Model):
    current: Vec2 = Field((0.0, 0.0), description="ocean current [east, north] [m/s]")
    wind: Vec2 = Field((0.0, 0.0), description="wind at 10 m [east, north] [m/s]")


class MissionSpec(_Model):
    path: PathSpec = Field(default_factory=LawnMowerSpec, description="the reference path C")
    speed_mps: float = Field(0.5, gt=0, description="desired speed V along the reference [m/s]")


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
