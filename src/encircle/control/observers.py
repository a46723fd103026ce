"""Observers: ASV position/current complementary filter (eq. 19), quadrotor disturbance observer
with smooth projection (eqs. 30-34), and the quadrotor's position/velocity navigation filter."""

from __future__ import annotations

import math

import numpy as np

from encircle.control.gains import CurrentObserverGains, DisturbanceObserverGains
from encircle.geometry.frames import body_to_world


class CurrentObserver:
    """Complementary filter of eq. 19, world frame.

    ``p_hat' = k1 (p - p_hat) + R(psi) v + vc_hat``, ``vc_hat' = k2 (p - p_hat)``, where ``p`` is
    the GNSS position and ``v`` the DVL velocity relative to the water (body frame).
    """

    def __init__(self, gains: CurrentObserverGains, position, current=(0.0, 0.0)) -> None:
        self.gains = gains
        self.position = np.array(position, dtype=float)
        self.current = np.array(current, dtype=float)
        self._ground = np.zeros(2)  # R(psi) v at the last update [m/s]
        self._pending_dt = 0.0

    def update(self, measured_position, psi: float, body_velocity, dt: float) -> None:
        """Advance by ``dt`` [s] to the time of these measurements and correct with them.

        The prediction over the step uses the velocity of the previous update, so after the call
        ``position`` is the estimate *at* the measurement time (what the law needs), not one step
        ahead of it. Explicit Euler of eq. 19, split into predict and correct.
        """
        self.position += self._pending_dt * (self._ground + self.current)
        u, v = float(body_velocity[0]), float(body_velocity[1])
        if math.isfinite(u) and math.isfinite(v) and math.isfinite(psi):
            self._ground = np.array(body_to_world(u, v, psi))
        self._pending_dt = dt
        innovation = np.asarray(measured_position, dtype=float) - self.position
        if not np.all(np.isfinite(innovation)):
            return  # a bad fix is skipped, never integrated
        self.position += dt * self.gains.k1 * innovation
        self.current += dt * self.gains.k2 * innovation


class ComplementaryPositionFilter:
    """Smoothed position for the path-following law: ``p_hat' = k (p - p_hat) + v_ground``.

    ``v_ground = R(psi) v + vc_hat`` comes from the DVL, the heading and the current estimate,
    all far less noisy than a GNSS fix, so a low position gain ``k`` keeps the fix noise out of
    the law. With eq. 19's ``k1 = 2`` the position estimate moves by ``k1 dt`` times the fix
    noise every step; on a 60 m section the stiff virtual target (eq. 22) turns that into
    metres per second of jitter in ``gamma'`` (docs/reference.md).
    """

    def __init__(self, gain: float, position) -> None:
        if not gain > 0:
            raise ValueError(f"the position filter gain must be > 0, got {gain}")
        self.gain = gain
        self.position = np.array(position, dtype=float)
        self._velocity = np.zeros(2)
        self._pending_dt = 0.0

    def update(self, measured_position, ground_velocity, dt: float) -> np.ndarray:
        """Advance by ``dt`` [s] to the fix's time, then correct; returns the estimate."""
        self.position += self._pending_dt * self._velocity
        v = np.asarray(ground_velocity, dtype=float)
        if np.all(np.isfinite(v)):
            self._velocity = v
        self._pending_dt = dt
        innovation = np.asarray(measured_position, dtype=float) - self.position
        if np.all(np.isfinite(innovation)):
            self.position += min(1.0, dt * self.gain) * innovation
        return self.position


def projection(z: np.ndarray, d_hat: np.ndarray, gains: DisturbanceObserverGains) -> np.ndarray:
    """Smooth projection operator ``Proj(z, d_hat)`` of eqs. 30-32 (Cai et al.).

    Equals ``z`` while ``|d_hat| <= d_max``; beyond, it removes a growing share of the outward
    component so that ``|d_hat|`` cannot leave ``d_max + beta`` (eq. 34).
    """
    d_max, beta, n = gains.d_max_mps2, gains.beta, gains.n
    excess = float(d_hat @ d_hat) - d_max**2
    if excess <= 0.0:
        return z
    eta1 = excess ** (n + 1)
    dz = float(d_hat @ z)
    eta2 = dz + math.sqrt(dz * dz + gains.varsigma**2)
    scale = eta1 * eta2 / (2.0 * (beta**2 + 2.0 * beta * d_max) ** (n + 1) * d_max**2)
    return z - scale * d_hat


