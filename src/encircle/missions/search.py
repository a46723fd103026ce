"""The spill report, the drone's search pattern before first sight, and the operating area.

A responder receives a report of the spill: a position and a size, each with an error. The
search lawn-mower is laid out around the report (not the truth), so the time to first sight is
a result; ``mission.search.auto: false`` flies ``mission.path`` instead. The operating area is a
margin round the reported spill and the search pattern; it drifts with the team's estimate of
the spill's drift. No vehicle may leave it: a drone that reaches its edge without the boundary
in view turns back towards its centre.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from numpy.typing import ArrayLike
from pydantic import Field

from encircle.geometry.frames import unit
from encircle.geometry.paths import Path, lawn_mower
from encircle.schema import Section


class SearchConfig(Section):
    """How the spill is reported and searched for (the scenario's ``mission.search``)."""

    auto: bool = Field(
        True,
        description="lay a lawn-mower out around the report: it starts outside the reported "
        "spill and its legs cross it; false: fly mission.path",
    )
    standoff_m: float = Field(
        40.0, gt=0, description="how far outside the reported extent the search starts [m]"
    )
    spacing_m: float = Field(26.5, gt=0, description="distance between legs [m]")
    n_legs: int = Field(4, ge=1, le=1000, description="fewest legs (more if the report is large)")
    heading_deg: float = Field(0.0, description="direction of the first leg [deg from east]")
    report_position_error_m: float = Field(
        30.0,
        ge=0,
        description="the reported centre is off the true one by up to this (uniform in a "
        "disc, drawn from the seed) [m]",
    )
    report_size_error: float = Field(
        0.5, ge=0, lt=1, description="the reported size is off by up to this share (uniform)"
    )
    operating_margin_m: float = Field(
        150.0, gt=0, description="the operating area: this margin round the report and search [m]"
    )


class Report:
    """Where the spill was reported: a centre and a radius [m] (a disc)."""

    def __init__(self, centre: np.ndarray, radius_m: float) -> None:
        self.centre = np.asarray(centre, dtype=float)
        self.radius_m = float(radius_m)

    @classmethod
    def of(cls, outline: np.ndarray, spec: SearchConfig, seed: int) -> Report:
        """A report of ``outline`` with the errors of ``spec``, drawn from ``seed``."""
        poly = shapely.Polygon(outline)
        centre = np.array(poly.centroid.coords[0])
        radius = math.sqrt(poly.area / math.pi)
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EA]))
        off = (
            spec.report_position_error_m
            * math.sqrt(rng.uniform())
            * unit(rng.uniform(0, 2 * math.pi))
        )
        size = 1.0 + spec.report_size_error * rng.uniform(-1.0, 1.0)
        return cls(centre + off, radius * size)

    def disc(self) -> shapely.Polygon:
        return shapely.Point(*self.centre).buffer(self.radius_m, quad_segs=32)


def auto_search(report: Report, spec: SearchConfig) -> Path:
    """A lawn-mower round the reported disc: the first leg starts ``standoff_m`` before the
    reported extent at a quarter of its width; enough legs to sweep 1.5 times the reported
    width (the size may be off by half)."""
    h = math.radians(spec.heading_deg)
    along_axis = unit(h)
    across_axis = np.array([-along_axis[1], along_axis[0]])
    r = report.radius_m
    u_c, v_c = float(report.centre @ along_axis), float(report.centre @ across_axis)
    u0, v0 = u_c - r - spec.standoff_m, v_c - 0.5 * r
    start = u0 * along_axis + v0 * across_axis
    length = 2.0 * r + 2.0 * spec.standoff_m
    legs = max(spec.n_legs, math.ceil(1.5 * 2.0 * r / spec.spacing_m) + 1)
    return lawn_mower(start, h, length, spec.spacing_m, legs, "left")


class OperatingArea:
    """A margin round the report and the search pattern, drifting with the team's estimate of
    the spill's drift (integrated from the first sight on)."""

    def __init__(self, report: Report, search: Path, margin_m: float) -> None:
        g = np.linspace(search.gamma_min, search.gamma_max, 400)
        pattern = shapely.LineString(search.position(g)[:, :2])
        self.shape = shapely.union(report.disc(), pattern.buffer(1.0)).buffer(margin_m)
        shapely.prepare(self.shape)
        self.offset = np.zeros(2)
        self.centre = np.asarray(report.centre, dtype=float)

    def drift(self, velocity_mps: ArrayLike, dt: float) -> None:
        v = np.asarray(velocity_mps, dtype=float)
        if np.all(np.isfinite(v)) and dt > 0:
            self.offset = self.offset + v * dt

    def contains(self, xy: ArrayLike) -> bool:
        p = np.asarray(xy, dtype=float)[:2] - self.offset
        return bool(shapely.contains_xy(self.shape, p[0], p[1]))

    def distance_to_edge(self, xy: ArrayLike) -> float:
        """Distance to the area's edge [m], negative outside."""
        p = np.asarray(xy, dtype=float)[:2] - self.offset
        d = float(shapely.boundary(self.shape).distance(shapely.Point(p)))
        return d if self.contains(xy) else -d

    def centre_now(self) -> np.ndarray:
        return self.centre + self.offset
