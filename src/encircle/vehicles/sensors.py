"""Navigation sensors: white noise, and slowly varying errors (biases) that filters cannot average
away, at configurable rates (white-noise defaults: docs/reference.md).

Each sensor only spoils the true value it is given; *when* it samples is decided by the
simulator from ``rate_hz``. Noise comes from the ``numpy.random.Generator`` the caller passes, so a
seeded simulation is deterministic.

The slow errors are first-order Gauss-Markov processes (exact discretisation) or constants drawn
once per run. A field left ``null`` takes its value from the navigation profile
(``simulation.navigation``): ``ideal`` (none: the paper's setting) or ``realistic``, whose
figures and sources are in :data:`REALISTIC`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from encircle.schema import Settings


@dataclass(frozen=True)
class NavigationProfile:
    """The slow sensor errors of a navigation profile (used where a sensor field is null)."""

    gnss_bias_std_m: float = 0.0
    gnss_bias_vertical_std_m: float = 0.0
    gnss_common_share: float = 0.0
    heading_bias_std_deg: float = 0.0
    dvl_scale_std: float = 0.0
    dvl_bias_std_mps: float = 0.0
    baro_drift_std_m: float = 0.0
    camera_misalignment_deg: float = 0.0
    #: the camera's lens (Brown-Conrady k1, k2, p1, p2) where the scenario leaves it null
    lens_distortion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    #: the camera's clock against the IMU's [s], and how long a frame takes to reach the planner
    camera_time_offset_s: float = 0.0
    camera_latency_s: float = 0.0


IDEAL = NavigationProfile()
#: consumer-grade figures. GNSS: SBAS-aided single-frequency receivers (u-blox NEO-M8 data sheet,
#: UBX-15031086: 2.0 m CEP with SBAS) leave a horizontal error of 0.5-1 m sigma that is correlated
#: over minutes (Misra & Enge, "Global Positioning System", 2nd ed., ch. 5), vertical about twice.
#: Receivers a few hundred metres apart see the same satellites through the same atmosphere, so
#: most of that error is common to the team (differential GNSS works for that reason: Misra &
#: Enge ch. 7); 75 % of the variance is shared here, the rest (multipath, receiver) is each one's.
#: Heading: a magnetic AHRS's 1-2 deg (VectorNav VN-100 data sheet: 2.0 deg RMS magnetic heading).
#: DVL: 0.5 % scale and 5 mm/s bias (Teledyne Wayfinder data sheet: +-1.15 % +-1 mm/s long-term).
#: Barometer: 0.5 m of slow drift (Bosch BMP388 data sheet: +-0.08 hPa relative accuracy, 0.66 m,
#: and 0.75 Pa/K temperature drift). Camera mount: 0.5 deg of pitch left after calibration.
#: Lens: the calibration of the EuRoC MAV dataset's cam0 (Burri et al., IJRR 2016; an MT9V034
#: behind a 79 deg lens, close to the paper's 80 deg): k1 = -0.2834, k2 = 0.0740, p1 = 1.9e-4,
#: p2 = 1.8e-5. Camera timing: the same dataset's camera-IMU calibration (Kalibr, Furgale et
#: al., IROS 2013) finds offsets of a few milliseconds for hardware-triggered cameras and tens of
#: milliseconds for USB ones; 15 ms is used, and 120 ms from exposure to the planner (a 30 Hz
#: USB camera's transfer and decoding, and the detector).
REALISTIC = NavigationProfile(
    gnss_bias_std_m=0.7,
    gnss_bias_vertical_std_m=1.4,
    gnss_common_share=0.75,
    heading_bias_std_deg=1.5,
    dvl_scale_std=0.005,
    dvl_bias_std_mps=0.005,
    baro_drift_std_m=0.5,
    camera_misalignment_deg=0.5,
    lens_distortion=(-0.2834, 0.0740, 1.9e-4, 1.8e-5),
    camera_time_offset_s=0.015,
    camera_latency_s=0.12,
)
PROFILES = {"ideal": IDEAL, "realistic": REALISTIC}


def or_profile(value: float | None, default: float) -> float:
    """A sensor field, or the navigation profile's value where the field is null."""
    return default if value is None else float(value)


