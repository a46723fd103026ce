"""Vehicle agents: one vehicle = model + sensors + observers + path-following law + radio.

An agent knows only what its own sensors give it (noisy, at their rates) and what its radio
delivers; the simulator owns the true state and steps the physics. The model and the law are
built from the scenario through the registry (``contracts.py`` says what they must offer).
Everything is scheduled on integer physics ticks so that a seeded run is reproducible bit for
bit. Hooks let faults act without the agent knowing them: ``gnss_filter`` (a fix withheld or
offset) and ``available`` (a vehicle that dropped out).
"""

from __future__ import annotations

import bisect
import logging
import math
from collections import deque
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from encircle import registry
from encircle.config.scenario import ASVSpec, InitialSpec, QuadrotorSpec
from encircle.control.observers import (
    ComplementaryPositionFilter,
    CurrentObserver,
    NavigationFilter,
)
from encircle.coordination.event_triggered import EventTriggeredCoordinator
from encircle.coordination.messages import GammaBroadcast
from encircle.geometry.formation import FormationPath, SpeedProfile
from encircle.geometry.frames import body_to_world, unit
from encircle.geometry.paths import BSplinePath, Elevated, Path
from encircle.planning.altitude import AltitudeProfile, ramp
from encircle.planning.offset import FormationConfig, OffsetPathBuilder
from encircle.records import VehicleSample
from encircle.sim.clock import period
from encircle.sim.context import Environment, TickContext
from encircle.vehicles.asv import ASVState
from encircle.vehicles.quadrotor import QuadrotorState
from encircle.vehicles.sensors import (
    AHRS,
    DVL,
    IDEAL,
    IMU,
    PROFILES,
    Barometer,
    GNSSReceiver,
    SharedGaussMarkov,
)
from encircle.world.wind import drag_acceleration

log = logging.getLogger(__name__)

DEG = math.pi / 180.0

#: ``handler(message, sender, ctx)`` for one message type
Handler = Callable[[Any, str, TickContext], None]
#: one tick's sensor readings by name (what the vehicle's side gives its onboard side)
Readings = dict[str, Any]


def initial_pose(path: Path, initial: InitialSpec) -> tuple[np.ndarray, float]:
    """World position (2-D) and heading of a vehicle from its scenario ``initial`` block."""
    if initial.frame == "world":
        return np.array(initial.position, dtype=float), initial.heading_deg * DEG
    p, d1 = path.derivatives(initial.gamma, 1)
    tangent = math.atan2(d1[1], d1[0])
    t = unit(tangent)
    n = np.array([-t[1], t[0]])
    pos = p[:2] + initial.position[0] * t + initial.position[1] * n
    return pos, tangent + initial.heading_deg * DEG


def _frame_errors(path: Path, gamma: float, error_world: np.ndarray) -> tuple[float, float, float]:
    """Along- and cross-track components of a horizontal error in the path's tangent frame."""
    d1 = path.first_derivative(gamma)[:2]
    t = d1 / max(float(np.linalg.norm(d1)), 1e-12)
    along = float(error_world[0] * t[0] + error_world[1] * t[1])
    cross = float(t[0] * error_world[1] - t[1] * error_world[0])  # > 0: vehicle left of path
    return along, cross, float(np.linalg.norm(d1))


def _no_fault(t: float, fix: np.ndarray) -> np.ndarray | None:
    return fix


def _always(t: float) -> bool:
    return True


