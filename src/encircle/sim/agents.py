"""Vehicle agents: one vehicle = model + sensors + observers + path-following law.

An agent knows only what its own sensors give it (noisy, at their rates); the simulator owns the
true state and steps the physics. Everything is scheduled on integer physics ticks so that a
seeded run is reproducible bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from encircle.control.asv_path_following import ASVPathFollowing
from encircle.control.observers import (
    ComplementaryPositionFilter,
    CurrentObserver,
    NavigationFilter,
)
from encircle.control.quadrotor_path_following import QuadrotorPathFollowing
from encircle.geometry.formation import FormationPath, SpeedProfile
from encircle.geometry.paths import Elevated, Path
from encircle.sim.scenario import ASVSpec, InitialSpec, QuadrotorSpec
from encircle.vehicles.asv import ASVKinematic, ASVState, MedusaDynamic
from encircle.vehicles.quadrotor import Quadrotor, QuadrotorState
from encircle.vehicles.sensors import noisy

DEG = math.pi / 180.0

#: Recorded columns, the same for every vehicle (z and the third estimate are 0 for an ASV).
RECORD_FIELDS = (
    "t",
    "x",
    "y",
    "z",
    "yaw",
    "speed",
    "gamma",
    "gamma_dot",
    "v_d",
    "pd_x",
    "pd_y",
    "cross_track",
    "along_track",
    "pf_error",
    "speed_error",
    "e_gamma",
    "est_x",
    "est_y",
    "est_z",
    "cmd_0",
    "cmd_1",
    "v_coord",
)


def _period(physics_hz: float, rate_hz: float) -> int:
    return max(1, round(physics_hz / rate_hz))


def initial_pose(path: Path, initial: InitialSpec) -> tuple[np.ndarray, float]:
    """World position (2-D) and heading of a vehicle from its scenario ``initial`` block."""
    if initial.frame == "world":
        return np.array(initial.position, dtype=float), initial.heading_deg * DEG
    p, d1 = path.derivatives(initial.gamma, 1)
    tangent = math.atan2(d1[1], d1[0])
    t = np.array([math.cos(tangent), math.sin(tangent)])
    n = np.array([-t[1], t[0]])
    pos = p[:2] + initial.position[0] * t + initial.position[1] * n
    return pos, tangent + initial.heading_deg * DEG


def _frame_errors(path: Path, gamma: float, error_world: np.ndarray):
    """Along- and cross-track components of a horizontal error in the path's tangent frame."""
    d1 = path.first_derivative(gamma)[:2]
    t = d1 / max(float(np.linalg.norm(d1)), 1e-12)
    along = float(error_world[0] * t[0] + error_world[1] * t[1])
    cross = float(t[0] * error_world[1] - t[1] * error_world[0])  # > 0: vehicle left of path
    return along, cross, float(np.linalg.norm(d1))


class VehicleAgent:
    """What every agent shares: its reference and own path, the switch between paths, what it
    hears from the team, the coordination step and the gamma of its virtual target."""

    kind = "vehicle"

    def _init_common(self, spec, reference: Path, profile: SpeedProfile, rng, noise) -> None:
        self.spec, self.name, self.rng, self.noise = spec, spec.name, rng, noise
        self.reference, self.profile = reference, profile
        self.path = self._own_path(reference)
        self.epoch = 0  # path switches so far (see set_reference)
        self.rebases: list[tuple[float, float, float]] = []
        self.team_current: dict[str, tuple[float, float]] = {}
        self.coordinator = None  # an EventTriggeredCoordinator, in a team
        self.faults = None  # a FaultInjector, when the scenario has faults
        self._gamma_time = 0.0
        self.v_coord = 0.0
        self.v_coord_dot = 0.0
        self.command = (0.0, 0.0)

    def _own_path(self, reference: Path) -> Path:
        raise NotImplementedError

    @property
    def state(self):
        return self.model.state

    def tangent_norm(self, gamma: float) -> float:
        d1 = self.reference.first_derivative(gamma)
        return float(math.hypot(d1[0], d1[1]))

    def set_reference(self, reference: Path, rebase: tuple[float, float, float] | None = None):
        """Follow a new reference curve. ``rebase = (old_gamma, new_gamma, scale)`` maps gamma
        from the old curve's scale to the new one's (``new + (gamma - old) * scale``); without it
        the new curve shares the old one's gamma (a grown spline)."""
        self.reference = reference
        self.profile = SpeedProfile(reference, self.profile.speed_mps)
        self.path = self._own_path(reference)
        self.law.set_path(self.path, self.profile)
        if rebase is not None:
            old, new, scale = rebase
            self.law.gamma = new + (self.law.gamma - old) * scale
            self.law.gamma_dot *= scale
            if self.coordinator is not None:
                self.coordinator.rebase(old, new, scale)
            self.epoch += 1
            self.rebases.append(rebase)

    def receive_gamma(self, sender: str, gamma: float, epoch: int, send_time: float, t: float):
        """A neighbour's broadcast, mapped onto this vehicle's current path if it was sent
        before a path switch this vehicle has already made (one sent after a switch this
        vehicle has not yet made is dropped: the path update comes with or before it)."""
        if epoch > self.epoch:
            return
        for old, new, scale in self.rebases[epoch:]:
            gamma = new + (gamma - old) * scale
        self.coordinator.on_message(sender, gamma, send_time, t)

    def report_current(self, sender: str, current) -> None:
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
        """The virtual target's gamma at time ``t`` (the law holds it for its next step)."""
        return self.law.gamma - self.law.gamma_dot * (self._gamma_time - t)

    def _row(self, t, xyz, yaw, speed, gamma, p_d, err_xy, err_norm, estimate):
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

    def coordinate(self, t: float):
        """One trigger check of Algorithm 1; sets the coordination speed the law will use."""
        out = self.coordinator.step(t, self.gamma_at(t), self.law.gamma_dot)
        self.v_coord, self.v_coord_dot = out.v_coord, out.v_coord_dot
        return out


