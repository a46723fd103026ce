"""Navigation sensors with white Gaussian noise at configurable rates (defaults: docs/reference.md).

Each sensor only adds noise to the true value it is given; *when* it samples is decided by the
simulator from ``rate_hz``. Noise comes from the ``numpy.random.Generator`` the caller passes, so a
seeded simulation is deterministic.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from encircle.schema import Settings


class GNSSConfig(Settings):
    rate_hz: float = Field(10.0, gt=0, description="sample rate [Hz]")
    position_std_m: float = Field(
        math.sqrt(0.03), ge=0, description="horizontal and vertical std [m] (lab: 0.03 m^2)"
    )
    velocity_std_mps: float = Field(0.05, ge=0, description="velocity std [m/s]")


class DVLConfig(Settings):
    rate_hz: float = Field(5.0, gt=0, description="sample rate [Hz] (lab: 5 Hz)")
    velocity_std_mps: float = Field(
        0.02, ge=0, description="std of the body velocity relative to the water [m/s]"
    )


class AHRSConfig(Settings):
    rate_hz: float = Field(5.0, gt=0, description="sample rate [Hz] (lab ASV: 5 Hz)")
    angle_std_deg: float = Field(0.3, ge=0, description="roll, pitch and yaw std [deg]")


class IMUConfig(Settings):
    accel_std_mps2: float = Field(0.05, ge=0, description="accelerometer std [m/s^2]")


def noisy(value, std: float, rng: np.random.Generator, enabled: bool = True) -> np.ndarray:
    """``value`` plus white Gaussian noise of standard deviation ``std`` (per component)."""
    value = np.asarray(value, dtype=float)
    if not enabled or std == 0.0:
        return value.copy()
    return value + rng.normal(0.0, std, size=value.shape)


class Sensor:
    """A sensor's noise source: the true value in, what the sensor reports out."""

    def __init__(self, config, rng: np.random.Generator, enabled: bool = True) -> None:
        self.config = config
        self.rng = rng
        self.enabled = enabled


class GNSSReceiver(Sensor):
    """Position (and velocity) fixes with white noise (``GNSSConfig``)."""

    config: GNSSConfig

    def position(self, truth) -> np.ndarray:
        return noisy(truth, self.config.position_std_m, self.rng, self.enabled)

    def velocity(self, truth) -> np.ndarray:
        return noisy(truth, self.config.velocity_std_mps, self.rng, self.enabled)


class DVL(Sensor):
    """Velocity relative to the water in the body frame (``DVLConfig``)."""

    config: DVLConfig

    def velocity(self, truth) -> np.ndarray:
        return noisy(truth, self.config.velocity_std_mps, self.rng, self.enabled)


class AHRS(Sensor):
    """Attitude (or heading alone) with white noise (``AHRSConfig``)."""

    config: AHRSConfig

    def angles(self, truth):
        return noisy(truth, math.radians(self.config.angle_std_deg), self.rng, self.enabled)


class IMU(Sensor):
    """Accelerometer with white noise (``IMUConfig``)."""

    config: IMUConfig

    def acceleration(self, truth) -> np.ndarray:
        return noisy(truth, self.config.accel_std_mps2, self.rng, self.enabled)
