"""The drone's altitude chosen from what its camera sees (issue 16; the paper's sec. 9 lists a
dynamic altitude for the quadrotor as future work; the paper flies a fixed 30 m).

A forward-looking camera (the paper's pinhole, pitched -45 deg, 64 deg of vertical field of
view) sees the sea from about ``0.23 h`` to ``4.4 h`` ahead of the drone (the realistic
profile's barrel lens from ``0.17 h``) and, at the near edge, about ``0.73 h`` to each side:
at 30 m a 7 m blind zone ahead and a 44 m wide near edge; nothing beside or behind it.
Higher, it sees an area growing as ``h^2`` (a lost boundary is found again sooner, a bend
ahead stays in view longer, but the blind zone moves out); lower, each pixel covers less sea
(``range / f`` metres per pixel).

:class:`AltitudeGovernor` decides once a frame, onboard, from the frame's boundary points and
the navigation's altitude (never the truth):

* the boundary is out of view (no boundary point, or the follower has lost it) or the part in
  view is short (its ground extent below ``min_visible_m``, as round a tight bend): climb one
  ``step_m``;
* the boundary is well in view (extent above twice ``min_visible_m``, for ``hold_s``) and the
  ground resolution at its near part (the 10th percentile of its points' range, the part flown
  next) is coarser than aimed for (by default the nominal altitude's at the image's bottom
  row, by 15 %): descend one ``step_m``;
* otherwise hold; always within ``[min_m, max_m]``.

The altitude reference is a function of the path parameter (so the law of eqs. 23-38 follows
it as the third coordinate of its 3-D path, with its derivatives): :class:`AltitudeProfile`, a
quintic from where the drone is to the new level, level at both ends, long enough that the
vertical speed never exceeds ``climb_rate_mps`` at the mission's speed. The agent starts a new
ramp only once the one under way has ended (``QuadrotorAgent.set_altitude``): begun mid-ramp
with the old slope and curvature (which :func:`ramp` and the profile support), a quintic
overshot its target.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from encircle.planning.pointcloud import finite_points
from encircle.schema import Settings

#: the quintic smoothstep's peak slope over its mean (15/8): its steepest point climbs 1.875
#: times as fast as the average over the ramp
_QUINTIC_PEAK = 1.875


class AltitudeConfig(Settings):
    """How the drone chooses its altitude (``vehicles.<drone>.altitude_control``)."""

    mode: Literal["fixed", "dynamic"] = Field(
        "fixed",
        description="fixed: altitude_m throughout (the paper); dynamic: chosen from what the "
        "camera sees, after first sight, within [min_m, max_m] (issue 16)",
    )
    min_m: float = Field(15.0, gt=0, le=10000, description="lowest altitude [m]")
    max_m: float = Field(60.0, gt=0, le=10000, description="highest altitude [m]")
    climb_rate_mps: float = Field(
        1.0,
        gt=0,
        le=10,
        description="steepest vertical speed of the altitude reference [m/s] (PX4's default "
        "limits are 3 m/s up and 1 m/s down, MPC_Z_VEL_MAX_UP / _DN; 1 m/s keeps the frames "
        "steady)",
    )
    step_m: float = Field(5.0, gt=0, le=100, description="change of altitude per decision [m]")
    min_visible_m: float = Field(
        30.0,
        gt=0,
        le=1000,
        description="boundary in view shorter than this (its ground extent) [m]: climb",
    )
    resolution_m_per_px: float | None = Field(
        None,
        gt=0,
        le=10,
        description="ground resolution aimed for at the near part of the boundary in view "
        "(its points' 10th percentile of range) [m/px]; descend when coarser by 15 %; null: "
        "the nominal altitude's at the image's bottom row",
    )
    hold_s: float = Field(
        5.0, ge=0, le=600, description="the boundary well in view this long before descending [s]"
    )


class AltitudeProfile:
    """``h(gamma)``: ``h0`` up to ``g0``, a quintic to ``h1`` at ``g1``, ``h1`` after; the
    quintic starts with slope ``d0`` and curvature ``dd0`` (per unit of gamma), so that a new
    profile begun mid-ramp continues the old one smoothly, and ends level."""

    def __init__(
        self, g0: float, g1: float, h0: float, h1: float, d0: float = 0.0, dd0: float = 0.0
    ) -> None:
        if not (g1 > g0):
            raise ValueError("an altitude ramp needs g1 > g0")
        self.g0, self.g1, self.h0, self.h1 = float(g0), float(g1), float(h0), float(h1)
        length = self.g1 - self.g0
        # the quintic in u = (gamma - g0) / length: value, slope and curvature at u = 0 given,
        # at u = 1 the level h1 with zero slope and curvature
        a0, a1, a2 = self.h0, d0 * length, 0.5 * dd0 * length**2
        rest = np.linalg.solve(
            np.array([[1.0, 1.0, 1.0], [3.0, 4.0, 5.0], [6.0, 12.0, 20.0]]),
            np.array([self.h1 - a0 - a1 - a2, -a1 - 2.0 * a2, -2.0 * a2]),
        )
        self._coef = np.array([a0, a1, a2, *rest])  # in powers of u
        self._length = length

    def shifted(self, old: float, new: float, scale: float) -> AltitudeProfile:
        """The same profile on a re-based gamma (``new + (gamma - old) * scale``)."""
        out = AltitudeProfile.__new__(AltitudeProfile)
        out.g0 = new + (self.g0 - old) * scale
        out.g1 = new + (self.g1 - old) * scale
        out.h0, out.h1 = self.h0, self.h1
        out._coef = self._coef.copy()
        out._length = out.g1 - out.g0
        return out

    def evaluate(self, gamma, order: int) -> list[np.ndarray]:
        """``[h, h', ..., h^(order)]`` at ``gamma`` (1-D arrays; derivatives per unit gamma)."""
        g = np.asarray(gamma, dtype=float).reshape(-1)
        u = (g - self.g0) / self._length
        inside = (u >= 0.0) & (u <= 1.0)
        uc = np.clip(u, 0.0, 1.0)
        c = self._coef
        out = []
        poly = c
        for k in range(order + 1):
            val = np.polyval(poly[::-1], uc) / self._length**k
            if k == 0:
                val = np.where(u <= 0.0, self.h0, np.where(u >= 1.0, self.h1, val))
            else:
                val = np.where(inside, val, 0.0)
            out.append(val)
            poly = poly[1:] * np.arange(1, len(poly))  # d/du
        return out

    def value(self, gamma: float) -> float:
        return float(self.evaluate(gamma, 0)[0][0])

    def at(self, gamma: float) -> tuple[float, float, float]:
        """``(h, h', h'')`` at one gamma."""
        h, d, dd = self.evaluate(gamma, 2)
        return float(h[0]), float(d[0]), float(dd[0])


def ramp(
    profile: AltitudeProfile | None,
    gamma: float,
    h_now: float,
    target: float,
    speed_mps: float,
    tangent_norm: float,
    climb_rate_mps: float,
) -> AltitudeProfile:
    """A profile from the reference where the drone is (``gamma``) to ``target``: from the old
    profile's value, slope and curvature there (``h_now`` and level without one), as long as
    keeps the steepest vertical speed within ``climb_rate_mps`` at ``speed_mps`` (arc length
    per unit gamma ``tangent_norm``)."""
    if profile is None:
        h0, d0, dd0 = h_now, 0.0, 0.0
    else:
        h0, d0, dd0 = profile.at(gamma)
    arc_m = _QUINTIC_PEAK * abs(target - h0) * max(speed_mps, 0.05) / climb_rate_mps
    length = max(arc_m / max(tangent_norm, 1e-6), 1e-3)
    return AltitudeProfile(gamma, gamma + length, h0, target, d0, dd0)


class AltitudeGovernor:
    """Chooses the drone's altitude target once a frame (see the module's docstring)."""

    def __init__(self, config: AltitudeConfig, nominal_m: float, camera) -> None:
        self.config = config
        self.nominal_m = float(nominal_m)
        self.target_m = float(nominal_m)
        i = camera.intrinsics
        self.focal_px = float(i.fy)
        # the aim: the nominal altitude's resolution where a boundary passing under the drone
        # enters the view (the image's bottom row, the part flown next): slant h / sin(depression)
        bottom = math.atan2(i.height_px - i.cy, i.fy)
        depression = min(abs(math.radians(camera.mount.pitch_deg)) + bottom, math.pi / 2)
        self.resolution_m_per_px = (
            config.resolution_m_per_px
            if config.resolution_m_per_px is not None
            else self.nominal_m / max(math.sin(depression), 0.1) / self.focal_px
        )
        self._in_view_since: float | None = None

    @property
    def active(self) -> bool:
        return self.config.mode == "dynamic"

    def decide(self, t: float, points: np.ndarray, position, lost: bool) -> float:
        """The new target [m] from a frame's boundary points ``(N, 2)`` on the sea as the
        planner placed them, the camera's position by the navigation ``(x, y, z)``, and whether
        the follower has lost the boundary."""
        cfg = self.config
        pts = finite_points(points)
        extent = ground_extent(pts)
        if lost or len(pts) < 2 or extent < cfg.min_visible_m:
            self._in_view_since = None
            return self._move(+cfg.step_m)
        if extent < 2.0 * cfg.min_visible_m:
            self._in_view_since = None
            return self._move(0.0)
        if self._in_view_since is None:
            self._in_view_since = t
        if t - self._in_view_since < cfg.hold_s:
            return self._move(0.0)
        x, y, z = (float(v) for v in position)
        slant = np.hypot(np.hypot(pts[:, 0] - x, pts[:, 1] - y), z)
        # the near part of what is in view (its 10th percentile of range): flown next
        resolution = float(np.percentile(slant, 10)) / self.focal_px
        if resolution > 1.15 * self.resolution_m_per_px:
            self._in_view_since = t  # one step, then in view for hold_s again
            return self._move(-cfg.step_m)
        return self._move(0.0)

    def _move(self, delta: float) -> float:
        """The target moved by ``delta`` (0: held), within the limits."""
        cfg = self.config
        self.target_m = float(min(max(self.target_m + delta, cfg.min_m), cfg.max_m))
        return self.target_m


def ground_extent(points: np.ndarray) -> float:
    """The ground extent of a point cloud [m]: twice its largest distance from its mean (a
    straight stretch's length; a tight bend's few metres)."""
    if len(points) < 2:
        return 0.0
    return 2.0 * float(np.max(np.hypot(*(points - points.mean(axis=0)).T)))