class VehicleAgent:
    """What every agent shares: its reference and own path, the switch between paths, what it
    hears from the team, the coordination step and the gamma of its virtual target."""

    kind = "vehicle"
    law: Any
    model: Any

    def _init_common(
        self,
        spec: Any,
        reference: Path,
        profile: SpeedProfile,
        agent_id: int,
        formation: FormationConfig | None = None,
    ) -> None:
        self.spec, self.name, self.agent_id = spec, spec.name, agent_id
        self.formation = formation or FormationConfig()
        limits = getattr(spec, "limits", None)  # a vessel's (a drone has no offset limit)
        turning = limits.turning_radius() if limits is not None else 0.0
        self.offset_builder = OffsetPathBuilder(spec.mu[1], spec.mu[0], self.formation, turning)
        #: the charted obstacles' keep-out zone for this vessel (set by the engine; None:
        #: open water or not a vessel)
        self.keep_out: Any = None
        self.reference, self.profile = reference, profile
        self.spill_drift = (0.0, 0.0)  # the drift the drone told us the spill has [m/s]
        #: builds the vehicle's own path from a reference when set (the perimeter formation's
        #: offset of the closed boundary, a loiter circle as it is); None: eq. 67 or the offset
        self.path_maker: Callable[[Path], Path] | None = None
        self.path_sharing: Any = None  # a PathSharing, when the mission shares a path
        self.path = self._own_path(reference)
        self.epoch = 0  # path switches so far (see set_reference)
        self.rebases: list[tuple[float, float, float]] = []
        self.team_current: dict[str, tuple[float, float]] = {}
        self.coordinator: EventTriggeredCoordinator | None = None
        self.handlers: dict[type, Handler] = {GammaBroadcast: self._on_gamma}
        self.gnss_filter: Callable[[float, np.ndarray], np.ndarray | None] = _no_fault  # fault hook
        self.available: Callable[[float], bool] = _always  # fault hook (dropout)
        self.broadcast_times: list[float] = []
        self.dropped_messages = 0
        self._gamma_time = 0.0
        self.dt_ctrl = math.inf  # the law's period [s] (each kind sets its own)
        self.v_coord = 0.0
        self.v_coord_dot = 0.0
        self.command = (0.0, 0.0)

    def _own_path(self, reference: Path) -> Path:
        raise NotImplementedError

    @property
    def state(self) -> Any:
        return self.model.state

    @property
    def position_xy(self) -> tuple[float, float]:
        raise NotImplementedError

    def on_tick(self, ctx: TickContext) -> None:
        """Sensors, observers and the law, each at its own rate: ``sense`` (the vehicle's
        side), ``take`` and ``control`` (onboard), ``actuate`` (the vehicle's side), which a
        distributed run splits between the world and the vehicle's process."""
        raise NotImplementedError

    #: the readings the navigation started from (``init_navigation``)
    initial_readings: Readings

    def sense_initial(self) -> Readings:
        raise NotImplementedError

    def sense(self, k: int) -> Readings:
        raise NotImplementedError

    def actuate(self, k: int, command: tuple[Any, ...] | None) -> None:
        raise NotImplementedError

    def init_navigation(self, readings: Readings) -> None:
        raise NotImplementedError

    def take(self, readings: Readings) -> None:
        raise NotImplementedError

    def control(self, k: int, t: float) -> tuple[Any, ...] | None:
        raise NotImplementedError

    def physics(self, dt: float, env: Environment) -> None:
        raise NotImplementedError

    def sample(self, t: float, env: Environment) -> VehicleSample:
        raise NotImplementedError

    estimate_name = "estimate"

    def estimate_truth(self, env: Environment) -> tuple[float, ...]:
        """The true value of what this vehicle's observer estimates (for the metrics)."""
        raise NotImplementedError

    def stop(self) -> None:
        """The vehicle dropped out: hold still."""
        raise NotImplementedError

    def estimated_xy(self) -> tuple[float, float]:
        """Where this vehicle's navigation puts it (horizontal) [m]."""
        raise NotImplementedError

    def tangent_norm(self, gamma: float) -> float:
        d1 = self.reference.first_derivative(gamma)
        return float(math.hypot(d1[0], d1[1]))

    def _ends(self) -> tuple[float, float] | None:
        """A non-periodic reference's gamma range (None for a closed one, or none known)."""
        ref = self.reference
        lo, hi = getattr(ref, "gamma_min", None), getattr(ref, "gamma_max", None)
        if getattr(ref, "periodic", False) or lo is None or hi is None:
            return None
        return lo, hi

    def _within(self, gamma: float) -> float:
        """``gamma`` clamped to a non-periodic reference's ends (a part already dropped from
        this copy, or not yet planned)."""
        ends = self._ends()
        return gamma if ends is None else min(max(gamma, ends[0]), ends[1])

    def tangent_norm_within(self, gamma: float) -> float:
        """``|C'|`` of the reference, beyond a non-periodic curve's ends the end's value rather
        than the end polynomial's growth (265 m per unit two units before a trimmed copy's
        start)."""
        return self.tangent_norm(self._within(gamma))

    def positions_within(self, gammas: np.ndarray) -> np.ndarray:
        """The reference's points ``(q, 2)`` at a 1-D array of gammas (each clamped to a
        non-periodic curve's ends, as :meth:`_within`)."""
        ends = self._ends()
        g = np.asarray(gammas, dtype=float).reshape(-1)
        if ends is not None:
            g = np.clip(g, *ends)
        return self.reference.position(g)[:, :2]

    def set_reference(
        self,
        reference: Path,
        rebase: tuple[float, float, float] | None = None,
        speed_mps: float | None = None,
    ) -> None:
        """Follow a new reference curve. ``rebase = (old_gamma, new_gamma, scale)`` maps gamma
        from the old curve's scale to the new one's (``new + (gamma - old) * scale``); without it
        the new curve shares the old one's gamma (a grown spline). ``speed_mps``: a new V."""
        self.reference = reference
        speed = self.profile.speed_mps if speed_mps is None else speed_mps
        self.profile = SpeedProfile(reference, speed)
        self._rebuild_path()
        if rebase is not None:
            old, new, scale = rebase
            self.law.gamma = new + (self.law.gamma - old) * scale
            self.law.gamma_dot *= scale
            if self.coordinator is not None:
                self.coordinator.rebase(old, new, scale)
            self.epoch += 1
            self.rebases.append(rebase)

    def _rebuild_path(self) -> None:
        """The vehicle's own path from its reference (after a new reference or altitude)."""
        ref = self.reference
        self.path = self.path_maker(ref) if self.path_maker else self._own_path(ref)
        self.law.set_path(self.path, self.profile)

    # -- the radio -------------------------------------------------------------------------
    def receive(self, message: Any, sender: str, ctx: TickContext) -> None:
        """A message the radio delivered: to the handler of its type (or counted, dropped)."""
        handler = self.handlers.get(type(message))
        if handler is None:
            self.dropped_messages += 1
            log.debug("%s: no handler for %s from %s", self.name, type(message).__name__, sender)
            return
        handler(message, sender, ctx)

    def _on_gamma(self, msg: GammaBroadcast, sender: str, ctx: TickContext) -> None:
        if self.coordinator is not None:
            self.receive_gamma(sender, msg.gamma, msg.epoch, msg.send_time, ctx.t, msg.position)
        self.report_current(sender, msg.current)

    def receive_gamma(
        self,
        sender: str,
        gamma: float,
        epoch: int,
        send_time: float,
        t: float,
        position: tuple[float, float] | None = None,
    ) -> None:
        """A neighbour's broadcast, mapped onto this vehicle's current path if it was sent
        before a path switch this vehicle has already made (one sent after a switch this
        vehicle has not yet made is dropped: the path update comes with or before it)."""
        if epoch > self.epoch:
            log.debug(
                "%s: gamma of epoch %d from %s ahead of ours: dropped", self.name, epoch, sender
            )
            return
        for old, new, scale in self.rebases[epoch:]:
            gamma = new + (gamma - old) * scale
        assert self.coordinator is not None
        self.coordinator.on_message(sender, gamma, send_time, t, position)

    def observe_drift(self, drift: tuple[float, float]) -> None:
        """The spill's drift as the drone estimates it (comes with its path updates)."""
        if all(math.isfinite(d) for d in drift):
            self.spill_drift = (float(drift[0]), float(drift[1]))

    def report_current(self, sender: str, current: tuple[float, float]) -> None:
        if all(math.isfinite(c) for c in current):
            self.team_current[sender] = (float(current[0]), float(current[1]))

    def current_estimate(self) -> tuple[float, float]:
        """What this vehicle knows of the current: its own observer, or its team's reports."""
        observer = getattr(self, "observer", None)
        if observer is not None:
            return float(observer.current[0]), float(observer.current[1])
        if not self.team_current:
            return math.nan, math.nan
        values = np.array(list(self.team_current.values()))
        return float(values[:, 0].mean()), float(values[:, 1].mean())

    def gamma_at(self, t: float) -> float:
        """The virtual target's gamma at time ``t`` (the law holds it for its next step);
        beyond that step, the law's gamma: a vehicle whose law no longer steps (dropped out,
        or its process lost) holds its virtual target, it does not run on at its last rate
        (a killed vessel's gamma once ran on for 24 s, past the live one's)."""
        if t > self._gamma_time + 0.5 * self.dt_ctrl:  # the step it was held for is past
            return self.law.gamma
        return self.law.gamma - self.law.gamma_dot * (self._gamma_time - t)

    def coordinate(self, ctx: TickContext) -> None:
        """One trigger check of Algorithm 1: the coordination speed the law will use, and a
        broadcast of gamma when the trigger fires."""
        assert self.coordinator is not None
        t = ctx.t
        # a vessel's position for the others' separation rule (the drone flies above them)
        position = self.estimated_xy() if self.kind == "asv" else (math.nan, math.nan)
        out = self.coordinator.step(t, self.gamma_at(t), self.law.gamma_dot, position)
        self.v_coord, self.v_coord_dot = out.v_coord, out.v_coord_dot
        if out.broadcast:
            msg = GammaBroadcast(
                self.agent_id, t, out.gamma, self.epoch, self.current_estimate(), position
            )
            ctx.network.broadcast(self.name, msg.encode(), t)
            self.broadcast_times.append(t)

    # -- records ---------------------------------------------------------------------------
    def _row(
        self,
        t: float,
        xyz: tuple[float, float, float],
        yaw: float,
        speed: float,
        gamma: float,
        p_d: np.ndarray,
        err_xy: np.ndarray,
        err_norm: float,
        estimate: tuple[float, ...],
    ) -> tuple[float, ...]:
        """One recorded row (RECORD_FIELDS) from the vehicle-specific measurements."""
        along, cross, tangent_norm = _frame_errors(self.path, gamma, err_xy)
        v_d = float(self.profile(gamma)[0]) + self.v_coord
        return (
            t,
            float(xyz[0]),
            float(xyz[1]),
            float(xyz[2]),
            yaw,
            speed,
            gamma,
            self.law.gamma_dot,
            v_d,
            float(p_d[0]),
            float(p_d[1]),
            cross,
            along,
            err_norm,
            speed - tangent_norm * v_d,
            self.law.e_gamma,
            *estimate,
            self.command[0],
            self.command[1],
            self.v_coord,
        )


