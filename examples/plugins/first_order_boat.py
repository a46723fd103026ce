"""A user's vessel model, plugged in from a scenario file (``model: {type: ...}``).

A small boat whose surge speed and yaw rate follow their references with first-order lags
(time constants in seconds), kinematics of the paper's eq. 8 in the ocean current. It meets
``encircle.contracts.VesselModel``; the engine passes ``state``, ``limits`` and ``physics_dt``
and the scenario gives the time constants.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, Field

from encircle.geometry.frames import body_to_world
from encircle.vehicles.asv import ASVLimits, ASVState


class FirstOrderBoat:
    class Config(BaseModel):
        surge_time_constant_s: float = Field(2.0, gt=0, description="surge lag [s]")
        yaw_time_constant_s: float = Field(0.8, gt=0, description="yaw-rate lag [s]")

    def __init__(
        self,
        state: ASVState,
        limits: ASVLimits,
        surge_time_constant_s: float = 2.0,
        yaw_time_constant_s: float = 0.8,
    ) -> None:
        self.state = state
        self.limits = limits
        self.tau_u = surge_time_constant_s
        self.tau_r = yaw_time_constant_s
        self._u_ref = 0.0
        self._r_ref = 0.0

    def set_reference(self, surge_mps: float, yaw_rate_rps: float) -> None:
        lim = self.limits
        self._u_ref = min(max(surge_mps, lim.surge_min_mps), lim.surge_max_mps)
        self._r_ref = min(max(yaw_rate_rps, -lim.yaw_rate_max_rps), lim.yaw_rate_max_rps)

    def inner_loop(self, dt: float) -> None:
        """The lags are the whole inner loop: nothing discrete."""

    def step(self, dt: float, current: tuple[float, float]) -> None:
        s = self.state
        s.u += (1.0 - math.exp(-dt / self.tau_u)) * (self._u_ref - s.u)
        s.r += (1.0 - math.exp(-dt / self.tau_r)) * (self._r_ref - s.r)
        s.v = 0.0
        vx, vy = body_to_world(s.u, s.v, s.psi)
        s.x += (vx + current[0]) * dt
        s.y += (vy + current[1]) * dt
        s.psi += s.r * dt
