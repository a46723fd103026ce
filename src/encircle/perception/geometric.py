"""The detector's output computed from geometry (``camera.render: geometry``), no image.

For large evaluations: instead of rendering a frame and running the detector on it, the true
boundary (and any false red patch) is clipped to the camera's ground footprint (the image's
border cast on the sea by eq. 52), projected into the image with the same camera model
(eqs. 49-51, distortion included), and its edge is sampled pixel by pixel on the integer grid,
as Canny marks a binary mask's edge: the same field-of-view clipping, the same quantisation,
the image border excluded, regions below the minimum area dropped. The result is a
:class:`Detection` like the image detector's, at a fraction of the cost.
"""

from __future__ import annotations

import numpy as np
import shapely
import shapely.errors

from encircle.perception.camera import Camera, CameraPose
from encircle.perception.detection import Detection


def ground_footprint(camera: Camera, pose: CameraPose, max_range_m: float) -> shapely.Polygon:
    """The sea the image sees: its border cast on ``Z = 0``, cut at ``max_range_m``."""
    w, h = camera.intrinsics.width_px, camera.intrinsics.height_px
    # a pinhole maps the border's straight chords to straight lines on the sea; through a
    # distorted lens they bow, so the border is sampled every 4 px (bowing well under a pixel)
    n = 24 if camera.distortion is None else max(24, w // 4)
    edge = np.concatenate(
        (
            np.column_stack((np.linspace(0, w - 1, n), np.zeros(n))),
            np.column_stack((np.full(n, w - 1), np.linspace(0, h - 1, n))),
            np.column_stack((np.linspace(w - 1, 0, n), np.full(n, h - 1))),
            np.column_stack((np.zeros(n), np.linspace(h - 1, 0, n))),
        )
    )
    pts, keep = camera.pixel_to_plane(edge, pose, max_range_m)
    if keep.all():
        return shapely.Polygon(pts).buffer(0)
    # part of the border looks beyond the range (or at the sky): cut the footprint there
    inside, _ = camera.pixel_to_plane(edge, pose, 1e9)
    footprint = shapely.Polygon(inside).buffer(0) if len(inside) >= 3 else shapely.Polygon()
    centre = np.asarray(pose.position[:2], dtype=float)
    return footprint.intersection(shapely.Point(centre).buffer(max_range_m, quad_segs=32))


def _edge_pixels(ring: np.ndarray, w: int, h: int) -> np.ndarray:
    """Integer pixels along a closed pixel-space ring, one per unit step, without the parts
    that run along the image border (the frame's edge is not the spill's)."""
    a, b = ring, np.roll(ring, -1, axis=0)
    on_border = np.zeros(len(a), dtype=bool)
    for axis, limit in ((0, 0.0), (0, w - 1.0), (1, 0.0), (1, h - 1.0)):
        on_border |= (np.abs(a[:, axis] - limit) < 0.75) & (np.abs(b[:, axis] - limit) < 0.75)
    a, b = a[~on_border], b[~on_border]
    if len(a) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    steps = np.maximum(1, np.ceil(np.max(np.abs(b - a), axis=1)).astype(int))
    seg = np.repeat(np.arange(len(a)), steps)
    frac = (np.arange(steps.sum()) - np.repeat(np.cumsum(steps) - steps, steps)) / steps[seg]
    pix = np.rint(a[seg] + frac[:, None] * (b[seg] - a[seg])).astype(np.int64)
    inside = (pix[:, 0] > 0) & (pix[:, 0] < w - 1) & (pix[:, 1] > 0) & (pix[:, 1] < h - 1)
    return pix[inside]


def geometric_detection(
    camera: Camera,
    pose: CameraPose,
    polygons: list[np.ndarray],
    min_area_px: int = 30,
    max_range_m: float = 400.0,
) -> Detection:
    """What the red-threshold detector finds in the frame of ``pose``, from world polygons."""
    footprint = ground_footprint(camera, pose, max_range_m)
    if footprint.is_empty:
        return Detection.empty()
    w, h = camera.intrinsics.width_px, camera.intrinsics.height_px
    seen = []
    for poly in polygons:
        if len(poly) < 3:
            continue
        shape = shapely.Polygon(poly)
        part = (shape if shape.is_valid else shape.buffer(0)).intersection(footprint)
        seen += [g for g in getattr(part, "geoms", [part]) if isinstance(g, shapely.Polygon)]
    regions, pixels = [], []
    for part in seen:
        if part.is_empty:
            continue
        ring = np.asarray(part.exterior.coords)[:-1]
        pix, front = camera.world_to_pixel(np.column_stack((ring, np.zeros(len(ring)))), pose)
        if not front.all() or not np.all(np.isfinite(pix)):
            continue
        pix = np.clip(pix, 0.0, [w - 1.0, h - 1.0])
        region = shapely.Polygon(pix)
        if not region.is_valid:
            # through a distorted lens the footprint's straight chords bow past the image's
            # border; clipped back onto it, the ring can touch itself there
            region = shapely.make_valid(region)
        if region.area < max(min_area_px, 1):
            continue
        regions.append(region)
        pixels.append(_edge_pixels(pix, w, h))
    if not regions:
        return Detection.empty()
    try:
        union = shapely.union_all(regions)
    except shapely.errors.GEOSException:  # nearly coincident edges: snap to a 1e-3 px grid
        union = shapely.union_all([shapely.make_valid(r) for r in regions], grid_size=1e-3)
    c = union.centroid
    edge = np.concatenate(pixels)
    keys = np.unique(edge[:, 1] * w + edge[:, 0])  # one of each pixel, in row order as Canny's
    pixels_xy = np.column_stack((keys % w, keys // w)).astype(float)
    return Detection(pixels_xy, np.array([c.x, c.y]), round(union.area), len(regions))