class GNSSConfig(Settings):
    rate_hz: float = Field(10.0, gt=0, description="sample rate [Hz]")
    position_std_m: float = Field(
        math.sqrt(0.03), ge=0, description="horizontal and vertical std [m] (lab: 0.03 m^2)"
    )
    velocity_std_mps: float = Field(0.05, ge=0, description="velocity std [m/s]")
    bias_std_m: float | None = Field(
        None, ge=0, description="horizontal Gauss-Markov bias std per axis [m]; null: profile"
    )
    bias_vertical_std_m: float | None = Field(
        None, ge=0, description="vertical Gauss-Markov bias std [m]; null: profile"
    )
    bias_correlation_s: float = Field(
        300.0, gt=0, description="correlation time of the bias [s] (minutes)"
    )
    common_share: float | None = Field(
        None,
        ge=0,
        le=1,
        description="share of the bias variance common to every receiver of the team (same "
        "satellites, same atmosphere) [-]; null: profile",
    )
    moving_base: str | None = Field(
        None,
        min_length=1,
        description="RTK with a moving base: the name of the team's vehicle whose receiver "
        "sends this one its corrections; the fix then carries the base's slow error (common "
        "and own) and moving_base_std_m instead of a bias of its own, so that this vehicle's "
        "position agrees with the base's to centimetres; null: standalone",
    )
    moving_base_std_m: float = Field(
        0.02,
        ge=0,
        description="std per axis of the RTK fix against the base's [m] (u-blox ZED-F9P data "
        "sheet, UBX-17051259: RTK 0.01 m + 1 ppm CEP, i.e. 0.9 cm sigma; doubled for the "
        "antennas' phase centres and a moving base's latency)",
    )


class DVLConfig(Settings):
    rate_hz: float = Field(5.0, gt=0, description="sample rate [Hz] (lab: 5 Hz)")
    velocity_std_mps: float = Field(
        0.02, ge=0, description="std of the body velocity relative to the water [m/s]"
    )
    scale_std: float | None = Field(
        None, ge=0, description="std of the scale error, drawn once per run [-]; null: profile"
    )
    bias_std_mps: float | None = Field(
        None, ge=0, description="std of the bias per axis, drawn once per run [m/s]; null: profile"
    )


class AHRSConfig(Settings):
    rate_hz: float = Field(5.0, gt=0, description="sample rate [Hz] (lab ASV: 5 Hz)")
    angle_std_deg: float = Field(0.3, ge=0, description="roll, pitch and yaw std [deg]")
    heading_bias_std_deg: float | None = Field(
        None, ge=0, description="heading Gauss-Markov bias std [deg]; null: profile"
    )
    heading_bias_correlation_s: float = Field(
        600.0, gt=0, description="correlation time of the heading bias [s]"
    )


class BaroConfig(Settings):
    """The drone's barometric altimeter (fused with GNSS height by its filter)."""

    rate_hz: float = Field(10.0, gt=0, description="sample rate [Hz]")
    noise_std_m: float = Field(0.1, ge=0, description="white noise std [m]")
    drift_std_m: float | None = Field(
        None, ge=0, description="Gauss-Markov drift std [m]; null: profile"
    )
    drift_correlation_s: float = Field(600.0, gt=0, description="correlation time of the drift [s]")


class IMUConfig(Settings):
    accel_std_mps2: float = Field(0.05, ge=0, description="accelerometer std [m/s^2]")


def noisy(value, std: float, rng: np.random.Generator, enabled: bool = True) -> np.ndarray:
    """``value`` plus white Gaussian noise of standard deviation ``std`` (per component)."""
    value = np.asarray(value, dtype=float)
    if not enabled or std == 0.0:
        return value.copy()
    return value + rng.normal(0.0, std, size=value.shape)


class GaussMarkov:
    """A first-order Gauss-Markov process of stationary std ``std`` and correlation time
    ``tau_s`` per component (exact discretisation); zero, and no draws, when ``std`` is 0."""

    def __init__(self, std: float, tau_s: float, size: int, rng: np.random.Generator) -> None:
        self.std, self.tau_s, self.rng = float(std), float(tau_s), rng
        self.value = rng.normal(0.0, self.std, size) if self.std > 0 else np.zeros(size)

    def step(self, dt: float) -> np.ndarray:
        if self.std > 0 and dt > 0:
            a = math.exp(-dt / self.tau_s)
            noise = self.rng.normal(0.0, 1.0, self.value.shape)
            self.value = a * self.value + self.std * math.sqrt(1.0 - a * a) * noise
        return self.value


