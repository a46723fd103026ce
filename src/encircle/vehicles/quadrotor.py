"""Quadrotor: the double-integrator model of eq. 10 with a PX4-like thrust/attitude inner loop.

``p'' = -g e3 + R(theta) T e3 / m + d`` in ENU (eq. 10 written with z up; eq. 11 Z-Y-X).

The path-following law outputs a desired acceleration ``u_d`` (eq. 37) and the path gives a
desired yaw. The inner loop (like PX4's position-to-attitude mapping) turns them into a thrust
and an attitude: the thrust vector ``m (u_d + g e3)``, tilt-limited, gives the body z-axis and
the thrust magnitude; the yaw completes the rotation. Attitude and thrust then follow their
set-points with first-order lags (the closed attitude loop and the motors), so the attitude is
part of the state, as the camera needs it. ``d`` is the wind disturbance, an acceleration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydantic import Field

from encircle.geometry.frames import GRAVITY, body_z_axis, rot_zyx, world_to_body, wrap_angle
from encircle.schema import Settings


class QuadrotorParams(Settings):
    """A quadrotor airframe and its inner-loop response (named set: ``iris``)."""

    mass_kg: float = Field(gt=0, description="mass [kg]")
    thrust_max_n: float = Field(gt=0, description="total thrust limit, 4 x 10.34 N [N]")
    tilt_max_deg: float = Field(
        gt=0, lt=90, description="largest tilt the inner loop commands [deg] (PX4 default)"
    )
    attitude_time_constant_s: float = Field(
        gt=0, description="roll/pitch closed-loop time constant [s]"
    )
    yaw_time_constant_s: float = Field(gt=0, description="yaw closed-loop time constant [s]")
    yaw_rate_max_rps: float = Field(
        gt=0, description="largest yaw rate the inner loop commands [rad/s]"
    )
    thrust_time_constant_s: float = Field(gt=0, description="thrust (motor) time constant [s]")
    drag_linear_per_s: float = Field(
        ge=0, description="rotor (momentum) drag: acceleration per air-relative speed [1/s]"
    )
    drag_quadratic_per_m: float = Field(
        ge=0, description="body drag 0.5 rho / ballistic coefficient [1/m]"
    )


@dataclass
class QuadrotorState:
    """Position and velocity in the world (ENU), Z-Y-X attitude and the current total thrust."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [m]
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [m/s]
    roll: float = 0.0  # [rad]
    pitch: float = 0.0  # [rad]
    yaw: float = 0.0  # [rad]
    thrust: float = 0.0  # [N]

    def rotation(self) -> np.ndarray:
        return rot_zyx(self.roll, self.pitch, self.yaw)


def _iris() -> QuadrotorParams:
    from encircle.vehicles.params.iris import IRIS

    return IRIS


def attitude_setpoint(
    accel_des: np.ndarray, yaw_des: float, params: QuadrotorParams
) -> tuple[float, float, float, float]:
    """PX4-like mapping of a desired acceleration and yaw to ``(thrust, roll, pitch, yaw)``."""
    m = params.mass_kg
    f = m * (np.asarray(accel_des, dtype=float) + np.array([0.0, 0.0, GRAVITY]))
    if not np.all(np.isfinite(f)):
        f = np.array([0.0, 0.0, m * GRAVITY])
    f[2] = max(f[2], 0.1 * m * GRAVITY)  # never command thrust downwards
    horizontal = math.hypot(f[0], f[1])
    max_horizontal = f[2] * math.tan(math.radians(params.tilt_max_deg))
    if horizontal > max_horizontal:  # keep the altitude, give up horizontal authority
        f[0] *= max_horizontal / horizontal
        f[1] *= max_horizontal / horizontal
    thrust = min(float(np.linalg.norm(f)), params.thrust_max_n)
    # Z-Y-X: R = Rz(yaw) Ry(pitch) Rx(roll), so Rz(-yaw) b3 = [cos r sin p, -sin r, cos r cos p];
    # solving for roll and pitch keeps the commanded yaw exact under any tilt.
    b3 = f / np.linalg.norm(f)
    vx, vy = world_to_body(b3[0], b3[1], yaw_des)
    vz = b3[2]
    roll = math.asin(max(-1.0, min(1.0, -vy)))
    pitch = math.atan2(vx, vz)
    return thrust, roll, pitch, wrap_angle(yaw_des)


class Quadrotor:
    """Rigid-body quadrotor of eq. 10 with lagged thrust and attitude following the set-points."""

    kind = "quadrotor"
    model_name = "dynamic"

    def __init__(self, state: QuadrotorState, params: QuadrotorParams | None = None) -> None:
        self.state = state
        self.params = params if params is not None else _iris()
        if state.thrust == 0.0:  # start in hover
            state.thrust = self.params.mass_kg * GRAVITY
        self._setpoint = (state.thrust, state.roll, state.pitch, state.yaw)
        self.disturbance = np.zeros(3)  # [m/s^2], the d of eq. 10

    def set_reference(self, accel_des: np.ndarray, yaw_des: float) -> None:
        self._setpoint = attitude_setpoint(accel_des, yaw_des, self.params)

    def inner_loop(self, dt: float) -> None:
        """Nothing discrete: the attitude and thrust loops act continuously in :meth:`step`."""

    def acceleration(self) -> np.ndarray:
        """``g e3 + (T / m) R e3 + d`` (eq. 10), in floats."""
        s = self.state
        ax, ay, az = body_z_axis(s.roll, s.pitch, s.yaw)
        k = s.thrust / self.params.mass_kg
        d = self.disturbance
        return np.array([ax * k + d[0], ay * k + d[1], -GRAVITY + az * k + d[2]])

    def step(self, dt: float, current=None) -> None:
        p, s = self.params, self.state
        t_sp, roll_sp, pitch_sp, yaw_sp = self._setpoint
        # first-order lags, discretised exactly (stable at any step)
        a_att = 1.0 - math.exp(-dt / p.attitude_time_constant_s)
        a_yaw = 1.0 - math.exp(-dt / p.yaw_time_constant_s)
        a_thr = 1.0 - math.exp(-dt / p.thrust_time_constant_s)
        s.thrust += a_thr * (t_sp - s.thrust)
        s.roll += a_att * (roll_sp - s.roll)
        s.pitch += a_att * (pitch_sp - s.pitch)
        yaw_step = a_yaw * wrap_angle(yaw_sp - s.yaw)
        max_step = p.yaw_rate_max_rps * dt
        s.yaw = wrap_angle(s.yaw + max(-max_step, min(max_step, yaw_step)))
        # semi-implicit Euler for the translational double integrator
        s.velocity = s.velocity + self.acceleration() * dt
        s.position = s.position + s.velocity * dt
