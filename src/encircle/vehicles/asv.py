"""ASV models: the kinematic model of the paper (eqs. 8-9) and a Medusa-class 3-DOF dynamic model.

Both take surge-speed and yaw-rate references ``u_d = [u, r]`` (what the path-following law of
eq. 21 outputs) and move in a constant, irrotational ocean current ``v_c`` (world frame).

* Kinematic: the references are tracked exactly, within the vehicle's limits (eq. 8-9, ``v = 0``).
* Dynamic (Medusa, lab simulator parameters in ``docs/reference.md``): surge, sway and yaw
  with added mass, linear and quadratic damping and Coriolis terms, relative to the water;
  two fixed thrusters with a transport delay, a first-order lag and saturation; surge-speed and
  yaw-rate PI inner loops that turn the references into thrust.

Velocities ``u, v, r`` are relative to the water, in the body frame (x forward, y left).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from pydantic import Field

from encircle.geometry.frames import body_to_world
from encircle.schema import Settings

DEG = math.pi / 180.0


class ASVLimits(Settings):
    """Reference limits applied by the inner loop (both models)."""

    surge_max_mps: float = Field(0.7, gt=0, description="surge-speed reference cap [m/s] (lab)")
    surge_min_mps: float = Field(
        -0.3, le=0, description="most negative surge-speed reference [m/s]"
    )
    yaw_rate_max_rps: float = Field(
        1.03, gt=0, description="yaw-rate reference cap [rad/s] (Medusa top yaw rate)"
    )
    turning_radius_m: float | None = Field(
        None,
        gt=0,
        description="the tightest bend the vessel's path may have [m]; null: its top surge "
        "over its top yaw rate, surge_max_mps / yaw_rate_max_rps (Medusa: 0.68 m, so the "
        "formation's min_radius_m binds)",
    )

    keep_out_m: float = Field(
        3.0,
        ge=0,
        le=1000,
        description="nearest the vessel may come to a charted obstacle (world.obstacles) [m]",
    )

    def turning_radius(self) -> float:
        """The turning limit [m]: as set, or the top surge over the top yaw rate."""
        if self.turning_radius_m is not None:
            return self.turning_radius_m
        return self.surge_max_mps / self.yaw_rate_max_rps


class MedusaParams(Settings):
    """A Medusa-class ASV's 3-DOF model, thrusters and inner loops (named set: ``medusa``)."""

    mass_kg: float = Field(gt=0, description="rigid-body mass [kg]")
    inertia_z_kgm2: float = Field(gt=0, description="yaw inertia Iz [kg m^2]")
    added_mass_surge_kg: float = Field(ge=0, description="X_udot, added to M [kg]")
    added_mass_sway_kg: float = Field(ge=0, description="Y_vdot, added to M [kg]")
    added_inertia_yaw_kgm2: float = Field(ge=0, description="N_rdot, added [kg m^2]")
    damping_surge_lin: float = Field(le=0, description="Xu [N s/m]")
    damping_sway_lin: float = Field(le=0, description="Yv [N s/m]")
    damping_yaw_lin: float = Field(le=0, description="Nr [N m s/rad]")
    damping_surge_quad: float = Field(le=0, description="Xuu [N s^2/m^2]")
    damping_sway_quad: float = Field(le=0, description="Yvv [N s^2/m^2]")
    damping_yaw_quad: float = Field(le=0, description="Nrr [N m s^2/rad^2]")
    thruster_lateral_m: float = Field(gt=0, description="lateral arm of each thruster |y| [m]")
    thruster_max_n: float = Field(gt=0, description="thrust limit of each thruster [N]")
    thruster_pole_rps: float = Field(
        gt=0, description="first-order thruster pole [rad/s] (tau = 1/pole)"
    )
    thruster_delay_s: float = Field(ge=0, description="thruster transport delay [s]")
    surge_kp: float = Field(ge=0, description="surge PI proportional gain [N/(m/s)]")
    surge_ki: float = Field(ge=0, description="surge PI integral gain [N/m]")
    yaw_rate_kp: float = Field(
        ge=0, description="yaw-rate PI proportional gain [N m/(deg/s)] (lab units)"
    )
    yaw_rate_ki: float = Field(ge=0, description="yaw-rate PI integral gain [N m/deg]")
    damping_feedforward: bool = Field(
        description="add the model's surge damping at the reference to the surge PI output (a "
        "feed-forward the lab PI lacks: without it the surge loop settles 20 % short after 20 s)."
        " Not applied to yaw: there the sway coupling (m_u - m_v) u v makes the damping model "
        "overestimate the torque and the rate overshoots by 50 %",
    )


