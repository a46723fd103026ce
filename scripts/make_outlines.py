"""Write the outlines shipped in src/encircle/data/outlines (run once; the files are data).

    python scripts/make_outlines.py

- ``particle_slick.csv``: the concave hull of 4,000 particles released from a 30 m patch and
  spread for an hour by a random walk (K = 0.05 m^2/s) in a sheared current, stragglers left
  out, as an oil-spill model's output looks (straight runs and zig-zags); metres.
- ``lisbon_crescent.geojson``: a crescent with a deep bay at Doca dos Olivais, Lisbon (the
  lab's Gazebo world, 38.7658 N 9.0928 W), in lon/lat.
- ``tanker_streak.geojson``: a long, thin streak left by a moving source, bent by the tide,
  off Sines, Portugal, in lon/lat.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import shapely

OUT = Path(__file__).resolve().parent.parent / "src" / "encircle" / "data" / "outlines"
WGS84_A, WGS84_E2 = 6378137.0, 6.69437999014e-3


def to_lonlat(xy: np.ndarray, lat0: float, lon0: float) -> np.ndarray:
    phi = math.radians(lat0)
    s = math.sin(phi)
    r_m = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * s * s) ** 1.5
    r_n = WGS84_A / math.sqrt(1 - WGS84_E2 * s * s)
    return np.column_stack(
        (lon0 + np.degrees(xy[:, 0] / (r_n * math.cos(phi))), lat0 + np.degrees(xy[:, 1] / r_m))
    )


def write_geojson(path: Path, xy: np.ndarray, lat0: float, lon0: float, name: str) -> None:
    ll = to_lonlat(xy, lat0, lon0)
    ring = [[round(float(a), 8), round(float(b), 8)] for a, b in np.vstack((ll, ll[:1]))]
    feature = {
        "type": "Feature",
        "properties": {"name": name},
        "geometry": {"type": "Polygon", "coordinates": [ring]},
    }
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}, indent=1))


def particle_slick() -> np.ndarray:
    rng = np.random.default_rng(2024)
    p = rng.normal(0.0, 10.0, (4000, 2))
    dt, k = 10.0, 0.05
    for _ in range(360):
        shear = 0.0006 * p[:, 1]  # the current grows northwards
        p[:, 0] += (0.02 + shear) * dt
        p += rng.normal(0.0, math.sqrt(2 * k * dt), p.shape)
    from scipy.spatial import cKDTree

    d, _ = cKDTree(p).query(p, k=11)
    dense = p[d[:, -1] <= np.percentile(d[:, -1], 97)]  # the stragglers are not the slick
    hull = shapely.concave_hull(shapely.MultiPoint(dense), ratio=0.15)
    hull = hull.buffer(2.0).buffer(-2.0)  # the slick's edge is not sharper than a few metres
    ring = np.asarray(shapely.geometry.polygon.orient(hull, 1.0).exterior.coords)[:-1]
    return ring - ring.mean(axis=0)


def crescent() -> np.ndarray:
    disc = shapely.Point(0, 0).buffer(45.0, quad_segs=64)
    bite = shapely.Point(38.0, 12.0).buffer(33.0, quad_segs=64)
    shape = disc.difference(bite).buffer(4.0).buffer(-8.0).buffer(4.0)
    return np.asarray(shapely.geometry.polygon.orient(shape, 1.0).exterior.coords)[:-1]


def streak() -> np.ndarray:
    s = np.linspace(0.0, 1.0, 200)
    centre = np.column_stack((260.0 * s, 30.0 * np.sin(2.2 * s) + 12.0 * s * s))
    width = 6.0 + 16.0 * s  # widens with age
    line = shapely.LineString(centre)
    shape = line.buffer(1.0, cap_style="round")
    for c, w in zip(centre[::10], width[::10], strict=True):
        shape = shape.union(shapely.Point(c).buffer(w, quad_segs=16))
    shape = shape.buffer(3.0).buffer(-3.0)
    ring = np.asarray(shapely.geometry.polygon.orient(shape, 1.0).exterior.coords)[:-1]
    return ring - ring.mean(axis=0)


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    slick = particle_slick()
    (OUT / "particle_slick.csv").write_text(
        "x,y\n" + "\n".join(f"{x:.3f},{y:.3f}" for x, y in slick) + "\n"
    )
    write_geojson(OUT / "lisbon_crescent.geojson", crescent(), 38.7658, -9.0928, "crescent")
    write_geojson(OUT / "tanker_streak.geojson", streak(), 37.90, -8.95, "streak")
    for f in sorted(OUT.iterdir()):
        print(f.name, f.stat().st_size)


if __name__ == "__main__":
    main()