class ASVAgent(VehicleAgent):
    """An ASV: a vessel model, GNSS/DVL/AHRS, the eq. 19 observer and the eqs. 21-22 law."""

    kind = "asv"
    estimate_name = "current_estimate"  # eq. 19's ocean current

    def __init__(
        self,
        spec: ASVSpec,
        reference: Path,
        profile: SpeedProfile,
        physics_hz: float,
        rng: np.random.Generator,
        noise: bool,
        agent_id: int = 0,
        formation: FormationConfig | None = None,
        navigation: str = "ideal",
        gnss_common: SharedGaussMarkov | None = None,
        gnss_bases: Mapping[str, GNSSReceiver] | None = None,
    ) -> None:
        self._init_common(spec, reference, profile, agent_id, formation)
        nav = PROFILES[navigation]
        slow = np.random.default_rng(rng.bit_generator.seed_seq.spawn(1)[0])  # type: ignore[attr-defined]
        pos, psi = initial_pose(self.path, spec.initial)
        state = ASVState(x=float(pos[0]), y=float(pos[1]), psi=psi)
        dt = 1.0 / physics_hz
        where = f"vehicles.{spec.name}"
        self.model = registry.build(
            "vessel_model",
            spec.model,
            f"{where}.model",
            state=state,
            limits=spec.limits,
            physics_dt=dt,
            params=spec.medusa,
        )
        self.law = registry.build(
            "vessel_guidance",
            spec.guidance,
            f"{where}.guidance",
            path=self.path,
            speed_profile=profile,
            gains=spec.gains,
            gamma0=spec.initial.gamma,
        )
        sensors = spec.sensors
        self.gnss = GNSSReceiver(sensors.gnss, rng, noise, nav, slow, gnss_common, gnss_bases)
        self.dvl_sensor = DVL(sensors.dvl, rng, noise, nav, slow)
        self.ahrs = AHRS(sensors.ahrs, rng, noise, nav, slow)
        self.p_ctrl = period(physics_hz, spec.rates.control_hz)
        self.p_inner = period(physics_hz, spec.rates.inner_loop_hz)
        self.p_gnss = period(physics_hz, sensors.gnss.rate_hz)
        self.p_dvl = period(physics_hz, sensors.dvl.rate_hz)
        self.p_ahrs = period(physics_hz, sensors.ahrs.rate_hz)
        self.dt_ctrl = self.p_ctrl * dt
        self.dt_inner = self.p_inner * dt
        self.dt = dt
        self.init_navigation(self.sense_initial())

    def _own_path(self, reference: Path) -> Path:
        """Eq. 67 on the search path; on a planned path, the offset formation (or eq. 67)."""
        if isinstance(reference, BSplinePath) and self.formation.kind == "offset":
            # a vessel mu_x behind reaches each stretch -mu_x / V later than the drone did,
            # when the edge has drifted on
            speed = max(self.profile.speed_mps, 1e-6)
            lag_s = -float(self.spec.mu[0]) / speed
            shift = np.asarray(self.spill_drift) * lag_s
            # the boundary's offset only on the path the drone planned along it (a copy
            # shared to us), not on a drifting search pattern (a B-spline too, whose lanes
            # the closing of the closed targets would merge: first sight 112 -> 1117 s)
            sharing = self.path_sharing
            boundary = sharing is not None and sharing.copy is not None
            # and a target that stands ahead of or behind its foot by more than mu_x (the
            # closed targets round a bend) by the drift over its own lead
            per_m = np.asarray(self.spill_drift) / speed
            return self.offset_builder.build(reference, shift, boundary, per_m)
        return FormationPath(reference, self.spec.mu)

    # -- the vehicle's side (world): sensors from the true state, the inner loops -----------
    def sense_initial(self) -> Readings:
        """What the navigation starts from (read before the first tick)."""
        return self.sense(0)

    def sense(self, k: int) -> Readings:
        """The readings of the sensors due at tick ``k``, from the true state (an outage's
        fix is NaN: the filter dead-reckons)."""
        s = self.model.state
        out: Readings = {}
        if k % self.p_gnss == 0:
            t = k * self.dt
            fix = self.gnss_filter(t, self.gnss.position((s.x, s.y), t))
            out["fix"] = np.full(2, np.nan) if fix is None else fix
        if k % self.p_dvl == 0:
            out["dvl"] = self.dvl_sensor.velocity((s.u, s.v))
        if k % self.p_ahrs == 0:
            out["heading"] = float(self.ahrs.angles(s.psi))
        return out

    def actuate(self, k: int, command: tuple[Any, ...] | None) -> None:
        """The law's command (surge, yaw rate) to the inner loops, which run at their rate on
        the vehicle's own high-rate velocity and yaw rate."""
        if command is not None:
            self.model.set_reference(*command)
        if k % self.p_inner == 0:
            self.model.inner_loop(self.dt_inner)

    # -- onboard: navigation and the law ---------------------------------------------------
    def init_navigation(self, readings: Readings) -> None:
        self.initial_readings = readings
        self.take(readings)
        self.observer = CurrentObserver(self.spec.observer, self.fix)
        self.position_filter = ComplementaryPositionFilter(
            self.spec.observer.position_gain, self.fix
        )

    def take(self, readings: Readings) -> None:
        """The latest reading of each sensor (the law uses the latest at its rate)."""
        if "fix" in readings:
            self.fix = readings["fix"]
        if "dvl" in readings:
            self.dvl = readings["dvl"]
        if "heading" in readings:
            self.heading = readings["heading"]

    def on_tick(self, ctx: TickContext) -> None:
        k = ctx.k
        self.take(self.sense(k))
        self.actuate(k, self.control(k, ctx.t))

    def control(self, k: int, t: float) -> tuple[Any, ...] | None:
        """Eq. 19's observer, the position filter and the law, at the control rate; the
        command, or None between control ticks."""
        if k % self.p_ctrl == 0:
            self.observer.update(self.fix, self.heading, self.dvl, self.dt_ctrl)
            u, v = float(self.dvl[0]), float(self.dvl[1])
            gx, gy = body_to_world(u, v, self.heading)
            ground = (gx + self.observer.current[0], gy + self.observer.current[1])
            position = self.position_filter.update(self.fix, ground, self.dt_ctrl)
            cmd = self.law.step(
                position,
                self.heading,
                self.dvl,
                self.observer.current,
                self.dt_ctrl,
                self.v_coord,
                self.v_coord_dot,
            )
            self.command = (cmd.surge_mps, cmd.yaw_rate_rps)
            self._gamma_time = t + self.dt_ctrl
            return self.command
        return None

    def physics(self, dt: float, env: Environment) -> None:
        self.model.step(dt, env.current_at(self.position_xy))

    def estimated_xy(self) -> tuple[float, float]:
        p = self.position_filter.position
        return float(p[0]), float(p[1])

    @property
    def position_xy(self) -> tuple[float, float]:
        return self.model.state.x, self.model.state.y

    def sample(self, t: float, env: Environment) -> VehicleSample:
        s = self.model.state
        gamma = self.gamma_at(t)
        p_d = self.path.position(gamma)
        # the law's target point lies |delta| behind the virtual target along the heading
        target = p_d + self.spec.gains.delta_m * unit(s.psi)
        err = np.array([s.x, s.y]) - target
        vx, vy = s.ground_velocity(env.current_at(self.position_xy))
        est = self.observer.current
        row = self._row(
            t,
            (s.x, s.y, 0.0),
            s.psi,
            math.hypot(vx, vy),
            gamma,
            p_d,
            err,
            float(np.hypot(*err)),
            (float(est[0]), float(est[1]), 0.0),
        )
        return VehicleSample(
            self.name, self.kind, (s.x, s.y, 0.0), (0.0, 0.0, s.psi), row, self.path
        )

    def estimate_truth(self, env: Environment) -> tuple[float, ...]:
        """What the observer should find: the (uniform part of the) ocean current."""
        return env.current

    def stop(self) -> None:
        """Dropped out: no more commands; the inner loops hold zero speed and turn rate."""
        self.model.set_reference(0.0, 0.0)
        self.model.inner_loop(self.dt_inner)


