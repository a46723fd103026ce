"""Navigation sensors with white Gaussian noise at configurable rates (defaults: facts.md).

Each sensor only adds noise to the true value it is given; *when* it samples is decided by the
simulator from ``rate_hz``. Noise comes from the ``numpy.random.Generator`` the caller passes, so a
seeded simulation is deterministic.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field


class GNSSConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    rate_hz: float = Field(10.0, gt=0, description="sample rate [Hz]")
    position_std_m: float = Field(
        math.sqrt(0.03), ge=0, description="horizontal and vertical std [m] (lab: 0.03 m^2)"
    )
    velocity_std_mps: float = Field(0.05, ge=0, description="velocity std [m/s]")


class DVLConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    rate_hz: float = Field(5.0, gt=0, description="sample rate [Hz] (lab: 5 Hz)")
    velocity_std_mps: float = Field(
        0.02, ge=0, description="std of the body velocity relative to the water [m/s]"
    )


class AHRSConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    rate_hz: float = Field(5.0, gt=0, description="sample rate [Hz] (lab ASV: 5 Hz)")
    angle_std_deg: float = Field(0.3, ge=0, description="roll, pitch and yaw std [deg]")
    rate_std_dps: float = Field(0.2, ge=0, description="angular rate std [deg/s]")


class IMUConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    accel_std_mps2: float = Field(0.05, ge=0, description="accelerometer std [m/s^2]")


def noisy(value, std: float, rng: np.random.Generator, enabled: bool = True) -> np.ndarray:
    """``value`` plus white Gaussian noise of standard deviation ``std`` (per component)."""
    value = np.asarray(value, dtype=float)
    if not enabled or std == 0.0:
        return value.copy()
    return value + rng.normal(0.0, std, size=value.shape)
