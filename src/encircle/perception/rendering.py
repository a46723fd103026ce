"""Render the drone's camera image of the sea with the spill in it, as an image warp.

The sea surface is the plane ``Z_U = 0``; its image is the plane homography ``H`` of the camera
pose (eq. 52). A spill given as a concentration raster is warped into the image by ``H`` composed
with the raster's affine map and thresholded; one given as outline polygons is mapped by ``H``
and filled. The sea gets its colour, a texture and pixel noise; pixels above the horizon are sky.
No per-pixel Python loop.

Texture and noise come from a small bank of images drawn once from the seeded generator; each
frame picks one, so a frame costs a warp and an add, and a seeded run is still reproducible.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import cv2
import numpy as np
from pydantic import Field

from encircle.perception.camera import Camera, CameraPose
from encircle.perception.detection import Detection
from encircle.schema import Settings

SEA_BGR = (110, 70, 20)
SPILL_BGR = (30, 30, 200)
SKY_BGR = (230, 200, 170)


def horizon_mask(camera: Camera, pose: CameraPose) -> np.ndarray:
    """Boolean image, True where the pixel sees the sea (its ray meets Z = 0 in front)."""
    w, h = camera.intrinsics.width_px, camera.intrinsics.height_px
    hom = np.linalg.inv(camera.plane_homography(pose))
    if sees_only_sea(camera, pose, hom):
        return np.ones((h, w), dtype=bool)
    u = np.arange(w, dtype=np.float32)[None, :]
    v = np.arange(h, dtype=np.float32)[:, None]
    return (hom[2, 0] * u + hom[2, 1] * v + hom[2, 2]) > 1e-3


def sees_only_sea(camera: Camera, pose: CameraPose, inverse_homography=None) -> bool:
    """True when every pixel's ray meets the sea: the test of :func:`horizon_mask` is linear
    in the (pinhole) pixel, so it holds everywhere when it holds at the four corners of a box
    that holds every ray (the image, or the pinhole extent of a distorted one)."""
    (u0, v0), (u1, v1) = camera.pinhole_bounds()
    hom = inverse_homography
    if hom is None:
        hom = np.linalg.inv(camera.plane_homography(pose))
    return all(hom[2, 0] * u + hom[2, 1] * v + hom[2, 2] > 1e-3 for u in (u0, u1) for v in (v0, v1))


def clip_polygon_to_front(
    camera: Camera, pose: CameraPose, polygon_xy: np.ndarray, min_depth_m: float = 0.5
) -> np.ndarray:
    """The part of a world polygon in front of the camera (depth >= ``min_depth_m``), so that
    the homography never maps a vertex through infinity (Sutherland-Hodgman on one plane)."""
    r_cu, t_cu = camera.extrinsics(pose)
    pts = np.column_stack((polygon_xy, np.zeros(len(polygon_xy))))
    depth = (r_cu @ pts.T).T[:, 2] + t_cu[2]
    if len(pts) and bool(np.all(depth >= min_depth_m)):  # wholly in front: nothing to clip
        return np.asarray(polygon_xy, dtype=float)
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


class RenderConfig(Settings):
    """How the simulated camera makes its frames: a rendered image, or the detector's output
    computed from geometry (large evaluations), and how a rendered frame looks."""

    mode: Literal["image", "geometry"] = Field(
        "image",
        description="image: render the frame and run the detector on it; geometry: project the "
        "true boundary into the image and take its edge pixels (no image; the detector "
        "plug-in is skipped; about 10x cheaper, see perception/geometric.py)",
    )

    noise_std: float = Field(4.0, ge=0, description="pixel noise std [grey levels]")
    texture_std: float = Field(8.0, ge=0, description="sea texture std [grey levels]")
    bank_size: int = Field(
        6, ge=1, le=64, description="textures drawn once and reused (frames repeat their noise)"
    )


_LENS_TABLES: dict[tuple[str, str], tuple] = {}


def _lens_tables(camera: Camera, key: tuple[str, str]):
    """A lens's canvas size, shift and remap tables, computed once per lens (``key``: its
    intrinsics and distortion): undistorting every pixel takes about 0.25 s, and a sweep or
    the wiring test builds hundreds of missions with the same camera. The arrays are read
    only, as they are shared."""
    if key in _LENS_TABLES:
        return _LENS_TABLES[key]
    if len(_LENS_TABLES) >= 8:  # a sweep over lenses: keep memory bounded
        _LENS_TABLES.pop(next(iter(_LENS_TABLES)))
    w, h = camera.intrinsics.width_px, camera.intrinsics.height_px
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    pinhole = camera.undistort(np.column_stack((u.ravel(), v.ravel())))
    lo = np.floor(pinhole.min(axis=0)) - 1.0
    hi = np.ceil(pinhole.max(axis=0)) + 1.0
    size = (int(hi[0] - lo[0]) + 1, int(hi[1] - lo[1]) + 1)  # canvas (width, height)
    #: canvas pixel = pinhole pixel + offset, as a homography applied after H
    shift = np.array([[1.0, 0.0, -lo[0]], [0.0, 1.0, -lo[1]], [0.0, 0.0, 1.0]])
    map_x = (pinhole[:, 0] - lo[0]).reshape(h, w).astype(np.float32)
    map_y = (pinhole[:, 1] - lo[1]).reshape(h, w).astype(np.float32)
    for array in (shift, map_x, map_y):
        array.flags.writeable = False
    _LENS_TABLES[key] = size, shift, map_x, map_y
    return _LENS_TABLES[key]


class LensMap:
    """Rendering through a distorted lens: the scene is drawn as a pinhole image on a canvas
    large enough for every image pixel's ray (a barrel lens sees wider than its pinhole), then
    each image pixel takes the canvas pixel its ray goes through (computed once per camera)."""

    def __init__(self, camera: Camera) -> None:
        assert camera.distortion is not None
        key = (camera.intrinsics.model_dump_json(), camera.distortion.model_dump_json())
        self.size, self.shift, self.map_x, self.map_y = _lens_tables(camera, key)

    def image(self, canvas: np.ndarray) -> np.ndarray:
        """The image the lens makes of a pinhole canvas, resampled bilinearly (a lens blurs;
        nearest pixels left stair steps where it compresses the image)."""
        return cv2.remap(canvas, self.map_x, self.map_y, cv2.INTER_LINEAR)

    def sky(self, camera: Camera, pose: CameraPose) -> np.ndarray:
        """Boolean image, True where the pixel's ray does not meet the sea in front."""
        hom = np.linalg.inv(camera.plane_homography(pose))
        u, v = self.map_x - self.shift[0, 2], self.map_y - self.shift[1, 2]
        return (hom[2, 0] * u + hom[2, 1] * v + hom[2, 2]) <= 1e-3