class DisturbanceObserver:
    """``d_hat' = Proj(K_d z, d_hat)`` (eq. 30), bounded by ``d_max + beta`` (eq. 34).

    The paper writes ``K_d Proj(z, d_hat)``. With a non-isotropic K_d that product can point out
    of the ball and break eq. 34, so the gain is applied inside the projection; the two are equal
    for ``K_d = k I``. In discrete time an Euler step could still overshoot the ball, so the
    estimate is pulled back radially onto it, which is the discrete counterpart of eq. 34.
    """

    def __init__(self, gains: DisturbanceObserverGains, estimate=(0.0, 0.0, 0.0)) -> None:
        self.gains = gains
        self.kd = gains.kd.vector()
        self.bound = gains.d_max_mps2 + gains.beta
        self.estimate = np.array(estimate, dtype=float)

    def update(self, z, dt: float) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        if not np.all(np.isfinite(z)):
            return self.estimate
        rate = projection(self.kd * z, self.estimate, self.gains)
        estimate = self.estimate + dt * rate
        norm = float(np.linalg.norm(estimate))
        if not math.isfinite(norm):
            return self.estimate
        if norm > self.bound:
            estimate *= self.bound / norm
        self.estimate = estimate
        return self.estimate


class NavigationFilter:
    """Per-axis position/velocity Kalman filter: IMU acceleration in, GNSS position/velocity fixes.

    Stands in for the quadrotor's EKF (PX4): the law must see a smooth state, not raw fixes.
    """

    def __init__(
        self,
        position,
        velocity,
        accel_std: float,
        position_std: float,
        velocity_std: float,
    ) -> None:
        self.position = np.array(position, dtype=float)
        self.velocity = np.array(velocity, dtype=float)
        self.q = max(accel_std, 1e-3) ** 2
        self.r_p = max(position_std, 1e-3) ** 2
        self.r_v = max(velocity_std, 1e-3) ** 2
        dim = self.position.size
        # covariance [[Ppp, Ppv], [Ppv, Pvv]] per axis (independent axes, same model)
        self.p_pp = np.full(dim, self.r_p)
        self.p_pv = np.zeros(dim)
        self.p_vv = np.full(dim, self.r_v)

    def predict(self, accel, dt: float) -> None:
        accel = np.asarray(accel, dtype=float)
        if not np.all(np.isfinite(accel)):
            accel = np.zeros_like(self.velocity)
        self.position += self.velocity * dt + 0.5 * accel * dt * dt
        self.velocity += accel * dt
        q = self.q
        p_pp, p_pv, p_vv = self.p_pp, self.p_pv, self.p_vv
        self.p_pp = p_pp + 2 * dt * p_pv + dt * dt * p_vv + q * dt**4 / 4
        self.p_pv = p_pv + dt * p_vv + q * dt**3 / 2
        self.p_vv = p_vv + q * dt * dt

    def correct(self, position=None, velocity=None) -> None:
        if position is not None and np.all(np.isfinite(position)):
            s = self.p_pp + self.r_p
            k_p, k_v = self.p_pp / s, self.p_pv / s
            innov = np.asarray(position, dtype=float) - self.position
            self.position += k_p * innov
            self.velocity += k_v * innov
            p_pp, p_pv, p_vv = self.p_pp, self.p_pv, self.p_vv
            self.p_pp = (1 - k_p) * p_pp
            self.p_pv = (1 - k_p) * p_pv
            self.p_vv = p_vv - k_v * p_pv
        if velocity is not None and np.all(np.isfinite(velocity)):
            s = self.p_vv + self.r_v
            k_p, k_v = self.p_pv / s, self.p_vv / s
            innov = np.asarray(velocity, dtype=float) - self.velocity
            self.position += k_p * innov
            self.velocity += k_v * innov
            p_pp, p_pv, p_vv = self.p_pp, self.p_pv, self.p_vv
            self.p_pp = p_pp - k_p * p_pv
            self.p_pv = (1 - k_v) * p_pv
            self.p_vv = (1 - k_v) * p_vv