class SharedGaussMarkov:
    """A Gauss-Markov process of unit std shared by several sensors: advanced to the time asked
    for, so that every receiver sees the same value at the same time, whoever asks first."""

    def __init__(self, tau_s: float, size: int, rng: np.random.Generator) -> None:
        self._process = GaussMarkov(1.0, tau_s, size, rng)
        self._t = 0.0

    def at(self, t: float) -> np.ndarray:
        if t > self._t:
            self._process.step(t - self._t)
            self._t = t
        return self._process.value


class Sensor:
    """A sensor's error source: the true value in, what the sensor reports out."""

    def __init__(
        self,
        config,
        rng: np.random.Generator,
        enabled: bool = True,
        profile: NavigationProfile = IDEAL,
        slow_rng: np.random.Generator | None = None,
    ) -> None:
        self.config = config
        self.rng = rng  # white noise
        self.slow_rng = rng if slow_rng is None else slow_rng  # biases: their own stream
        self.enabled = enabled
        self.profile = profile


class GNSSReceiver(Sensor):
    """Position (and velocity) fixes: white noise plus a Gauss-Markov bias (``GNSSConfig``)."""

    config: GNSSConfig

    def __init__(
        self, config, rng, enabled=True, profile=IDEAL, slow_rng=None, common=None, bases=None
    ) -> None:
        super().__init__(config, rng, enabled, profile, slow_rng)
        c, on = config, enabled
        horizontal = or_profile(c.bias_std_m, profile.gnss_bias_std_m) if on else 0.0
        vertical = (
            or_profile(c.bias_vertical_std_m, profile.gnss_bias_vertical_std_m) if on else 0.0
        )
        share = or_profile(c.common_share, profile.gnss_common_share) if common is not None else 0.0
        # the common part's std per axis [east, north, up]; the receiver's own part the rest
        self._common_std = np.sqrt(share) * np.array([horizontal, horizontal, vertical])
        own = math.sqrt(1.0 - share)
        self._common = common
        self._horizontal = GaussMarkov(own * horizontal, c.bias_correlation_s, 2, self.slow_rng)
        self._vertical = GaussMarkov(own * vertical, c.bias_correlation_s, 1, self.slow_rng)
        self._biased = horizontal > 0 or vertical > 0
        self._t = 0.0
        #: the team's receivers by vehicle name (filled as the team is built), where this one's
        #: moving base is found; and that base once found
        self._bases = bases if bases is not None else {}
        self._base: GNSSReceiver | None = None

    def _moving_base(self) -> GNSSReceiver | None:
        if self._base is None and self.config.moving_base is not None:
            base = self._bases.get(self.config.moving_base)
            if base is self or (base is not None and base.config.moving_base is not None):
                raise ValueError("a moving base must be another vehicle's standalone receiver")
            self._base = base
        return self._base

    @property
    def vertical_variance(self) -> float:
        """Variance of a fix's height error from its white noise and the receiver's own slow
        bias [m^2] (the team's common part is left out, as the drone's fusion has used it)."""
        base = self._moving_base()
        if base is not None:
            return self.config.moving_base_std_m**2 + base.vertical_variance
        return self.config.position_std_m**2 + self._vertical.std**2

    @property
    def bias(self) -> np.ndarray:
        """The current slow error [east, north, up] [m]: the fixes', and a moving base's
        rovers' (tests and metrics read it too)."""
        base = self._moving_base()
        if base is not None:
            return base.bias
        own = np.concatenate((self._horizontal.value, self._vertical.value))
        if self._common is None or not self._common_std.any():
            return own
        return own + self._common_std * self._common.at(self._t)

    def position(self, truth, t: float | None = None) -> np.ndarray:
        """A fix of a 2-D or 3-D position at time ``t``; the bias moves on by one sample."""
        dt = 1.0 / self.config.rate_hz
        self._t = self._t + dt if t is None else float(t)
        self._horizontal.step(dt)
        self._vertical.step(dt)
        # on an RTK moving base: the relative solution's noise, and the base's current error
        # (``bias``; the base steps it at its own fixes) in place of this one's, whose own
        # processes still step above so that every sensor's random streams draw as without it
        rtk = self._moving_base() is not None
        std = self.config.moving_base_std_m if rtk else self.config.position_std_m
        fix = noisy(truth, std, self.rng, self.enabled)
        if self.enabled if rtk else self._biased:
            bias = self.bias
            fix[:2] += bias[:2]
            if fix.shape[0] > 2:
                fix[2] += bias[2]
        return fix

    def velocity(self, truth) -> np.ndarray:
        return noisy(truth, self.config.velocity_std_mps, self.rng, self.enabled)


