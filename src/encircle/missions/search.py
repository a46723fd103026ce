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
from encircle.geometry.paths import Arc, BSplinePath, Line, Path, PathSequence, lawn_mower
from encircle.planning.fitting import chord_parameters, fit_bspline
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
    report_drift_error: float = Field(
        0.3,
        ge=0,
        le=1,
        description="the reported drift (a forecast) is off by up to this share of the drift, "
        "plus 0.01 m/s; the search pattern drifts with it",
    )
    search_loops: int = Field(
        3, ge=1, le=100, description="a drifting search pattern is laid out for this many loops"
    )
    operating_margin_m: float = Field(
        150.0, gt=0, description="the operating area: this margin round the report and search [m]"
    )


class Report:
    """What a responder is told: a centre and a radius [m] (a disc) and the expected drift
    [m/s] (a forecast of the current and the wind), each with its error."""

    def __init__(
        self, centre: np.ndarray, radius_m: float, drift_mps: ArrayLike = (0.0, 0.0)
    ) -> None:
        self.centre = np.asarray(centre, dtype=float)
        self.radius_m = float(radius_m)
        self.drift_mps = np.asarray(drift_mps, dtype=float)

    @classmethod
    def of(
        cls, outline: np.ndarray, spec: SearchConfig, seed: int, drift_mps: ArrayLike = (0.0, 0.0)
    ) -> Report:
        """A report of a spill of ``outline`` drifting at ``drift_mps``, with the errors of
        ``spec`` drawn from ``seed``."""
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
        drift = np.asarray(drift_mps, dtype=float)
        drift_error = spec.report_drift_error * float(np.hypot(*drift)) + 0.01
        drift = drift + drift_error * math.sqrt(rng.uniform()) * unit(rng.uniform(0, 2 * math.pi))
        if not (np.any(drift_mps) or spec.report_drift_error):
            drift = np.zeros(2)
        return cls(centre + off, radius * size, drift)

    @property
    def uncertainty_m(self) -> float:
        """How far the spill's edge may lie from the reported centre (the search covers it)."""
        return self.radius_m

    def disc(self) -> shapely.Polygon:
        return shapely.Point(*self.centre).buffer(self.radius_m, quad_segs=32)


def auto_search(report: Report, spec: SearchConfig, speed_mps: float = 0.5) -> Path:
    """The path the team flies to search (see :func:`search_pattern`)."""
    return search_pattern(report, spec, speed_mps)[0]


def search_pattern(report: Report, spec: SearchConfig, speed_mps: float = 0.5) -> tuple[Path, Path]:
    """A lawn-mower round the report, closed into a loop that the team flies until first
    sight: legs ``standoff_m`` past the reported extent on both ends, an even number of them
    across 1.5 times the reported width plus the position error (the size may be off by half,
    the centre by ``report_position_error_m``), two quarter turns and a leg outside the first
    one back to the start. With a reported drift, the pattern is laid out in the frame that
    drifts with it (a point ``s`` metres along is flown ``s / V`` later, when the spill has
    moved on): a B-spline through the drifting pattern, repeated ``search_loops`` times.
    Returns the path to fly and the loop in the drifting frame (for the operating area)."""
    h = math.radians(spec.heading_deg)
    along_axis = unit(h)
    across_axis = np.array([-along_axis[1], along_axis[0]])
    r = report.radius_m
    half_width = 1.5 * r + spec.report_position_error_m
    u_c, v_c = float(report.centre @ along_axis), float(report.centre @ across_axis)
    u0, v0 = u_c - r - spec.standoff_m, v_c - half_width + 0.25 * spec.spacing_m
    start = u0 * along_axis + v0 * across_axis
    length = 2.0 * r + 2.0 * spec.standoff_m
    legs = max(spec.n_legs, math.ceil(2.0 * half_width / spec.spacing_m))
    legs += legs % 2  # even: the last leg ends on the side of the start
    pattern = lawn_mower(start, h, length, spec.spacing_m, legs, "left")
    radius = 0.5 * spec.spacing_m
    end = pattern.position(pattern.gamma_max)
    first = Arc.from_start(end, h + math.pi, radius, 0.5 * math.pi)
    down_from = first.position(1.0)
    down_to = start + radius * across_axis - radius * along_axis
    last = Arc.from_start(down_to, h - 0.5 * math.pi, radius, 0.5 * math.pi)
    loop = PathSequence([*pattern.sections, first, Line(down_from, down_to), last], periodic=True)
    if float(np.hypot(*report.drift_mps)) < 1e-4:
        return loop, loop
    return _drifting(loop, report.drift_mps, speed_mps, spec.search_loops), loop


def _drifting(loop: Path, drift: np.ndarray, speed_mps: float, loops: int) -> BSplinePath:
    """``loop`` flown ``loops`` times in a frame drifting at ``drift``: a B-spline (4 m per
    control point) through the ground track."""
    n = int(loop.length() * loops / 0.5)
    s = np.linspace(0.0, loop.length() * loops, n)
    g = np.linspace(0.0, (loop.gamma_max - loop.gamma_min) * loops, n)
    track = loop.position(g)[:, :2] + np.outer(s / speed_mps, drift)
    n_control = max(4, round(s[-1] / 4.0) + 3)
    fit = fit_bspline(track, n_control, 0.0, 0.01, gamma=chord_parameters(track, n_control))
    return BSplinePath(fit.control_points)


class OperatingArea:
    """A margin round the report and the search pattern, drifting with the reported drift
    until first sight and with the team's estimate of the spill's drift after."""

    def __init__(self, report: Report, search: Path, margin_m: float) -> None:
        g = np.linspace(search.gamma_min, search.gamma_max, 2000)
        pattern = shapely.LineString(search.position(g)[:, :2])
        self.shape = shapely.union(report.disc(), pattern.buffer(1.0)).buffer(margin_m)
        shapely.prepare(self.shape)
        self.offset = np.zeros(2)
        self.centre = np.asarray(report.centre, dtype=float)
        self.reported_drift = np.asarray(report.drift_mps, dtype=float)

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
