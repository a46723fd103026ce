"""Render the drone's camera image of the sea with a spill outline in it (an image warp).

The sea surface is the plane ``Z_U = 0``; its image is the plane homography ``H`` of the camera
pose (eq. 52). A spill outline (world polygon) is mapped by ``H`` and filled by OpenCV, the sea
gets its colour, a texture and pixel noise. Pixels above the horizon are sky. No per-pixel
Python loop.
"""

from __future__ import annotations

import cv2
import numpy as np

from encircle.perception.camera import Camera, CameraPose

SEA_BGR = (110, 70, 20)
SPILL_BGR = (30, 30, 200)
SKY_BGR = (230, 200, 170)


def horizon_mask(camera: Camera, pose: CameraPose) -> np.ndarray:
    """Boolean image, True where the pixel sees the sea (its ray meets Z = 0 in front)."""
    w, h = camera.intrinsics.width_px, camera.intrinsics.height_px
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    hom = np.linalg.inv(camera.plane_homography(pose))
    inv_depth = hom[2, 0] * u + hom[2, 1] * v + hom[2, 2]
    return inv_depth > 1e-3


def clip_polygon_to_front(
    camera: Camera, pose: CameraPose, polygon_xy: np.ndarray, min_depth_m: float = 0.5
) -> np.ndarray:
    """The part of a world polygon in front of the camera (depth >= ``min_depth_m``), so that
    the homography never maps a vertex through infinity (Sutherland-Hodgman on one plane)."""
    r_cu, t_cu = camera.extrinsics(pose)
    pts = np.column_stack((polygon_xy, np.zeros(len(polygon_xy))))
    depth = (r_cu @ pts.T).T[:, 2] + t_cu[2]
    out = []
    n = len(pts)
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        da, db = depth[i] - min_depth_m, depth[(i + 1) % n] - min_depth_m
        if da >= 0:
            out.append(a)
        if (da >= 0) != (db >= 0):
            s = da / (da - db)
            out.append(a + s * (b - a))
    return np.array(out)[:, :2] if out else np.zeros((0, 2))


def render_polygons(
    camera: Camera,
    pose: CameraPose,
    polygons: list[np.ndarray],
    rng: np.random.Generator | None = None,
    noise_std: float = 4.0,
) -> np.ndarray:
    """BGR image (H, W, 3) of the sea seen from ``pose`` with spill ``polygons`` (world, metres)."""
    w, h = camera.intrinsics.width_px, camera.intrinsics.height_px
    img = np.empty((h, w, 3), dtype=np.uint8)
    img[:] = SEA_BGR
    if rng is not None:  # a low-frequency texture of the sea, then pixel noise
        texture = rng.normal(0.0, 8.0, (h // 16 + 1, w // 16 + 1)).astype(np.float32)
        texture = cv2.resize(texture, (w, h), interpolation=cv2.INTER_CUBIC)
        img = np.clip(img.astype(np.float32) + texture[..., None], 0, 255).astype(np.uint8)
    hom = camera.plane_homography(pose)
    for poly in polygons:
        front = clip_polygon_to_front(camera, pose, np.asarray(poly, dtype=float))
        if len(front) < 3:
            continue
        pix = cv2.perspectiveTransform(front[None].astype(np.float64), hom)[0]
        pix = np.clip(pix, -1e5, 1e5)
        cv2.fillPoly(img, [np.round(pix * 16).astype(np.int32)], SPILL_BGR, cv2.LINE_8, shift=4)
    img[~horizon_mask(camera, pose)] = SKY_BGR
    if rng is not None and noise_std > 0:
        noise = rng.normal(0.0, noise_std, img.shape).astype(np.float32)
        img = np.clip(img.astype(np.float32) + noise, 0, 255).astype(np.uint8)
    return img
