"""Built-in spill outlines (world polygons, metres, counter-clockwise)."""

from __future__ import annotations

import numpy as np


def irregular_spill(
    length_m: float = 60.0,
    width_m: float = 40.0,
    center=(0.0, 0.0),
    n: int = 400,
    crease_depth: float = 0.1,
    crease_angle: float = 2.0,
    rotation: float = 0.0,
) -> np.ndarray:
    """An irregular blob about ``length_m`` x ``width_m`` with a crease (a narrow inward fold)."""
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    r = (
        1.0
        + 0.12 * np.sin(3 * th + 0.4)
        + 0.07 * np.cos(5 * th)
        - crease_depth * np.exp(-(((th - crease_angle) / 0.15) ** 2))
    )
    x, y = 0.5 * length_m * r * np.cos(th), 0.5 * width_m * r * np.sin(th)
    c, s = np.cos(rotation), np.sin(rotation)
    return np.column_stack((c * x - s * y + center[0], s * x + c * y + center[1]))


def crescent(radius_m: float = 40.0, bay_depth: float = 0.6, center=(0.0, 0.0), n: int = 300):
    """A crescent: a disc with a deep circular bay cut into one side (``bay_depth`` of the
    radius), counter-clockwise."""
    import shapely

    outer = shapely.Point(center).buffer(radius_m, quad_segs=64)
    bite = shapely.Point(
        center[0] + radius_m * (1.0 - bay_depth) + 0.55 * radius_m, center[1]
    ).buffer(0.75 * radius_m, quad_segs=64)
    shape = outer.difference(bite)
    ring = shapely.geometry.polygon.orient(shape, 1.0).exterior
    pts = np.asarray(ring.coords)[:-1]
    # resample to n points evenly along the ring
    d = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(np.vstack((pts, pts[:1])), axis=0).T))))
    s = np.linspace(0.0, d[-1], n, endpoint=False)
    closed = np.vstack((pts, pts[:1]))
    return np.column_stack((np.interp(s, d, closed[:, 0]), np.interp(s, d, closed[:, 1])))


def elongated(
    length_m: float = 160.0,
    width_m: float = 25.0,
    center=(0.0, 0.0),
    rotation: float = 0.3,
    n: int = 300,
) -> np.ndarray:
    """A long, wavy slick (a stretched, bent ellipse), counter-clockwise."""
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    x = 0.5 * length_m * np.cos(th)
    y = 0.5 * width_m * np.sin(th) * (1.0 + 0.15 * np.cos(2 * th)) + 6.0 * np.sin(x / 25.0)
    c, s = np.cos(rotation), np.sin(rotation)
    return np.column_stack((c * x - s * y + center[0], s * x + c * y + center[1]))