@dataclass
class ASVState:
    """Pose in the world frame and velocities relative to the water in the body frame."""

    x: float = 0.0  # [m] east
    y: float = 0.0  # [m] north
    psi: float = 0.0  # [rad] heading from east, CCW
    u: float = 0.0  # [m/s] surge (relative to water)
    v: float = 0.0  # [m/s] sway (relative to water)
    r: float = 0.0  # [rad/s] yaw rate

    def ground_velocity(self, current: tuple[float, float]) -> tuple[float, float]:
        vx, vy = body_to_world(self.u, self.v, self.psi)
        return vx + current[0], vy + current[1]


def _medusa() -> MedusaParams:
    from encircle.vehicles.params.medusa import MEDUSA

    return MEDUSA


def _clip(value: float, lo: float, hi: float) -> float:
    return lo if value < lo else hi if value > hi else value


class ASVKinematic:
    """Kinematic ASV (eqs. 8-9): ``p' = R(psi) [u, 0] + v_c``, ``psi' = r``; u, r track the refs."""

    kind = "asv"
    model_name = "kinematic"

    def __init__(self, state: ASVState, limits: ASVLimits | None = None) -> None:
        self.state = state
        self.limits = limits or ASVLimits()
        self._u_ref = 0.0
        self._r_ref = 0.0

    def set_reference(self, surge_mps: float, yaw_rate_rps: float) -> None:
        lim = self.limits
        self._u_ref = _clip(surge_mps, lim.surge_min_mps, lim.surge_max_mps)
        self._r_ref = _clip(yaw_rate_rps, -lim.yaw_rate_max_rps, lim.yaw_rate_max_rps)

    def inner_loop(self, dt: float) -> None:
        """Nothing to do: the kinematic model tracks its references exactly."""

    def step(self, dt: float, current: tuple[float, float]) -> None:
        s = self.state
        s.u, s.v, s.r = self._u_ref, 0.0, self._r_ref
        # exact integration of a constant-speed, constant-turn-rate arc over dt
        psi0 = s.psi
        s.psi = psi0 + s.r * dt
        if abs(s.r) > 1e-9:
            s.x += s.u / s.r * (math.sin(s.psi) - math.sin(psi0)) + current[0] * dt
            s.y += -s.u / s.r * (math.cos(s.psi) - math.cos(psi0)) + current[1] * dt
        else:
            s.x += s.u * math.cos(psi0) * dt + current[0] * dt
            s.y += s.u * math.sin(psi0) * dt + current[1] * dt


class _Thruster:
    """Transport delay, first-order lag and saturation of one thruster's force [N]."""

    def __init__(self, delay_steps: int, pole_rps: float, max_force_n: float) -> None:
        self.queue: deque[float] = deque([0.0] * delay_steps, maxlen=max(delay_steps, 1))
        self.delay_steps = delay_steps
        self.pole = pole_rps
        self.max_force = max_force_n
        self.command = 0.0
        self.force = 0.0

    def step(self, dt: float) -> float:
        cmd = _clip(self.command, -self.max_force, self.max_force)
        if self.delay_steps:
            delayed = self.queue[0]
            self.queue.append(cmd)
        else:
            delayed = cmd
        self.force += (1.0 - math.exp(-self.pole * dt)) * (delayed - self.force)
        return self.force


