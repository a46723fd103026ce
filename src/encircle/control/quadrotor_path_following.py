"""Path-following law for a quadrotor with a disturbance observer (paper eqs. 23-38).

World frame (ENU). ``e_p = p - p_d(gamma)`` (23), ``e_v = p' - p_d' v_d`` (24),
``z = e_v + K_1 e_p`` (25), ``h = p_d'' v_d + p_d' dv_L/dgamma`` (28), and

    u_d = -d_hat + h v_d + p_d' v_coord' - K_v e_v - K_p e_p                      (eq. 37)
    gamma'' = -k_gamma e_gamma + v_d' + e_p^T p_d' + z^T (h + K_1 p_d')           (eq. 38)
    d_hat' = Proj(K_d z, d_hat)                                                   (eq. 30)

``u_d`` is a desired acceleration for the inner loop; the desired yaw is the path's tangent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from encircle.control.gains import DisturbanceObserverGains, QuadrotorPathFollowingGains
from encircle.control.observers import DisturbanceObserver
from encircle.control.virtual_target import advance
from encircle.geometry.formation import SpeedProfile
from encircle.geometry.paths import Path


@dataclass
class QuadrotorCommand:
    accel_mps2: np.ndarray
    yaw_rad: float


class QuadrotorPathFollowing:
    """Outer-loop law of Proposition 2, its virtual target and its disturbance observer."""

    def __init__(
        self,
        path: Path,
        speed_profile: SpeedProfile,
        gains: QuadrotorPathFollowingGains | None = None,
        observer_gains: DisturbanceObserverGains | None = None,
        gamma0: float = 0.0,
    ) -> None:
        if path.dim != 3:
            raise ValueError("the quadrotor law needs a 3-D path (e.g. Elevated or 3-D formation)")
        self.path = path
        self.speed_profile = speed_profile
        self.gains = gains or QuadrotorPathFollowingGains()
        self.kp = self.gains.kp.vector()
        self.kv = self.gains.kv.vector()
        self.k1 = self.gains.k1.vector()
        self.observer = DisturbanceObserver(observer_gains or DisturbanceObserverGains())
        self.gamma = float(gamma0)
        self.gamma_dot = float(speed_profile(self.gamma)[0])
        self.e_p = np.zeros(3)
        self.e_v = np.zeros(3)
        self.e_gamma = 0.0
        self.v_d = self.gamma_dot
        self._yaw = 0.0

    def set_path(self, path: Path, speed_profile: SpeedProfile | None = None) -> None:
        self.path = path
        if speed_profile is not None:
            self.speed_profile = speed_profile

    def _desired_yaw(self, p_d: np.ndarray, d1: np.ndarray) -> float:
        """The path's tangent (the paper), or the direction to the path point
        ``yaw_lookahead_m`` ahead, so that a fixed camera looks into the turn."""
        speed = math.hypot(d1[0], d1[1])
        if speed <= 1e-9:
            return self._yaw
        lookahead = self.gains.yaw_lookahead_m
        if lookahead > 0:
            ahead = self.path.position(self.gamma + lookahead / speed)
            dx, dy = float(ahead[0] - p_d[0]), float(ahead[1] - p_d[1])
            if math.hypot(dx, dy) > 0.25 * lookahead:
                return math.atan2(dy, dx)
        return math.atan2(d1[1], d1[0])

    @property
    def disturbance_estimate(self) -> np.ndarray:
        return self.observer.estimate

    def step(
        self,
        position,
        velocity,
        dt: float,
        v_coord: float = 0.0,
        v_coord_dot: float = 0.0,
    ) -> QuadrotorCommand:
        """Compute ``u_d`` and the desired yaw, and advance gamma and d_hat by ``dt`` [s]."""
        g = self.gains
        p_d, d1, d2 = self.path.derivatives(self.gamma, 2)
        v_l, dv_l = self.speed_profile(self.gamma)
        v_l, dv_l = float(v_l), float(dv_l)
        v_d = v_l + v_coord
        e_p = np.asarray(position, dtype=float) - p_d
        e_v = np.asarray(velocity, dtype=float) - d1 * v_d
        z = e_v + self.k1 * e_p
        h = d2 * v_d + d1 * dv_l
        d_hat = self.observer.estimate
        accel = -d_hat + h * v_d + d1 * v_coord_dot - self.kv * e_v - self.kp * e_p
        v_d_dot = dv_l * self.gamma_dot + v_coord_dot
        self.e_gamma = self.gamma_dot - v_d
        gamma_ddot = (
            -g.k_gamma * self.e_gamma + v_d_dot + float(e_p @ d1) + float(z @ (h + self.k1 * d1))
        )
        k1d1 = self.k1 * d1
        stiffness = float(d1 @ d1 + k1d1 @ k1d1)
        vehicle_rate = float(np.asarray(velocity, dtype=float) @ d1) / max(float(d1 @ d1), 1e-12)
        self.gamma, self.gamma_dot = advance(
            self.gamma, self.gamma_dot, gamma_ddot, stiffness, g.k_gamma, dt, vehicle_rate
        )
        self.observer.update(z, dt)
        self._yaw = self._desired_yaw(p_d, d1)
        self.e_p, self.e_v, self.v_d = e_p, e_v, v_d
        return QuadrotorCommand(accel_mps2=accel, yaw_rad=self._yaw)