class ASVAgent(VehicleAgent):
    """An ASV: kinematic or Medusa dynamics, GNSS/DVL/AHRS, eq. 19 observer and eqs. 21-22 law."""

    kind = "asv"

    def __init__(
        self,
        spec: ASVSpec,
        reference: Path,
        profile: SpeedProfile,
        physics_hz: float,
        rng: np.random.Generator,
        noise: bool,
    ) -> None:
        self._init_common(spec, reference, profile, rng, noise)
        pos, psi = initial_pose(self.path, spec.initial)
        state = ASVState(x=float(pos[0]), y=float(pos[1]), psi=psi)
        dt = 1.0 / physics_hz
        if spec.model == "kinematic":
            self.model = ASVKinematic(state, spec.limits)
        else:
            self.model = MedusaDynamic(state, spec.medusa, spec.limits, physics_dt=dt)
        self.law = ASVPathFollowing(self.path, profile, spec.gains, spec.initial.gamma)
        self.p_ctrl = _period(physics_hz, spec.rates.control_hz)
        self.p_inner = _period(physics_hz, spec.rates.inner_loop_hz)
        self.p_gnss = _period(physics_hz, spec.sensors.gnss.rate_hz)
        self.p_dvl = _period(physics_hz, spec.sensors.dvl.rate_hz)
        self.p_ahrs = _period(physics_hz, spec.sensors.ahrs.rate_hz)
        self.dt_ctrl = self.p_ctrl * dt
        self.dt_inner = self.p_inner * dt
        self.dt = dt
        self._sample_sensors(0)
        self.observer = CurrentObserver(spec.observer, self.fix)
        self.position_filter = ComplementaryPositionFilter(spec.observer.position_gain, self.fix)

    def _own_path(self, reference: Path) -> Path:
        return FormationPath(reference, self.spec.mu)

    def _sample_sensors(self, k: int) -> None:
        s, cfg = self.model.state, self.spec.sensors
        if k % self.p_gnss == 0:
            self.fix = noisy((s.x, s.y), cfg.gnss.position_std_m, self.rng, self.noise)
            if self.faults is not None:  # an outage leaves no fix: the filters dead-reckon
                fix = self.faults.gnss(self.name, k * self.dt, self.fix)
                self.fix = np.full(2, np.nan) if fix is None else fix
        if k % self.p_dvl == 0:
            self.dvl = noisy((s.u, s.v), cfg.dvl.velocity_std_mps, self.rng, self.noise)
        if k % self.p_ahrs == 0:
            self.heading = float(noisy(s.psi, cfg.ahrs.angle_std_deg * DEG, self.rng, self.noise))

    def on_tick(self, k: int, t: float) -> None:
        self._sample_sensors(k)
        if k % self.p_ctrl == 0:
            self.observer.update(self.fix, self.heading, self.dvl, self.dt_ctrl)
            c, s_ = math.cos(self.heading), math.sin(self.heading)
            u, v = float(self.dvl[0]), float(self.dvl[1])
            ground = (
                c * u - s_ * v + self.observer.current[0],
                s_ * u + c * v + self.observer.current[1],
            )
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
            self.model.set_reference(*self.command)
            self._gamma_time = t + self.dt_ctrl
        if k % self.p_inner == 0:
            # the inner loops read the vehicle's own high-rate velocity and yaw rate
            self.model.inner_loop(self.dt_inner)

    def physics(self, dt: float, current: tuple[float, float]) -> None:
        self.model.step(dt, current)

    @property
    def position_xy(self) -> tuple[float, float]:
        return self.model.state.x, self.model.state.y

    def record(self, t: float, current: tuple[float, float]) -> tuple[float, ...]:
        s = self.model.state
        gamma = self.gamma_at(t)
        p_d = self.path.position(gamma)
        # the law's target point lies |delta| behind the virtual target along the heading
        delta = self.spec.gains.delta_m
        target = p_d + delta * np.array([math.cos(s.psi), math.sin(s.psi)])
        err = np.array([s.x, s.y]) - target
        vx, vy = s.ground_velocity(current)
        est = self.observer.current
        return self._row(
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

    def stop(self) -> None:
        """Dropped out: no more commands; the inner loops hold zero speed and turn rate."""
        self.model.set_reference(0.0, 0.0)
        self.model.inner_loop(self.dt_inner)


class QuadrotorAgent(VehicleAgent):
    """A quadrotor: eq. 10 with a PX4-like inner loop, GNSS + IMU navigation filter, eqs. 23-38."""

    kind = "quadrotor"

    def __init__(
        self,
        spec: QuadrotorSpec,
        reference: Path,
        profile: SpeedProfile,
        physics_hz: float,
        rng: np.random.Generator,
        noise: bool,
    ) -> None:
        self._init_common(spec, reference, profile, rng, noise)
        pos, psi = initial_pose(self.path.planar, spec.initial)
        state = QuadrotorState(position=np.array([pos[0], pos[1], self.path.altitude]), yaw=psi)
        self.model = Quadrotor(state, spec.params)
        self.model.disturbance = np.array(spec.disturbance_mps2, dtype=float)
        self.law = QuadrotorPathFollowing(
            self.path, profile, spec.gains, spec.observer, spec.initial.gamma
        )
        dt = 1.0 / physics_hz
        self.p_ctrl = _period(physics_hz, spec.rates.control_hz)
        self.p_gnss = _period(physics_hz, spec.sensors.gnss.rate_hz)
        self.dt_ctrl = self.p_ctrl * dt
        gnss = spec.sensors.gnss
        self.nav = NavigationFilter(
            noisy(state.position, gnss.position_std_m, rng, noise),
            np.zeros(3),
            spec.sensors.imu.accel_std_mps2,
            gnss.position_std_m,
            gnss.velocity_std_mps,
        )

    def _own_path(self, reference: Path) -> Path:
        planar = FormationPath(reference, (self.spec.mu[0], self.spec.mu[1], 0.0))
        return Elevated(planar, self.spec.altitude_m + self.spec.mu[2])

    def estimated_pose(self):
        """The pose the drone's navigation gives: filtered position, AHRS attitude (noisy)."""
        s, ahrs = self.model.state, self.spec.sensors.ahrs
        att = noisy((s.roll, s.pitch, s.yaw), ahrs.angle_std_deg * DEG, self.rng, self.noise)
        return tuple(float(v) for v in self.nav.position), tuple(float(a) for a in att)

    def on_tick(self, k: int, t: float) -> None:
        s, cfg = self.model.state, self.spec.sensors
        if k % self.p_ctrl == 0:
            accel = noisy(self.model.acceleration(), cfg.imu.accel_std_mps2, self.rng, self.noise)
            self.nav.predict(accel, self.dt_ctrl)
        if k % self.p_gnss == 0:
            fix = noisy(s.position, cfg.gnss.position_std_m, self.rng, self.noise)
            vel = noisy(s.velocity, cfg.gnss.velocity_std_mps, self.rng, self.noise)
            if self.faults is not None:
                fix = self.faults.gnss(self.name, t, fix)
                vel = None if fix is None else vel
            self.nav.correct(fix, vel)
        if k % self.p_ctrl == 0:
            cmd = self.law.step(
                self.nav.position, self.nav.velocity, self.dt_ctrl, self.v_coord, self.v_coord_dot
            )
            self.model.set_reference(cmd.accel_mps2, cmd.yaw_rad)
            self.command = (float(np.linalg.norm(cmd.accel_mps2)), cmd.yaw_rad)
            self._gamma_time = t + self.dt_ctrl

    def physics(self, dt: float, current: tuple[float, float]) -> None:
        self.model.step(dt)

    @property
    def position_xy(self) -> tuple[float, float]:
        return float(self.model.state.position[0]), float(self.model.state.position[1])

    def record(self, t: float, current: tuple[float, float]) -> tuple[float, ...]:
        s = self.model.state
        gamma = self.gamma_at(t)
        p_d = self.path.position(gamma)
        err = s.position - p_d
        est = self.law.disturbance_estimate
        return self._row(
            t,
            tuple(float(v) for v in s.position),
            s.yaw,
            float(np.linalg.norm(s.velocity)),
            gamma,
            p_d,
            err[:2],
            float(np.linalg.norm(err)),
            tuple(float(v) for v in est),
        )

    def stop(self) -> None:
        """Dropped out: the inner loop holds a hover where the drone is."""
        self.model.set_reference(-self.model.state.velocity, self.model.state.yaw)