class QuadrotorAgent(VehicleAgent):
    """A quadrotor: eq. 10 with a PX4-like inner loop, GNSS + IMU navigation filter, eqs. 23-38."""

    kind = "quadrotor"
    estimate_name = "disturbance_estimate"  # eqs. 30-34's disturbance d

    def __init__(
        self,
        spec: QuadrotorSpec,
        reference: Path,
        profile: SpeedProfile,
        physics_hz: float,
        rng: np.random.Generator,
        noise: bool,
        agent_id: int = 0,
        formation: FormationConfig | None = None,
        navigation: str = "ideal",
        gnss_common: SharedGaussMarkov | None = None,
        gnss_bases: Mapping[str, GNSSReceiver] | None = None,
    ) -> None:
        #: the altitude reference along the path (issue 16's dynamic altitude); None: the
        #: spec's fixed altitude_m
        self.altitude_profile: AltitudeProfile | None = None
        self._init_common(spec, reference, profile, agent_id, formation)
        nav = PROFILES[navigation]
        slow = np.random.default_rng(rng.bit_generator.seed_seq.spawn(1)[0])  # type: ignore[attr-defined]
        elevated = self.path
        assert isinstance(elevated, Elevated)
        pos, psi = initial_pose(elevated.planar, spec.initial)
        state = QuadrotorState(position=np.array([pos[0], pos[1], elevated.altitude]), yaw=psi)
        where = f"vehicles.{spec.name}"
        self.model = registry.build(
            "aircraft_model", spec.model, f"{where}.model", state=state, params=spec.params
        )
        self._base_disturbance = np.array(spec.disturbance_mps2, dtype=float)
        self.model.disturbance = self._base_disturbance.copy()
        self.law = registry.build(
            "aircraft_guidance",
            spec.guidance,
            f"{where}.guidance",
            path=self.path,
            speed_profile=profile,
            gains=spec.gains,
            observer_gains=spec.observer,
            gamma0=spec.initial.gamma,
        )
        dt = 1.0 / physics_hz
        self.p_ctrl = period(physics_hz, spec.rates.control_hz)
        self.p_gnss = period(physics_hz, spec.sensors.gnss.rate_hz)
        self.dt_ctrl = self.p_ctrl * dt
        sensors = spec.sensors
        self.gnss = GNSSReceiver(sensors.gnss, rng, noise, nav, slow, gnss_common, gnss_bases)
        self.imu = IMU(sensors.imu, rng, noise)
        self.ahrs = AHRS(sensors.ahrs, rng, noise, nav, slow)
        self.baro = Barometer(sensors.baro, rng, noise, nav, slow)
        self._use_baro = nav is not IDEAL  # ideal: GNSS height alone, as before
        self.p_baro = period(physics_hz, sensors.baro.rate_hz)
        self.baro_altitude = float(state.position[2])
        #: ``(t, estimated position, true attitude)`` at the control rate for the last second,
        #: kept when the camera's frames arrive late (the AHRS reads the attitude at lookup)
        self.keep_pose_log = False
        self._last_attitude_t: float | None = None
        #: the AHRS's reading for the frame being planned, when the world read it (the
        #: drone's onboard process in a distributed run); None: read the AHRS here
        self.attitude_reading: tuple[float, ...] | None = None
        self._now = 0.0  # the time of the last tick
        self._pose_log: deque[tuple[float, tuple[float, ...], tuple[float, ...]]] = deque(
            maxlen=max(2, round(spec.rates.control_hz))
        )
        self.dt = dt
        #: the camera's gimbal tilt [deg] (0: the mount's pitch) and since when each held, for
        #: a frame stamped in the past (its tilt is the one that held when it was taken)
        self.gimbal_tilt_deg = 0.0
        self._tilts: deque[tuple[float, float]] = deque([(-math.inf, 0.0)], maxlen=8)
        self.init_navigation(self.sense_initial())

    # -- the vehicle's side (world): sensors from the true state, the inner loop ------------
    def sense_initial(self) -> Readings:
        """What the navigation starts from: a first fix (read before the first tick)."""
        return {"fix": self.gnss.position(self.model.state.position)}

    def sense(self, k: int) -> Readings:
        """The readings due at tick ``k`` from the true state: the IMU at the control rate,
        the barometer, the GNSS fix (None in an outage) and velocity at theirs."""
        s = self.model.state
        out: Readings = {}
        if k % self.p_ctrl == 0:
            out["accel"] = self.imu.acceleration(self.model.acceleration())
        if self._use_baro and k % self.p_baro == 0:
            out["baro"] = self.baro.altitude(float(s.position[2]))
        if k % self.p_gnss == 0:
            t = k * self.dt
            out["fix"] = self.gnss_filter(t, self.gnss.position(s.position, t))
            out["velocity"] = self.gnss.velocity(s.velocity)
        return out

    def actuate(self, k: int, command: tuple[Any, ...] | None) -> None:
        """The law's acceleration and yaw to the attitude and thrust inner loop."""
        if command is not None:
            self.model.set_reference(*command)

    # -- onboard: navigation and the law ---------------------------------------------------
    def init_navigation(self, readings: Readings) -> None:
        self.initial_readings = readings
        sensors = self.spec.sensors
        self.nav = NavigationFilter(
            readings["fix"],
            np.zeros(3),
            sensors.imu.accel_std_mps2,
            sensors.gnss.position_std_m,
            sensors.gnss.velocity_std_mps,
        )

    def estimated_xy(self) -> tuple[float, float]:
        return float(self.nav.position[0]), float(self.nav.position[1])

    def _fuse_height(self, fix: np.ndarray) -> np.ndarray:
        """The fix's height fused with the barometer's, weighted by the inverse of each one's
        error variance (white noise plus its slow error), as an EKF with both height sources."""
        var_g, var_b = self.gnss.vertical_variance, self.baro.variance
        if not (var_g + var_b > 0):
            return fix
        w = var_g / (var_g + var_b) if var_b > 0 else 1.0
        out = np.array(fix, dtype=float)
        out[2] = w * self.baro_altitude + (1.0 - w) * fix[2]
        return out

    def _own_path(self, reference: Path) -> Path:
        planar = FormationPath(reference, (self.spec.mu[0], self.spec.mu[1], 0.0))
        return Elevated(planar, self.spec.altitude_m + self.spec.mu[2], self.altitude_profile)

    def set_reference(
        self,
        reference: Path,
        rebase: tuple[float, float, float] | None = None,
        speed_mps: float | None = None,
    ) -> None:
        if rebase is not None and self.altitude_profile is not None:
            self.altitude_profile = self.altitude_profile.shifted(*rebase)
        super().set_reference(reference, rebase, speed_mps)

    def set_altitude(self, target_m: float, climb_rate_mps: float) -> None:
        """Climb or descend to ``target_m`` (above the sea, with the formation's mu_z): a
        smooth ramp along the path from where the drone is, within ``climb_rate_mps``. A
        ramp under way is finished first (a new one then goes straight to the latest
        target): a quintic begun mid-ramp, matching its slope, overshot a near target by
        up to 11 m (60 m allowed, 71.5 m flown), and one extending a climb to a further
        target by up to 8.7 m (68.7 m flown; the path's |C'| changes between plans)."""
        gamma = float(self.law.gamma)
        target = float(target_m) + self.spec.mu[2]
        profile = self.altitude_profile
        if profile is None:
            level = self.spec.altitude_m + self.spec.mu[2]
        elif gamma < profile.g1:
            return  # climbing or descending: on to the latest target once level
        else:
            level = profile.h1
        if target == level:
            return
        self.altitude_profile = ramp(
            None,
            gamma,
            level,
            target,
            self.profile.speed_mps,
            self.tangent_norm_within(gamma),
            climb_rate_mps,
        )
        self._rebuild_path()

    def set_gimbal(self, tilt_deg: float, t: float) -> None:
        """Tilt the camera to ``tilt_deg`` from time ``t`` on (its gimbal slews within a
        fraction of the frame period: planning/gimbal.py)."""
        tilt = float(tilt_deg)
        if tilt != self.gimbal_tilt_deg:
            self._tilts.append((float(t), tilt))
            self.gimbal_tilt_deg = tilt

    def gimbal_tilt_at(self, t: float) -> float:
        """The tilt the gimbal read at time ``t`` (a frame's stamp): the last one set by then
        (clamped to the oldest kept)."""
        tilt = self._tilts[0][1]
        for t_set, value in self._tilts:
            if t_set > t:
                break
            tilt = value
        return tilt

    def _read_attitude(self, attitude: tuple[float, ...], t: float) -> tuple[float, ...]:
        """The AHRS's reading of ``attitude`` at ``t`` (its heading bias moves on by the time
        since the last reading: the planner reads it once a frame, not at the AHRS's rate)."""
        if self.attitude_reading is not None:  # the world read the AHRS (another process)
            return self.attitude_reading
        elapsed = None if self._last_attitude_t is None else t - self._last_attitude_t
        self._last_attitude_t = t
        return tuple(float(a) for a in self.ahrs.angles(attitude, elapsed))

    def estimated_pose(self, t: float | None = None) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The pose the drone's navigation gives now (``t``): filtered position, AHRS attitude."""
        s = self.model.state
        att = self._read_attitude((s.roll, s.pitch, s.yaw), self._now if t is None else t)
        return tuple(float(v) for v in self.nav.position), att

    def estimated_pose_at(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The pose the navigation gave at time ``t`` (a frame's stamp): the filtered position
        and the AHRS's reading of the attitude then, from the last second kept at the control
        rate (interpolated; clamped to the oldest and newest)."""
        log = self._pose_log
        if not log:
            return self.estimated_pose(t)
        times = [e[0] for e in log]
        j = bisect.bisect_left(times, t)
        if j <= 0 or j >= len(log):
            _, pos, att = log[0 if j <= 0 else -1]
        else:
            (t0, p0, a0), (t1, p1, a1) = log[j - 1], log[j]
            w = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
            pos = tuple(a + w * (b - a) for a, b in zip(p0, p1, strict=True))
            att = tuple(
                a + w * math.remainder(b - a, math.tau) for a, b in zip(a0, a1, strict=True)
            )
        return tuple(float(v) for v in pos), self._read_attitude(att, t)

    def on_tick(self, ctx: TickContext) -> None:
        k = ctx.k
        self.take(self.sense(k))
        self.actuate(k, self.control(k, ctx.t))

    def take(self, readings: Readings) -> None:
        """The navigation filter: predict with the IMU, correct with the GNSS fix (its
        height fused with the barometer's)."""
        if "accel" in readings:
            self.nav.predict(readings["accel"], self.dt_ctrl)
        if "baro" in readings:
            self.baro_altitude = readings["baro"]
        if "velocity" in readings:
            fix = readings["fix"]
            if fix is not None and self._use_baro:
                fix = self._fuse_height(fix)
            self.nav.correct(fix, None if fix is None else readings["velocity"])

    def control(self, k: int, t: float) -> tuple[Any, ...] | None:
        """Eqs. 23-38 at the control rate: (acceleration, yaw) for the inner loop, or None."""
        self._now = t
        if k % self.p_ctrl != 0:
            return None
        cmd = self.law.step(
            self.nav.position, self.nav.velocity, self.dt_ctrl, self.v_coord, self.v_coord_dot
        )
        self.command = (float(np.linalg.norm(cmd.accel_mps2)), cmd.yaw_rad)
        self._gamma_time = t + self.dt_ctrl
        self.log_pose(t)
        return (cmd.accel_mps2, cmd.yaw_rad)

    def log_pose(self, t: float) -> None:
        """At a control tick, for frames stamped in the past (camera latency): the estimated
        position and the true attitude, which the AHRS reads when the planner looks the pose
        up. Split into processes, the drone's process uses the positions (its own estimate)
        and the world the attitudes (it reads the AHRS): each logs both, and each half is
        read where it is true."""
        if self.keep_pose_log:
            s = self.model.state
            position = tuple(float(v) for v in self.nav.position)
            self._pose_log.append((t, position, (s.roll, s.pitch, s.yaw)))

    def physics(self, dt: float, env: Environment) -> None:
        """The air pushes the drone (drag in the wind at its height, eq. 10's d), then it moves."""
        s, p = self.model.state, self.spec.params
        drag = drag_acceleration(
            s.velocity,
            env.air_velocity(float(s.position[2])),
            p.drag_linear_per_s,
            p.drag_quadratic_per_m,
        )
        self.model.disturbance = self._base_disturbance + drag
        self.model.step(dt)

    @property
    def position_xy(self) -> tuple[float, float]:
        return float(self.model.state.position[0]), float(self.model.state.position[1])

    def sample(self, t: float, env: Environment) -> VehicleSample:
        s = self.model.state
        gamma = self.gamma_at(t)
        p_d = self.path.position(gamma)
        err = s.position - p_d
        est = self.law.disturbance_estimate
        position = (float(s.position[0]), float(s.position[1]), float(s.position[2]))
        row = self._row(
            t,
            position,
            s.yaw,
            float(np.linalg.norm(s.velocity)),
            gamma,
            p_d,
            err[:2],
            float(np.linalg.norm(err)),
            tuple(float(v) for v in est),
        )
        return VehicleSample(
            self.name, self.kind, position, (s.roll, s.pitch, s.yaw), row, self.path
        )

    def estimate_truth(self, env: Environment) -> tuple[float, ...]:
        """What the observer should find: the disturbance acting on the model."""
        return tuple(float(d) for d in self.model.disturbance)

    def stop(self) -> None:
        """Dropped out: the inner loop holds a hover where the drone is."""
        self.model.set_reference(-self.model.state.velocity, self.model.state.yaw)


#: vehicle kind -> agent class, each built as ``cls(spec, reference, profile, physics_hz, rng,
#: noise, agent_id=)``
AGENTS: dict[str, Callable[..., VehicleAgent]] = {"asv": ASVAgent, "quadrotor": QuadrotorAgent}