class DVL(Sensor):
    """Velocity relative to the water in the body frame, with a scale error and a bias drawn
    once per run (``DVLConfig``)."""

    config: DVLConfig

    def __init__(self, config, rng, enabled=True, profile=IDEAL, slow_rng=None) -> None:
        super().__init__(config, rng, enabled, profile, slow_rng)
        scale = or_profile(config.scale_std, profile.dvl_scale_std) if enabled else 0.0
        bias = or_profile(config.bias_std_mps, profile.dvl_bias_std_mps) if enabled else 0.0
        self.scale = 1.0 + (self.slow_rng.normal(0.0, scale) if scale > 0 else 0.0)
        self.bias = self.slow_rng.normal(0.0, bias, 2) if bias > 0 else np.zeros(2)

    def velocity(self, truth) -> np.ndarray:
        v = noisy(truth, self.config.velocity_std_mps, self.rng, self.enabled)
        return self.scale * v + self.bias[: v.shape[0]]


class AHRS(Sensor):
    """Attitude (or heading alone): white noise plus a Gauss-Markov heading bias."""

    config: AHRSConfig

    def __init__(self, config, rng, enabled=True, profile=IDEAL, slow_rng=None) -> None:
        super().__init__(config, rng, enabled, profile, slow_rng)
        std = (
            or_profile(config.heading_bias_std_deg, profile.heading_bias_std_deg)
            if enabled
            else 0.0
        )
        self._bias = GaussMarkov(
            math.radians(std), config.heading_bias_correlation_s, 1, self.slow_rng
        )

    @property
    def heading_bias(self) -> float:
        return float(self._bias.value[0])

    def angles(self, truth, elapsed_s: float | None = None):
        """Heading alone (a float) or (roll, pitch, yaw); the yaw carries the bias, which
        moves on by ``elapsed_s`` since the last reading (default: one sample period; a
        reader that samples less often than ``rate_hz`` says how long it has been)."""
        step = 1.0 / self.config.rate_hz if elapsed_s is None else max(float(elapsed_s), 0.0)
        self._bias.step(step)
        out = noisy(truth, math.radians(self.config.angle_std_deg), self.rng, self.enabled)
        if out.ndim == 0:
            return out + self._bias.value[0]
        out[-1] += self._bias.value[0]
        return out


class Barometer(Sensor):
    """Altitude above the sea: white noise plus a slow Gauss-Markov drift (``BaroConfig``)."""

    config: BaroConfig

    def __init__(self, config, rng, enabled=True, profile=IDEAL, slow_rng=None) -> None:
        super().__init__(config, rng, enabled, profile, slow_rng)
        std = or_profile(config.drift_std_m, profile.baro_drift_std_m) if enabled else 0.0
        self._drift = GaussMarkov(std, config.drift_correlation_s, 1, self.slow_rng)

    @property
    def variance(self) -> float:
        """Variance of a reading's error (white noise and the drift) [m^2]."""
        return self.config.noise_std_m**2 + self._drift.std**2

    def altitude(self, truth: float) -> float:
        self._drift.step(1.0 / self.config.rate_hz)
        return float(noisy(truth, self.config.noise_std_m, self.rng, self.enabled)) + float(
            self._drift.value[0]
        )


class IMU(Sensor):
    """Accelerometer with white noise (``IMUConfig``)."""

    config: IMUConfig

    def acceleration(self, truth) -> np.ndarray:
        return noisy(truth, self.config.accel_std_mps2, self.rng, self.enabled)