class MedusaDynamic:
    """Medusa-class 3-DOF (surge, sway, yaw) dynamics with thrusters and PI inner loops.

    ``M nu_r' + C(nu_r) nu_r + D(nu_r) nu_r = tau`` with ``M = diag(m - X_udot, m - Y_vdot,
    Iz - N_rdot)`` (the added masses are given as positive amounts added to M), and the world
    kinematics of eq. 8 with the current. Integrated with RK4 at the physics step.
    """

    kind = "asv"
    model_name = "dynamic"

    def __init__(
        self,
        state: ASVState,
        params: MedusaParams | None = None,
        limits: ASVLimits | None = None,
        physics_dt: float = 0.01,
    ) -> None:
        self.state = state
        self.params = p = params if params is not None else _medusa()
        self.limits = limits or ASVLimits()
        self.m_u = p.mass_kg + p.added_mass_surge_kg
        self.m_v = p.mass_kg + p.added_mass_sway_kg
        self.m_r = p.inertia_z_kgm2 + p.added_inertia_yaw_kgm2
        delay_steps = round(p.thruster_delay_s / physics_dt)
        self.thrusters = [
            _Thruster(delay_steps, p.thruster_pole_rps, p.thruster_max_n) for _ in range(2)
        ]  # [port (y > 0), starboard (y < 0)]
        self._u_ref = 0.0
        self._r_ref = 0.0
        self._surge_integral = 0.0  # [N]
        self._yaw_integral = 0.0  # [N m]
        self.tau_surge = 0.0
        self.tau_yaw = 0.0

    def set_reference(self, surge_mps: float, yaw_rate_rps: float) -> None:
        lim = self.limits
        self._u_ref = _clip(surge_mps, lim.surge_min_mps, lim.surge_max_mps)
        self._r_ref = _clip(yaw_rate_rps, -lim.yaw_rate_max_rps, lim.yaw_rate_max_rps)

    def inner_loop(self, dt: float) -> None:
        """Surge-speed and yaw-rate PI loops (run at the inner-loop rate) and thrust allocation."""
        p, s = self.params, self.state
        arm = p.thruster_lateral_m
        max_surge = 2.0 * p.thruster_max_n
        max_yaw = 2.0 * p.thruster_max_n * arm
        e_u = self._u_ref - s.u
        e_r_deg = (self._r_ref - s.r) / DEG  # the lab tunes the yaw-rate loop in deg/s
        ff_u = ff_r = 0.0
        if p.damping_feedforward:
            ur = self._u_ref
            ff_u = -(p.damping_surge_lin * ur + p.damping_surge_quad * abs(ur) * ur)
        tau_u = ff_u + p.surge_kp * e_u + self._surge_integral
        tau_r = ff_r + p.yaw_rate_kp * e_r_deg + self._yaw_integral
        # integrate only while unsaturated (conditional anti-windup)
        if abs(tau_u) < max_surge or tau_u * e_u < 0:
            self._surge_integral += p.surge_ki * e_u * dt
        if abs(tau_r) < max_yaw or tau_r * e_r_deg < 0:
            self._yaw_integral += p.yaw_rate_ki * e_r_deg * dt
        self._surge_integral = _clip(self._surge_integral, -max_surge, max_surge)
        self._yaw_integral = _clip(self._yaw_integral, -max_yaw, max_yaw)
        # allocation with priority to yaw: the differential part first, the common part in
        # what is left of each thruster's range
        diff = _clip(tau_r / (2.0 * arm), -p.thruster_max_n, p.thruster_max_n)
        room = p.thruster_max_n - abs(diff)
        common = _clip(0.5 * tau_u, -room, room)
        self.thrusters[0].command = common - diff  # port
        self.thrusters[1].command = common + diff  # starboard
        self.tau_surge, self.tau_yaw = tau_u, tau_r

    def _derivatives(self, psi, u, v, r, force_surge, torque_yaw, cx, cy):
        p = self.params
        du = (
            self.m_v * v * r + p.damping_surge_lin * u + p.damping_surge_quad * abs(u) * u
        ) / self.m_u + force_surge / self.m_u
        dv = (
            -self.m_u * u * r + p.damping_sway_lin * v + p.damping_sway_quad * abs(v) * v
        ) / self.m_v
        dr = (
            (self.m_u - self.m_v) * u * v
            + p.damping_yaw_lin * r
            + p.damping_yaw_quad * abs(r) * r
            + torque_yaw
        ) / self.m_r
        vx, vy = body_to_world(u, v, psi)
        return vx + cx, vy + cy, r, du, dv, dr

    def step(self, dt: float, current: tuple[float, float]) -> None:
        port = self.thrusters[0].step(dt)
        stbd = self.thrusters[1].step(dt)
        force = port + stbd
        torque = self.params.thruster_lateral_m * (stbd - port)
        s = self.state
        x0 = (s.x, s.y, s.psi, s.u, s.v, s.r)
        cx, cy = current

        def f(st):
            return self._derivatives(st[2], st[3], st[4], st[5], force, torque, cx, cy)

        k1 = f(x0)
        k2 = f([a + 0.5 * dt * b for a, b in zip(x0, k1, strict=True)])
        k3 = f([a + 0.5 * dt * b for a, b in zip(x0, k2, strict=True)])
        k4 = f([a + dt * b for a, b in zip(x0, k3, strict=True)])
        new = [
            a + dt / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(x0, k1, k2, k3, k4, strict=True)
        ]
        s.x, s.y, s.psi, s.u, s.v, s.r = new