class FrameRenderer:
    """Renders frames for one camera; holds the seeded bank of sea textures and noise."""

    def __init__(
        self,
        camera: Camera,
        rng: np.random.Generator | None = None,
        config: RenderConfig | None = None,
    ) -> None:
        self.camera = camera
        self.rng = rng
        self.config = config = config or RenderConfig()
        w, h = camera.intrinsics.width_px, camera.intrinsics.height_px
        self.lens = LensMap(camera) if camera.distortion is not None else None
        canvas = self.lens.size if self.lens is not None else (w, h)
        self._sea = np.empty((canvas[1], canvas[0], 3), dtype=np.uint8)
        self._sea[:] = SEA_BGR
        self._bank: list[tuple[np.ndarray, np.ndarray]] = []
        self._bank_drawn = rng is None

    def _draw_bank(self) -> None:
        """The textures and noise, drawn at the first frame (nothing else draws from this
        generator before, so the frames are those of drawing them at construction; a mission
        that never renders, in geometry mode or only built, skips the 0.2 s)."""
        self._bank_drawn = True
        rng, config = self.rng, self.config
        assert rng is not None
        noise_std, texture_std = config.noise_std, config.texture_std
        w, h = self.camera.intrinsics.width_px, self.camera.intrinsics.height_px
        for _ in range(config.bank_size):
            coarse = rng.normal(0.0, texture_std, (h // 16 + 1, w // 16 + 1)).astype(np.float32)
            texture = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)[..., None]
            noise = rng.normal(0.0, noise_std, (h, w, 3)).astype(np.float32)
            signed = np.clip(np.rint(texture + noise), -127, 127).astype(np.int16)
            # the positive and negative parts as uint8, for OpenCV's saturating add and
            # subtract: clip(img + n, 0, 255) without an int16 copy of the frame
            self._bank.append(
                (
                    np.maximum(signed, 0).astype(np.uint8),
                    np.maximum(-signed, 0).astype(np.uint8),
                )
            )

    def _base(self) -> np.ndarray:
        return self._sea.copy()

    def _hom(self, pose: CameraPose) -> np.ndarray:
        """World sea plane to the pixels drawn on (the lens's canvas when there is one)."""
        hom = self.camera.plane_homography(pose)
        return hom if self.lens is None else self.lens.shift @ hom

    def _finish(self, img: np.ndarray, pose: CameraPose) -> np.ndarray:
        if self.lens is not None:
            img = self.lens.image(img)
            if not sees_only_sea(self.camera, pose):
                img[self.lens.sky(self.camera, pose)] = SKY_BGR
        elif not sees_only_sea(self.camera, pose):
            img[~horizon_mask(self.camera, pose)] = SKY_BGR
        if not self._bank_drawn:
            self._draw_bank()
        if self._bank and self.rng is not None:
            k = int(self.rng.integers(len(self._bank)))
            up, down = self._bank[k]
            img = cv2.subtract(cv2.add(img, up), down)
        return img

    def render_field(
        self,
        pose: CameraPose,
        concentration: np.ndarray,
        grid_to_world: np.ndarray,
        threshold: float,
    ) -> np.ndarray:
        """BGR image with the spill red where the concentration exceeds ``threshold``.

        ``concentration`` is a raster (rows = y), ``grid_to_world`` the 3 x 3 map from its
        (column, row, 1) to world (x, y, 1); the raster is warped by ``H G`` (bilinear), then
        thresholded, so the boundary falls between pixels where the iso-contour does.
        """
        w, h = self._sea.shape[1], self._sea.shape[0]
        warp = self._hom(pose) @ grid_to_world
        seen = cv2.warpPerspective(
            np.ascontiguousarray(concentration, dtype=np.float32),
            warp,
            (w, h),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0.0,
        )
        img = self._base()
        img[seen > threshold] = SPILL_BGR
        return self._finish(img, pose)

    def render_polygons(self, pose: CameraPose, polygons: list[np.ndarray]) -> np.ndarray:
        """BGR image with spill ``polygons`` (world, metres) filled red."""
        img = self._base()
        hom = self._hom(pose)
        for poly in polygons:
            front = clip_polygon_to_front(self.camera, pose, np.asarray(poly, dtype=float))
            if len(front) < 3:
                continue
            pix = cv2.perspectiveTransform(front[None].astype(np.float64), hom)[0]
            pix = np.clip(pix, -1e5, 1e5)
            cv2.fillPoly(img, [np.round(pix * 16).astype(np.int32)], SPILL_BGR, cv2.LINE_8, shift=4)
        return self._finish(img, pose)


def render_polygons(
    camera: Camera,
    pose: CameraPose,
    polygons: list[np.ndarray],
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """One frame of spill ``polygons`` (a one-off :class:`FrameRenderer`)."""
    return FrameRenderer(camera, rng, RenderConfig(bank_size=1)).render_polygons(pose, polygons)


#: ``filter(image, t, camera, true_pose) -> image``: something that spoils a frame (faults)
FrameFilter = Callable[[np.ndarray, float, Camera, CameraPose], np.ndarray]
#: ``filter(polygons, t, camera, true_pose) -> polygons or None``: the same, for geometry mode
#: (None: nothing detected, e.g. a detection dropout)
SceneFilter = Callable[[list, float, Camera, CameraPose], list | None]


class CameraSensor:
    """The simulated camera: a frame of the spill field from the drone's true pose, then the
    frame filters (a hook: faults spoil frames through it); or, in geometry mode, the
    detector's output computed from the true boundary and the scene filters. Frames are made
    only when asked for (the planner's rate, and the figures)."""

    def __init__(
        self,
        camera: Camera,
        rng: np.random.Generator,
        config: RenderConfig | None = None,
        min_area_px: int = 30,
    ) -> None:
        self.camera = camera
        self.config = config or RenderConfig()
        self.renderer = FrameRenderer(camera, rng, self.config)
        self.min_area_px = min_area_px
        self.filters: list[FrameFilter] = []
        self.scene_filters: list[SceneFilter] = []

    @property
    def geometric(self) -> bool:
        return self.config.mode == "geometry"

    def capture(self, true_pose: CameraPose, t: float, boundaries: list[np.ndarray]) -> np.ndarray:
        """A frame of the spill (its edge's rings, filled red) from the drone's true pose."""
        frame = self.renderer.render_polygons(true_pose, boundaries)
        for spoil in self.filters:
            frame = spoil(frame, t, self.camera, true_pose)
        return frame

    def detect_geometric(
        self, true_pose: CameraPose, t: float, boundaries: list[np.ndarray]
    ) -> Detection:
        from encircle.perception.geometric import geometric_detection

        scene: list | None = list(boundaries)
        for spoil in self.scene_filters:
            scene = spoil(scene, t, self.camera, true_pose) if scene is not None else None
        if not scene:
            return Detection.empty()
        return geometric_detection(self.camera, true_pose, scene, self.min_area_px)
