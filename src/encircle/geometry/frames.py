"""The one place that defines frames and converts between them.

World frame {U}: ENU (x east, y north, z up), metres, radians, REP-103. Heading ``psi`` is
measured from east, counter-clockwise positive. Body frame {B}: x forward, y left, z up.
Quadrotor attitude is Z-Y-X (yaw, pitch, roll), ``R = Rz(psi) Ry(theta) Rx(phi)`` (eq. 11).

The paper writes the quadrotor model with z pointing down (``p'' = g e3 - R T e3 / m + d``,
eq. 10); in ENU the same physics reads ``p'' = -g e3 + R T e3 / m + d``.
"""

from __future__ import annotations

import math

import numpy as np

GRAVITY = 9.81  # [m/s^2]


def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def rot2(psi: float, inverse: bool = False) -> np.ndarray:
    """``{}^U_B R(psi)``: body (x forward, y left) to world, 2-D (eq. 8); with ``inverse``,
    its transpose (world to body). :func:`body_to_world` and :func:`world_to_body` are the same
    rotation on one vector in plain floats (the per-step form)."""
    c, s = math.cos(psi), math.sin(psi)
    if inverse:
        return np.array([[c, s], [-s, c]])
    return np.array([[c, -s], [s, c]])


def body_to_world(x: float, y: float, psi: float) -> tuple[float, float]:
    """``R(psi) [x, y]``: a body-frame vector (x forward, y left) in the world frame."""
    c, s = math.cos(psi), math.sin(psi)
    return c * x - s * y, s * x + c * y


def world_to_body(x: float, y: float, psi: float) -> tuple[float, float]:
    """``R(psi)^T [x, y]``: a world-frame vector in the body frame of heading ``psi``."""
    c, s = math.cos(psi), math.sin(psi)
    return c * x + s * y, -s * x + c * y


def unit(angle: float) -> np.ndarray:
    """The horizontal unit vector of heading ``angle`` [rad] (0 = east, CCW)."""
    return np.array([math.cos(angle), math.sin(angle)])


def rot_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """``{}^U_B R = Rz(psi) Ry(theta) Rx(phi)`` (eq. 11)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    )


def body_z_axis(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    """``R e3``, the third column of :func:`rot_zyx` (the thrust axis), in floats: the same
    products, bit for bit, without building the matrix (the quadrotor's per-step call)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf


def euler_zyx(rotation: np.ndarray) -> tuple[float, float, float]:
    """``(phi, theta, psi)`` of a rotation matrix, Z-Y-X convention (inverse of :func:`rot_zyx`)."""
    theta = -math.asin(max(-1.0, min(1.0, float(rotation[2, 0]))))
    phi = math.atan2(float(rotation[2, 1]), float(rotation[2, 2]))
    psi = math.atan2(float(rotation[1, 0]), float(rotation[0, 0]))
    return phi, theta, psi
