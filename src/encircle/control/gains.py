"""Gains of the control laws and observers as typed models with units (defaults: Table A1)."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from encircle.schema import Settings


class Diag2(Settings):
    """A diagonal 2 x 2 gain, one field per body axis."""

    x: float = Field(ge=0)
    y: float = Field(ge=0)

    def matrix(self) -> np.ndarray:
        return np.diag([self.x, self.y])


class Diag3(Settings):
    """A diagonal 3 x 3 gain, one field per world axis."""

    x: float = Field(ge=0)
    y: float = Field(ge=0)
    z: float = Field(ge=0)

    def vector(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])


class CurrentObserverGains(Settings):
    """Complementary filter for position and ocean current (eq. 19)."""

    k1: float = Field(2.0, gt=0, description="position innovation gain [1/s]")
    k2: float = Field(0.2, gt=0, description="current innovation gain [1/s^2]")
    position_gain: float = Field(
        0.3,
        gt=0,
        description="gain of the complementary filter that smooths the position fed to the law"
        " [1/s] (not in the paper; see ComplementaryPositionFilter)",
    )


class ASVPathFollowingGains(Settings):
    """ASV path-following law (eqs. 21-22)."""

    kp: Diag2 = Field(Diag2(x=0.5, y=0.5), description="position error gain K_p [1/s]")
    delta_m: float = Field(
        -1.0,
        lt=0,
        description="offset delta along body x [m] (epsilon = [delta, 0], docs/reference.md "
        "errata); the vehicle settles |delta| behind its virtual target",
    )
    k_gamma: float = Field(0.5, gt=0, description="virtual-target speed error gain [1/s]")


class QuadrotorPathFollowingGains(Settings):
    """Quadrotor path-following law (eqs. 25, 37-38).

    ``K_p = I + K_1 K_2`` and ``K_v = K_1 + K_2`` (App. B, eq. A20). Table A1 gives K_p and K_v;
    ``K_1`` (eq. 25, which also drives the observer and eq. 38) follows from them: per axis the
    roots of ``k^2 - K_v k + (K_p - 1) = 0``. For x and y (5.5, 4.5) they are 1.5 and 3.0; we
    take 1.5. For z (5.5, 4.0) there is no real root (Table A1 is not consistent with A20), so
    ``K_1 = K_v / 2 = 2.0``, the value closest to it.
    """

    kp: Diag3 = Field(Diag3(x=5.5, y=5.5, z=5.5), description="position gain K_p [1/s^2]")
    kv: Diag3 = Field(
        Diag3(x=4.5, y=4.5, z=4.0), description="velocity gain K_v [1/s] (Table A1: K_d)"
    )
    k1: Diag3 = Field(
        Diag3(x=1.5, y=1.5, z=2.0), description="K_1 of the auxiliary error z (eq. 25) [1/s]"
    )
    k_gamma: float = Field(0.5, gt=0, description="virtual-target speed error gain [1/s]")
    yaw_lookahead_m: float = Field(
        8.0,
        ge=0,
        le=100,
        description="yaw towards the path point this far ahead, so that the fixed camera looks "
        "into a tight turn (beyond the paper: round a tip the tangent looks out to sea); 0: "
        "along the tangent, as the paper [m]",
    )


class DisturbanceObserverGains(Settings):
    """Disturbance observer with smooth projection (eqs. 30-34)."""

    kd: Diag3 = Field(Diag3(x=0.5, y=0.5, z=0.2), description="observer gain K_d [1/s]")
    d_max_mps2: float = Field(
        3.0, gt=0, description="assumed bound on the disturbance |d| <= d_max [m/s^2]"
    )
    beta: float = Field(10.0, gt=0, description="projection margin beta [m/s^2] (Table A1)")
    varsigma: float = Field(10.0, gt=0, description="projection smoothing varsigma (Table A1)")
    n: int = Field(1, ge=0, description="exponent n of the projection (eq. 31)")
