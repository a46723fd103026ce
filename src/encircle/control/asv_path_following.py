"""Path-following law for an underactuated ASV (paper eqs. 13-22).

Symbols (all body frame unless said): ``e_p = R(psi)^T (p - p_d(gamma))`` (eq. 13), offset
``eps = [delta, 0]`` along body x (docs/reference.md errata: the paper prints ``[0, delta]``,
but its own ``Delta = [[1, 0], [0, -delta]]`` needs the offset on the x axis), ``e = e_p - eps``;

    u_d = Delta^-1 ( -K_p sigma(e) - [0, v] - vc_hat_B + R^T p_d' v_d )          (eq. 21)
    gamma'' = -k_gamma (gamma' - v_d) + v_d' + e^T R^T p_d'                      (eq. 22)

with the norm-based saturation ``sigma(e) = tanh(|e|) e / |e|`` (0 at e = 0) and
``v_d = v_L(gamma) + v_coord`` (eq. 12). ``u_d = [u, r]`` (surge speed [m/s], yaw rate [rad/s]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from encircle.control.gains import ASVPathFollowingGains
from encircle.control.virtual_target import advance
from encircle.geometry.formation import SpeedProfile
from encircle.geometry.frames import rot2
from encircle.geometry.paths import Path


def sigma(e: np.ndarray) -> np.ndarray:
    """Norm-based saturation ``tanh(|e|) e / |e|`` (eq. 21), guarded at ``e = 0``."""
    norm = float(np.linalg.norm(e))
    if norm < 1e-12:
        return np.asarray(e, dtype=float) * 1.0  # tanh(x)/x -> 1
    return e * (math.tanh(norm) / norm)


@dataclass
class ASVCommand:
    surge_mps: float
    yaw_rate_rps: float


class ASVPathFollowing:
    """Outer-loop law of Proposition 1 with its virtual target ``gamma``.

    ``path`` is this vehicle's own path (its formation path), ``speed_profile`` the common
    ``v_L`` of the reference curve (eq. 70). Call :meth:`step` at the control rate.
    """

    def __init__(
        self,
        path: Path,
        speed_profile: SpeedProfile,
        gains: ASVPathFollowingGains | None = None,
        gamma0: float = 0.0,
    ) -> None:
        self.path = path
        self.speed_profile = speed_profile
        self.gains = gains or ASVPathFollowingGains()
        self.kp = self.gains.kp.matrix()
        self.gamma = float(gamma0)
        self.gamma_dot = float(speed_profile(self.gamma)[0])
        self.error = np.zeros(2)  # e = e_p - eps, body frame [m]
        self.e_gamma = 0.0  # gamma' - v_d [1/s]
        self.v_d = self.gamma_dot

    def set_path(self, path: Path, speed_profile: SpeedProfile | None = None) -> None:
        """Swap to a new path with the same gamma scale (a re-planned path keeps gamma)."""
        self.path = path
        if speed_profile is not None:
            self.speed_profile = speed_profile

    def step(
        self,
        position,
        psi: float,
        body_velocity,
        current_estimate,
        dt: float,
        v_coord: float = 0.0,
        v_coord_dot: float = 0.0,
    ) -> ASVCommand:
        """Compute ``u_d`` and advance ``gamma`` by ``dt`` [s].

        ``position`` and ``current_estimate`` are in the world frame (from the observer of
        eq. 19), ``body_velocity = [u, v]`` relative to the water (DVL), ``psi`` the heading.
        """
        g = self.gains
        p_d, d1 = self.path.derivatives(self.gamma, 1)
        p_d, d1 = p_d[:2], d1[:2]
        rot_t = rot2(psi, inverse=True)  # world -> body, R(psi)^T
        e_p = rot_t @ (np.asarray(position, dtype=float) - p_d)
        e = e_p - np.array([g.delta_m, 0.0])
        v_l, dv_l = self.speed_profile(self.gamma)
        v_d = float(v_l) + v_coord
        tangent_b = rot_t @ d1
        vc_b = rot_t @ np.asarray(current_estimate, dtype=float)
        rhs = -self.kp @ sigma(e) - np.array([0.0, float(body_velocity[1])]) - vc_b
        rhs += tangent_b * v_d
        command = ASVCommand(surge_mps=float(rhs[0]), yaw_rate_rps=float(rhs[1] / -g.delta_m))
        v_d_dot = float(dv_l) * self.gamma_dot + v_coord_dot
        self.e_gamma = self.gamma_dot - v_d
        gamma_ddot = -g.k_gamma * self.e_gamma + v_d_dot + float(e @ tangent_b)
        stiffness = float(d1 @ d1)
        ground_b = np.array([float(body_velocity[0]), float(body_velocity[1])]) + vc_b
        vehicle_rate = float(ground_b @ tangent_b) / max(stiffness, 1e-12)
        self.gamma, self.gamma_dot = advance(
            self.gamma, self.gamma_dot, gamma_ddot, stiffness, g.k_gamma, dt, vehicle_rate
        )
        self.error, self.v_d = e, v_d
        return command
