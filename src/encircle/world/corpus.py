"""A seeded corpus of spill outlines that nobody tuned for (robustness evaluation).

Every generator returns a simple, counter-clockwise polygon (N, 2) in metres about the origin,
scaled to a target perimeter. The families cover what responders meet and what breaks a
boundary follower: crescents with deep bays, several lobes, elongated and rotated slicks,
ragged edges with straight runs and zig-zags (what the hull of an oil-spill model's particles
looks like), fractal edges at several scales, and narrow inlets. Sharp corners are rounded
(a morphological opening and closing of a few metres): a real slick's edge is smoothed by
spreading, and a 4 m-per-control-point spline could not follow a corner anyway.

``corpus(n, seed)`` draws ``n`` shapes cycling through the families, with perimeters spread
log-uniformly over ``perimeter_range_m`` (100-600 m by default) and random orientations.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry.polygon import orient

TWO_PI = 2.0 * math.pi


def _polar(radius: np.ndarray, th: np.ndarray) -> np.ndarray:
    return np.column_stack((radius * np.cos(th), radius * np.sin(th)))


def _smooth_harmonics(rng: np.random.Generator, th: np.ndarray, k_max: int, amp: float):
    """A smooth random radius perturbation: harmonics 2..k_max with amplitudes ~ amp / k."""
    r = np.zeros_like(th)
    for k in range(2, k_max + 1):
        r += rng.uniform(0.3, 1.0) * amp / k * np.cos(k * th + rng.uniform(0.0, TWO_PI))
    return r


def _largest_polygon(geom) -> shapely.Polygon:
    geom = shapely.make_valid(geom)
    polys = [g for g in getattr(geom, "geoms", [geom]) if isinstance(g, shapely.Polygon)]
    if not polys:
        raise ValueError("the generated shape has no area")
    return shapely.Polygon(max(polys, key=lambda p: p.area).exterior)


def _scaled(points: np.ndarray, perimeter_m: float) -> shapely.Polygon:
    poly = _largest_polygon(shapely.Polygon(points))
    f = perimeter_m / poly.exterior.length
    return shapely.affinity.scale(poly, f, f, origin="centroid")


def blob(rng: np.random.Generator, perimeter_m: float) -> shapely.Polygon:
    th = np.linspace(0.0, TWO_PI, 720, endpoint=False)
    return _scaled(_polar(1.0 + _smooth_harmonics(rng, th, 6, 0.35), th), perimeter_m)


def lobed(rng: np.random.Generator, perimeter_m: float) -> shapely.Polygon:
    th = np.linspace(0.0, TWO_PI, 720, endpoint=False)
    n = int(rng.integers(3, 6))
    r = 1.0 + rng.uniform(0.2, 0.32) * np.cos(n * th + rng.uniform(0, TWO_PI))
    r += _smooth_harmonics(rng, th, 4, 0.15)
    return _scaled(_polar(r, th), perimeter_m)


def crescent(rng: np.random.Generator, perimeter_m: float) -> shapely.Polygon:
    """A disc with a deep circular bay bitten out of one side (bay 40-75 % of the radius)."""
    depth = rng.uniform(0.4, 0.75)
    bite_r = rng.uniform(0.6, 0.85)
    outer = shapely.Point(0.0, 0.0).buffer(1.0, quad_segs=64)
    bite = shapely.Point(1.0 - depth + bite_r, 0.0).buffer(bite_r, quad_segs=64)
    ring = _largest_polygon(outer.difference(bite)).exterior
    return _scaled(np.asarray(ring.coords), perimeter_m)


def elongated(rng: np.random.Generator, perimeter_m: float) -> shapely.Polygon:
    th = np.linspace(0.0, TWO_PI, 720, endpoint=False)
    aspect = rng.uniform(3.0, 6.0)
    x = aspect * np.cos(th)
    y = np.sin(th) * (1.0 + 0.15 * np.cos(2 * th))
    y = y + rng.uniform(-0.2, 0.2) * x**2 / aspect + 0.3 * np.sin(x * rng.uniform(0.5, 1.2))
    return _scaled(np.column_stack((x, y)), perimeter_m)


def ragged(rng: np.random.Generator, perimeter_m: float) -> shapely.Polygon:
    """Straight runs and zig-zags: jittered vertices about an elongated blob joined by straight
    lines (the hull of a particle model's slick looks like this); zig-zags of 0.8-2 m."""
    n = int(rng.integers(40, 80) * max(1.0, perimeter_m / 300.0))
    th = np.sort(rng.uniform(0.0, TWO_PI, n))
    aspect = rng.uniform(1.5, 3.0)
    base = _scaled(_polar(1.0 + _smooth_harmonics(rng, th, 4, 0.2), th) * [aspect, 1.0], 1.0)
    pts = np.asarray(base.exterior.coords)[:-1] * perimeter_m
    centre = pts.mean(axis=0)
    radial = (pts - centre) / np.linalg.norm(pts - centre, axis=1)[:, None]
    zig = np.where(np.arange(len(pts)) % 2 == 0, 1.0, -1.0) * rng.uniform(0.8, 2.0, len(pts))
    return _largest_polygon(shapely.Polygon(pts + zig[:, None] * radial))


def fractal(rng: np.random.Generator, perimeter_m: float) -> shapely.Polygon:
    """Midpoint displacement of a blob's log-radius: roughness at every scale (Hurst 0.7)."""
    r = rng.normal(0.0, 0.12, 8)
    amp = 0.08
    for _ in range(7):
        mid = 0.5 * (r + np.roll(r, -1)) + rng.normal(0.0, amp, len(r))
        r = np.column_stack((r, mid)).ravel()
        amp *= 0.5**0.7
    th = np.linspace(0.0, TWO_PI, len(r), endpoint=False)
    return _scaled(_polar(np.exp(r - r.mean()), th), perimeter_m)


def inlet(rng: np.random.Generator, perimeter_m: float) -> shapely.Polygon:
    """A blob with a narrow inlet (8-16 m wide, 30-50 % of the radius deep) cut into it."""
    body = blob(rng, perimeter_m)
    radius = perimeter_m / TWO_PI
    angle = rng.uniform(0.0, TWO_PI)
    width = rng.uniform(8.0, 16.0)
    d = np.array([math.cos(angle), math.sin(angle)])
    c = np.array(body.centroid.coords[0])
    tip = c + (1.0 - rng.uniform(0.3, 0.5)) * radius * d
    cut = shapely.LineString([tip, c + 3.0 * radius * d]).buffer(0.5 * width, cap_style="flat")
    return _largest_polygon(body.difference(cut.union(shapely.Point(tip).buffer(0.5 * width))))


FAMILIES: dict[str, Callable[[np.random.Generator, float], shapely.Polygon]] = {
    "blob": blob,
    "crescent": crescent,
    "lobed": lobed,
    "elongated": elongated,
    "ragged": ragged,
    "fractal": fractal,
    "inlet": inlet,
}


def finish(
    poly: shapely.Polygon,
    rotation_rad: float = 0.0,
    corner_radius_m: float = 3.0,
    spacing_m: float = 0.5,
) -> np.ndarray:
    """Round ``poly``'s corners (closing then opening by ``corner_radius_m``), rotate it about
    its centroid and put that at the origin, resample evenly: a simple counter-clockwise outline
    (N, 2), without a repeated closing point."""
    r = corner_radius_m
    rounded = poly.buffer(r, quad_segs=16).buffer(-2 * r, quad_segs=16).buffer(r, quad_segs=16)
    poly = _largest_polygon(rounded)
    poly = shapely.affinity.rotate(poly, rotation_rad, origin="centroid", use_radians=True)
    c = poly.centroid
    ring = orient(shapely.affinity.translate(poly, -c.x, -c.y), 1.0).exterior
    n = max(64, int(ring.length / spacing_m))
    s = np.linspace(0.0, ring.length, n, endpoint=False)
    return shapely.get_coordinates(shapely.line_interpolate_point(ring, s))


@dataclass(frozen=True)
class CorpusShape:
    name: str
    family: str
    seed: int
    perimeter_m: float
    outline: np.ndarray  # (N, 2) metres, counter-clockwise, about the origin


def generate(family: str, seed: int, perimeter_m: float, rotation_rad: float = 0.0):
    """One outline of ``family`` (see FAMILIES), drawn from ``seed``."""
    if family not in FAMILIES:
        raise ValueError(f"unknown shape family {family!r} (known: {', '.join(FAMILIES)})")
    if not perimeter_m > 0:
        raise ValueError(f"perimeter_m: must be > 0, got {perimeter_m}")
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5B1]))
    return finish(FAMILIES[family](rng, perimeter_m), rotation_rad)


def corpus(
    n: int,
    seed: int = 0,
    families: Sequence[str] = tuple(FAMILIES),
    perimeter_range_m: tuple[float, float] = (100.0, 600.0),
) -> list[CorpusShape]:
    """``n`` shapes cycling through ``families``, perimeters log-uniform in the range."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xC0]))
    lo, hi = perimeter_range_m
    out = []
    for i in range(n):
        family = families[i % len(families)]
        perimeter = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
        shape_seed = int(rng.integers(2**31))
        rotation = float(rng.uniform(0.0, TWO_PI))
        outline = generate(family, shape_seed, perimeter, rotation)
        actual = float(shapely.LinearRing(outline).length)
        out.append(
            CorpusShape(f"{i:03d}-{family}-{actual:.0f}m", family, shape_seed, actual, outline)
        )
    return out
