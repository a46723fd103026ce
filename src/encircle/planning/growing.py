"""A growing, C2 uniform cubic B-spline (paper sec. 6.3.2, eqs. 60-66, Algorithm 4).

Re-planning starts at ``gamma_s = ceil(gamma_drone)`` (eq. 60); the control points up to
``P_{gamma_s + 2}`` are kept (eq. 64), and the new fit's first three points are held to them
(eq. 62), so the curve is C2 at the junction by the locality of B-splines; the new points from
``P_3^new`` on are appended (eq. 66). Control points every vehicle has passed are dropped from
the front and ``gamma_offset`` counts them, so memory stays bounded over many laps while the
gamma of every point, and of every vehicle, stays the same.
"""

from __future__ import annotations

import math

import numpy as np

from encircle.geometry.paths import BSplinePath


class GrowingSpline:
    def __init__(self, control_points, gamma_offset: int = 0) -> None:
        pts = np.array(control_points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 4:
            raise ValueError(f"a growing spline needs >= 4 planar control points, got {pts.shape}")
        self.control_points = pts
        self.gamma_offset = int(gamma_offset)

    @property
    def gamma_min(self) -> float:
        return float(self.gamma_offset)

    @property
    def gamma_max(self) -> float:
        return float(self.gamma_offset + len(self.control_points) - 3)

    def path(self) -> BSplinePath:
        return BSplinePath(self.control_points, self.gamma_offset)

    def replanning_start(self, gamma_drone: float) -> tuple[int, np.ndarray]:
        """``gamma_s`` (eq. 60, kept within the curve) and the three control points to hold."""
        g = math.ceil(gamma_drone - 1e-12)
        g = int(min(max(g, self.gamma_offset), self.gamma_max))
        i = g - self.gamma_offset
        return g, self.control_points[i : i + 3].copy()

    def extend(self, gamma_s: int, new_control_points: np.ndarray) -> np.ndarray:
        """Replace the curve after ``gamma_s`` with a new fit whose first three points are the
        held ones (eqs. 64-66). Returns the appended points ``P_3^new ..``."""
        new = np.asarray(new_control_points, dtype=float)
        i = gamma_s - self.gamma_offset
        held = self.control_points[i : i + 3]
        if len(new) < 4 or not np.allclose(new[:3], held, atol=1e-9, rtol=0):
            raise ValueError("the new fit must start with the three held control points (eq. 62)")
        appended = new[3:].copy()
        self.control_points = np.vstack((self.control_points[: i + 3], appended))
        return appended

    def replace_from(self, index: int, control_points: np.ndarray) -> None:
        """A copy's update: points from ``index`` on replaced by ``control_points`` (a received
        re-plan whose first three points are the ones held at ``index``)."""
        self.control_points = np.vstack((self.control_points[:index], control_points))

    def drop_passed(self, gamma_slowest: float, margin_segments: int = 1) -> int:
        """Drop the control points no vehicle needs any more; returns how many were dropped.

        A vehicle at gamma uses segment ``floor(gamma)``, i.e. the points from that index on;
        ``margin_segments`` more are kept behind the slowest vehicle.
        """
        keep_from = math.floor(gamma_slowest) - margin_segments - self.gamma_offset
        drop = int(min(max(keep_from, 0), len(self.control_points) - 4))
        if drop > 0:
            self.control_points = self.control_points[drop:]
            self.gamma_offset += drop
        return max(drop, 0)
