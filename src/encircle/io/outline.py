"""Spill outlines from files: a GeoJSON polygon in lon/lat, or a CSV of x, y in metres.

GeoJSON coordinates (WGS84 lon, lat) are converted to the local ENU frame about an origin
(``world.origin``, by default the outline's centroid) on the local tangent plane, with the
ellipsoid's meridian and prime-vertical radii at the origin: over a few kilometres the error is
below a centimetre. Outlines are checked: at least 3 distinct points, finite, a simple (not
self-intersecting) ring, and a Polygon (a Feature or a FeatureCollection holding exactly one).
Every problem is an :class:`OutlineError` that names the file and what is wrong.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike

from encircle.errors import OutlineError

WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


def lonlat_to_enu(
    lon: ArrayLike, lat: ArrayLike, origin_lat: float, origin_lon: float
) -> np.ndarray:
    """Local tangent-plane ENU metres of WGS84 lon/lat [deg] about the origin."""
    phi = math.radians(origin_lat)
    s = math.sin(phi)
    r_meridian = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * s * s) ** 1.5
    r_normal = WGS84_A / math.sqrt(1 - WGS84_E2 * s * s)
    east = np.radians(np.asarray(lon, dtype=float) - origin_lon) * r_normal * math.cos(phi)
    north = np.radians(np.asarray(lat, dtype=float) - origin_lat) * r_meridian
    return np.column_stack((east, north))


def _polygon_from_geojson(data: Any, source: str) -> np.ndarray:
    if not isinstance(data, dict) or "type" not in data:
        raise OutlineError(f"{source}: not a GeoJSON object (no 'type')")
    kind = data["type"]
    if kind == "FeatureCollection":
        features = data.get("features") or []
        polys = [
            f
            for f in features
            if isinstance(f, dict)
            and (f.get("geometry") or {}).get("type") in ("Polygon", "MultiPolygon")
        ]
        if len(polys) != 1:
            raise OutlineError(
                f"{source}: expected exactly one Polygon feature, found {len(polys)}"
            )
        return _polygon_from_geojson(polys[0]["geometry"], source)
    if kind == "Feature":
        return _polygon_from_geojson(data.get("geometry") or {"type": None}, source)
    if kind == "MultiPolygon":
        coords = data.get("coordinates") or []
        if len(coords) != 1:
            raise OutlineError(
                f"{source}: a MultiPolygon must hold exactly one polygon, found {len(coords)}"
            )
        return _polygon_from_geojson({"type": "Polygon", "coordinates": coords[0]}, source)
    if kind != "Polygon":
        raise OutlineError(f"{source}: geometry type {kind!r} is not a Polygon")
    rings = data.get("coordinates")
    if not isinstance(rings, list) or not rings:
        raise OutlineError(f"{source}: a Polygon needs coordinates")
    try:
        ring = np.array([[float(p[0]), float(p[1])] for p in rings[0]])
    except (TypeError, ValueError, IndexError):
        raise OutlineError(f"{source}: polygon coordinates must be [lon, lat] numbers") from None
    return ring


def _read_csv(path: Path) -> np.ndarray:
    rows = []
    with path.open(newline="") as fh:
        for k, row in enumerate(csv.reader(fh), start=1):
            cells = [c.strip() for c in row if c.strip()]
            if not cells or cells[0].startswith("#"):
                continue
            try:
                rows.append((float(cells[0]), float(cells[1])))
            except (ValueError, IndexError):
                if not rows and k == 1:  # a header line
                    continue
                raise OutlineError(f"{path}: line {k}: expected two numbers x, y [m]") from None
    return np.array(rows, dtype=float).reshape(-1, 2)


def validate_outline(points: np.ndarray, source: str) -> np.ndarray:
    """A checked outline (N, 2), counter-clockwise, without a repeated closing point."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(pts)):
        raise OutlineError(f"{source}: the outline has NaN or infinite coordinates")
    if len(pts) > 1 and np.allclose(pts[0], pts[-1]):
        pts = pts[:-1]
    if len(np.unique(pts, axis=0)) < 3:
        raise OutlineError(
            f"{source}: an outline needs at least 3 distinct points, got "
            f"{len(np.unique(pts, axis=0))}"
        )
    ring = shapely.LinearRing(pts)
    if not ring.is_simple:
        raise OutlineError(f"{source}: the outline intersects itself")
    poly = shapely.Polygon(ring)
    if poly.area <= 0:
        raise OutlineError(f"{source}: the outline encloses no area")
    if not ring.is_ccw:
        pts = pts[::-1].copy()
    return pts


def read_outline(
    path: str | Path, origin: tuple[float, float] | None = None
) -> tuple[np.ndarray, tuple[float, float] | None]:
    """``(outline_enu (N, 2), origin (lat, lon) or None)`` from a .geojson/.json or .csv file.

    For GeoJSON, ``origin`` (lat, lon) defaults to the outline's centroid; CSV is already metres.
    """
    path = Path(path)
    if not path.exists():
        raise OutlineError(f"{path}: no such outline file")
    suffix = path.suffix.lower()
    if suffix in (".geojson", ".json"):
        try:
            data = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise OutlineError(f"{path}: not valid JSON ({exc})") from None
        lonlat = _polygon_from_geojson(data, str(path))
        if not np.all(np.isfinite(lonlat)):
            raise OutlineError(f"{path}: the outline has NaN or infinite coordinates")
        if np.any(np.abs(lonlat[:, 1]) > 90) or np.any(np.abs(lonlat[:, 0]) > 180):
            raise OutlineError(f"{path}: coordinates must be [lon, lat] in degrees")
        if origin is None:
            c = shapely.Polygon(lonlat).centroid if len(lonlat) >= 3 else None
            origin = (c.y, c.x) if c is not None and not c.is_empty else tuple(lonlat.mean(0)[::-1])
        enu = lonlat_to_enu(lonlat[:, 0], lonlat[:, 1], origin[0], origin[1])
        return validate_outline(enu, str(path)), origin
    if suffix == ".csv":
        return validate_outline(_read_csv(path), str(path)), origin
    raise OutlineError(f"{path}: unknown outline format {suffix!r} (expected .geojson or .csv)")
