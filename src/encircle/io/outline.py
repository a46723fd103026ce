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


#: beyond this distance from the origin the flat tangent plane is refused [m]: at 20 km the
#: plane's height error is r^2 / 2R = 31 m and scale errors reach a few decimetres
MAX_ORIGIN_DISTANCE_M = 20_000.0
#: an outline spanning less than this is refused [m] (no drone could plan along it)
MIN_OUTLINE_SPAN_M = 5.0


def _wrap_degrees(d: np.ndarray) -> np.ndarray:
    """Longitude differences into [-180, 180): an outline may cross the antimeridian."""
    return (d + 180.0) % 360.0 - 180.0


def _radii(origin_lat: float) -> tuple[float, float]:
    """The ellipsoid's meridian radius and the parallel's radius (prime vertical x cos) [m]."""
    phi = math.radians(origin_lat)
    s = math.sin(phi)
    r_meridian = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * s * s) ** 1.5
    r_parallel = WGS84_A / math.sqrt(1 - WGS84_E2 * s * s) * math.cos(phi)
    return r_meridian, r_parallel


def lonlat_to_enu(
    lon: ArrayLike, lat: ArrayLike, origin_lat: float, origin_lon: float
) -> np.ndarray:
    """Local tangent-plane ENU metres of WGS84 lon/lat [deg] about the origin."""
    r_meridian, r_parallel = _radii(origin_lat)
    dlon = _wrap_degrees(np.asarray(lon, dtype=float) - origin_lon)
    east = np.radians(dlon) * r_parallel
    north = np.radians(np.asarray(lat, dtype=float) - origin_lat) * r_meridian
    return np.column_stack((east, north))


def enu_to_lonlat(
    east: ArrayLike, north: ArrayLike, origin_lat: float, origin_lon: float
) -> np.ndarray:
    """The inverse of :func:`lonlat_to_enu`: ``(N, 2)`` lon, lat [deg] of ENU metres."""
    r_meridian, r_parallel = _radii(origin_lat)
    lon = origin_lon + np.degrees(np.asarray(east, dtype=float) / r_parallel)
    lat = origin_lat + np.degrees(np.asarray(north, dtype=float) / r_meridian)
    return np.column_stack((_wrap_degrees(lon), lat))


def _object(value: Any, what: str, source: str) -> dict:
    if not isinstance(value, dict):
        raise OutlineError(f"{source}: {what} must be a GeoJSON object, got {type(value).__name__}")
    return value


def _ring(value: Any, source: str, which: str) -> np.ndarray:
    """One linear ring: a list of [lon, lat] positions."""
    if not isinstance(value, list):
        raise OutlineError(f"{source}: the {which} ring must be a list of [lon, lat] positions")
    try:
        ring = np.array([[float(p[0]), float(p[1])] for p in value], dtype=float)
    except (TypeError, ValueError, IndexError, KeyError):
        raise OutlineError(f"{source}: polygon coordinates must be [lon, lat] numbers") from None
    if len(ring) < 3:
        raise OutlineError(
            f"{source}: the {which} ring has {len(ring)} position(s), a ring needs at least 3"
        )
    return ring


def _polygon_from_geojson(data: Any, source: str, notes: list[str] | None = None) -> np.ndarray:
    data = _object(data, "the file", source)
    if "type" not in data:
        raise OutlineError(f"{source}: not a GeoJSON object (no 'type')")
    kind = data["type"]
    if kind == "FeatureCollection":
        features = data.get("features")
        if not isinstance(features, list):
            raise OutlineError(f"{source}: 'features' must be a list of Features")
        polys = [
            f
            for f in features
            if isinstance(f, dict)
            and isinstance(f.get("geometry"), dict)
            and f["geometry"].get("type") in ("Polygon", "MultiPolygon")
        ]
        if len(polys) != 1:
            raise OutlineError(
                f"{source}: expected exactly one Polygon feature, found {len(polys)}"
            )
        return _polygon_from_geojson(polys[0]["geometry"], source, notes)
    if kind == "Feature":
        geometry = _object(data.get("geometry"), "a Feature's 'geometry'", source)
        return _polygon_from_geojson(geometry, source, notes)
    if kind == "MultiPolygon":
        coords = data.get("coordinates")
        if not isinstance(coords, list) or len(coords) != 1:
            found = len(coords) if isinstance(coords, list) else "no list of"
            raise OutlineError(
                f"{source}: a MultiPolygon must hold exactly one polygon, found {found}"
            )
        return _polygon_from_geojson({"type": "Polygon", "coordinates": coords[0]}, source, notes)
    if kind != "Polygon":
        raise OutlineError(f"{source}: geometry type {kind!r} is not a Polygon")
    rings = data.get("coordinates")
    if not isinstance(rings, list) or not rings:
        raise OutlineError(f"{source}: a Polygon needs coordinates (a list of rings)")
    ring = _ring(rings[0], source, "outer")
    if len(rings) > 1 and notes is not None:
        notes.append(
            f"{source}: {len(rings) - 1} interior ring(s) (holes) ignored: the spill is modelled "
            "by its outer boundary, which is what the team encircles"
        )
    return ring


