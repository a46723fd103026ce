"""The drone's search pattern before it first sees the spill (encircling missions)."""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from encircle.geometry.frames import unit
from encircle.geometry.paths import Path, lawn_mower
from encircle.schema import Section


class SearchConfig(Section):
    """A lawn-mower laid out about the spill (the scenario's ``mission.search``)."""

    auto: bool = Field(
        True,
        description="derive a lawn-mower from the spill: it starts outside the spill, near it, "
        "and crosses it; false: fly mission.path",
    )
    standoff_m: float = Field(
        40.0, gt=0, description="how far outside the spill's extent the search starts [m]"
    )
    spacing_m: float = Field(26.5, gt=0, description="distance between legs [m]")
    n_legs: int = Field(4, ge=1, le=1000, description="number of legs")
    heading_deg: float = Field(0.0, description="direction of the first leg [deg from east]")


def auto_search(outline: np.ndarray, spec: SearchConfig) -> Path:
    """A lawn-mower that starts ``standoff_m`` outside the spill's extent and crosses it.

    In the frame of the legs (``heading_deg``), the first leg runs at a quarter of the spill's
    width, from ``standoff_m`` before its extent to ``standoff_m`` past it.
    """
    h = math.radians(spec.heading_deg)
    along_axis = unit(h)
    across_axis = np.array([-along_axis[1], along_axis[0]])
    along = outline @ along_axis
    across = outline @ across_axis
    lo_u, hi_u = along.min(), along.max()
    lo_v, hi_v = across.min(), across.max()
    u0, v0 = lo_u - spec.standoff_m, lo_v + 0.25 * (hi_v - lo_v)
    start = u0 * along_axis + v0 * across_axis
    length = (hi_u - lo_u) + 2.0 * spec.standoff_m
    return lawn_mower(start, h, length, spec.spacing_m, spec.n_legs, "left")
