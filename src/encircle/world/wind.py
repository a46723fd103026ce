"""Wind over the sea: a mean wind with gusts, and what it does to a multirotor.

The mean wind is given at 10 m (``world.wind``, the meteorological reference height, what
drives a slick's drift: about 3 % of it, ``spill.wind_drift_factor``, turned clockwise by
``spill.wind_drift_deflection_deg``: :func:`wind_drift`). At the drone's altitude
it is stronger by the neutral log profile over open sea, ``ln(z / z0) / ln(10 / z0)`` with the
Charnock roughness ``z0 = 2e-4 m`` (1.10 at 30 m).

Gusts are a first-order Gauss-Markov (Ornstein-Uhlenbeck) process per horizontal axis: the
first-order form of the Dryden turbulence filter, with the low-altitude Dryden figures as
defaults (MIL-HDBK-1797: turbulence intensity ``sigma_u ~ 0.1 W20 / (0.177 + 0.000823 h)^0.4``,
about 0.19 of the wind at 30 m; length scale ``L_u = h / (0.177 + 0.000823 h)^1.2``, about
150 m at 30 m), correlation time ``L_u / U``.

The air acts on the drone as a drag acceleration (the ``d`` of eq. 10), rotor drag (linear in
the air-relative velocity) plus body drag (quadratic): ``d = -(k1 + k2 |v_air|) v_air`` with
``v_air = v - w``; the coefficients are the airframe's (``vehicles/params``).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from encircle.schema import Settings

SEA_ROUGHNESS_M = 2e-4


class GustConfig(Settings):
    """Gusts on top of the mean wind (the scenario's ``world.gusts``)."""

    intensity: float = Field(
        0.19, ge=0, le=1, description="gust std as a share of the mean wind at altitude (Dryden)"
    )
    min_std_mps: float = Field(
        0.2, ge=0, description="gust std in calm air (thermal and wave-induced) [m/s]"
    )
    length_scale_m: float = Field(
        150.0, gt=0, description="turbulence length scale L_u; correlation time L_u / U [m]"
    )


def wind_drift(wind_10m, factor: float, deflection_deg: float = 0.0) -> np.ndarray:
    """The slick's drift due to the 10 m wind [m/s]: ``factor`` of it, turned ``deflection_deg``
    clockwise seen from above (to the right of downwind, as the Coriolis force turns a
    surface drift in the northern hemisphere; negative: the southern). Field figures vary:
    3-3.5 % and about 15 degrees to the right is the responders' rule of thumb, 3.5 % and
    20 degrees the USGS trajectory model's, and Smith (1974, USCG/VIMS, aerial photography
    of five oils at 5-25 knots) saw slicks move straight downwind; Samuels, Huang and
    Amstutz (1982, Ocean Engineering 9(4)) review how variable the angle is."""
    w = np.asarray(wind_10m, dtype=float)[:2]
    if deflection_deg == 0.0:  # straight downwind, as it always was (to the bit)
        return factor * w
    a = math.radians(deflection_deg)
    c, s = math.cos(a), math.sin(a)
    return factor * np.array([c * w[0] + s * w[1], -s * w[0] + c * w[1]])


def wind_at_height(wind_10m, height_m: float) -> np.ndarray:
    """The mean wind at ``height_m`` from the wind at 10 m (neutral log profile over sea)."""
    h = max(float(height_m), 1.0)
    factor = math.log(h / SEA_ROUGHNESS_M) / math.log(10.0 / SEA_ROUGHNESS_M)
    return np.asarray(wind_10m, dtype=float) * factor


class Gusts:
    """Ornstein-Uhlenbeck gusts [m/s], east and north, drawn from a seeded generator."""

    def __init__(self, config: GustConfig, mean_speed_mps: float, rng: np.random.Generator):
        self.config = config
        self.sigma = max(config.intensity * mean_speed_mps, config.min_std_mps)
        self.tau = config.length_scale_m / max(mean_speed_mps, 1.0)
        self.rng = rng
        self.value = rng.normal(0.0, self.sigma, 2) if self.sigma > 0 else np.zeros(2)

    def step(self, dt: float) -> np.ndarray:
        """Advance by ``dt`` [s] (exact discretisation of the OU process)."""
        if self.sigma > 0:
            a = math.exp(-dt / self.tau)
            self.value = a * self.value + self.sigma * math.sqrt(1 - a * a) * self.rng.normal(
                0.0, 1.0, 2
            )
        return self.value


def drag_acceleration(
    velocity_mps: np.ndarray, wind_mps: np.ndarray, linear_per_s: float, quadratic_per_m: float
) -> np.ndarray:
    """``-(k1 + k2 |v_air|) v_air`` [m/s^2] for the horizontal air-relative velocity."""
    air = np.array([velocity_mps[0] - wind_mps[0], velocity_mps[1] - wind_mps[1], 0.0])
    speed = math.hypot(air[0], air[1])
    return -(linear_per_s + quadratic_per_m * speed) * air
