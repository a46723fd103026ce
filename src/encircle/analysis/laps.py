"""Laps and coverage of an encircling run, from the drone's true track about the spill.

Laps count the drone's angle about the true spill centroid in the direction of travel
(clockwise with the spill on the right); coverage marks the 1-degree bins of that angle the
drone has swept. A crescent's centroid can lie outside the spill: a fair stopping rule, not a
measure of the shape covered.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


class LapCounter:
    def __init__(self, spill_side: str = "right") -> None:
        self.direction = -1.0 if spill_side == "right" else 1.0
        self.laps = 0.0
        self.covered_bins = np.zeros(360, dtype=bool)
        self._last_angle: float | None = None

    def update(self, position_xy: ArrayLike, centroid: ArrayLike) -> None:
        xy, c = np.asarray(position_xy, dtype=float), np.asarray(centroid, dtype=float)
        p0 = float(xy[0]) - float(c[0])
        p1 = float(xy[1]) - float(c[1])
        angle = math.atan2(p1, p0)
        if self._last_angle is not None:
            step = (angle - self._last_angle + math.pi) % (2 * math.pi) - math.pi
            self.laps += self.direction * step / (2 * math.pi)
        self._last_angle = angle
        self.covered_bins[int((math.degrees(angle) % 360.0) // 1.0)] = True

    @property
    def covered_fraction(self) -> float:
        return float(self.covered_bins.mean())