def _read_csv(path: Path) -> np.ndarray:
    rows = []
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            lines = list(csv.reader(fh))
    except UnicodeDecodeError:
        raise OutlineError(
            f"{path}: not a text CSV file (expected lines of x, y in metres)"
        ) from None
    except (OSError, csv.Error) as exc:
        raise OutlineError(f"{path}: cannot read the file ({exc})") from None
    for k, row in enumerate(lines, start=1):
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


def _check_span(pts: np.ndarray, source: str, metres_file: bool) -> None:
    span = float(np.max(np.ptp(pts, axis=0))) if len(pts) else 0.0
    if span >= MIN_OUTLINE_SPAN_M:
        return
    hint = ""
    if metres_file and np.all(np.abs(pts[:, 0]) <= 180) and np.all(np.abs(pts[:, 1]) <= 90):
        hint = (
            "; the numbers look like lon/lat degrees: a CSV outline is x, y in metres, "
            "give lon/lat as GeoJSON"
        )
    raise OutlineError(
        f"{source}: the outline spans only {span:.3g} m, expected at least "
        f"{MIN_OUTLINE_SPAN_M:g} m{hint}"
    )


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
    path: str | Path,
    origin: tuple[float, float] | None = None,
    notes: list[str] | None = None,
) -> tuple[np.ndarray, tuple[float, float] | None]:
    """``(outline_enu (N, 2), origin (lat, lon) or None)`` from a .geojson/.json or .csv file.

    For GeoJSON, ``origin`` (lat, lon) defaults to the outline's centroid; CSV is already metres.
    Warnings about input that is accepted but unwise (holes ignored, an origin far from the
    outline) are appended to ``notes``.
    """
    path = Path(path)
    if path.is_dir():
        raise OutlineError(f"{path}: is a folder, expected an outline file")
    if not path.exists():
        raise OutlineError(f"{path}: no such outline file")
    suffix = path.suffix.lower()
    if suffix in (".geojson", ".json"):
        try:
            data = json.loads(path.read_bytes().decode("utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
            raise OutlineError(f"{path}: not valid JSON ({type(exc).__name__})") from None
        lonlat = _polygon_from_geojson(data, str(path), notes)
        if not np.all(np.isfinite(lonlat)):
            raise OutlineError(f"{path}: the outline has NaN or infinite coordinates")
        if np.any(np.abs(lonlat[:, 1]) > 90) or np.any(np.abs(lonlat[:, 0]) > 180):
            raise OutlineError(f"{path}: coordinates must be [lon, lat] in degrees")
        if np.ptp(lonlat[:, 0]) > 180:  # across the antimeridian: continue past 180 deg
            lonlat[:, 0] = np.where(lonlat[:, 0] < 0, lonlat[:, 0] + 360.0, lonlat[:, 0])
        if origin is None:
            c = shapely.Polygon(lonlat).centroid
            origin = (c.y, c.x) if not c.is_empty else tuple(lonlat.mean(0)[::-1])
            origin = (float(origin[0]), float(_wrap_degrees(np.array(origin[1]))))
        enu = lonlat_to_enu(lonlat[:, 0], lonlat[:, 1], origin[0], origin[1])
        enu = validate_outline(enu, str(path))
        _check_origin(enu, str(path), notes)
        _check_span(enu, str(path), metres_file=False)
        return enu, origin
    if suffix == ".csv":
        pts = validate_outline(_read_csv(path), str(path))
        _check_span(pts, str(path), metres_file=True)
        return pts, origin
    raise OutlineError(f"{path}: unknown outline format {suffix!r} (expected .geojson or .csv)")


def _check_origin(enu: np.ndarray, source: str, notes: list[str] | None) -> None:
    """The tangent plane holds near its origin: refuse an outline far from it, warn nearer."""
    distance = float(np.max(np.hypot(enu[:, 0], enu[:, 1])))
    if distance > MAX_ORIGIN_DISTANCE_M:
        raise OutlineError(
            f"{source}: the outline lies {distance / 1000:.0f} km from world.origin; the flat "
            f"local frame holds within {MAX_ORIGIN_DISTANCE_M / 1000:.0f} km (set world.origin "
            "near the spill, or leave it out to use the outline's centroid; lat/lon swapped?)"
        )
    if distance > 5000.0 and notes is not None:
        notes.append(
            f"{source}: the outline lies {distance / 1000:.1f} km from world.origin; the "
            "vehicles start near the origin"
        )
