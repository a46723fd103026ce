"""Pinhole camera fixed to the quadrotor, and the sea-surface plane (paper sec. 6.1, eqs. 49-52).

Frames: world {U} is ENU; body {B} is x forward, y left, z up; the camera {C} is the optical
frame (z along the optical axis, x to the right of the image, y down the image). The mount puts
the camera ``offset_m`` from the centre of mass (21 mm below it) with its optical axis along body
x pitched by ``pitch_deg`` (-45: down, looking ahead).

``Omega = K [R_CU | T_CU]`` (eqs. 49-51) maps world points to pixels; for points on the sea,
``Z_U = 0``, its columns 1, 2 and 4 form the plane homography ``H`` and a pixel maps back with
``H^-1`` (eq. 52). ``H^-1 [x, y, 1]`` equals ``[X, Y, 1] / lambda`` with ``lambda`` the point's
depth along the optical axis, so a pixel whose third component is not positive looks at the sky (its
ray meets the plane behind the camera, or never): it is dropped, never turned into a far point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import Field

from encircle.geometry.frames import rot_zyx
from encircle.schema import Settings


class Intrinsics(Settings):
    """Pinhole intrinsics (eq. 49): image size, focal lengths and principal point in pixels."""

    width_px: int = Field(gt=0, le=20000, description="image width [px]")
    height_px: int = Field(gt=0, le=20000, description="image height [px]")
    fx: float = Field(gt=0, description="f_d s_x [px]")
    fy: float = Field(gt=0, description="f_d s_y [px]")
    cx: float = Field(allow_inf_nan=False, description="principal point, column [px]")
    cy: float = Field(allow_inf_nan=False, description="principal point, row [px]")

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


class Mount(Settings):
    """Fixed camera mount on the body (eq. 50): position in {B} and pitch of the optical axis."""

    offset_m: tuple[float, float, float] = Field(
        description="camera position in the body frame [m] (x forward, y left, z up)"
    )
    pitch_deg: float = Field(
        ge=-90, le=90, description="optical-axis pitch [deg] (negative: down, looking ahead)"
    )

    def body_from_camera(self, tilt_deg: float = 0.0) -> np.ndarray:
        """Rotation ``{}^B_C R``: its columns are the camera axes expressed in {B}; ``tilt_deg``
        is a gimbal's tilt added to the mount's pitch (negative: further down)."""
        p = math.radians(self.pitch_deg + tilt_deg)
        z_c = np.array([math.cos(p), 0.0, math.sin(p)])  # optical axis
        x_c = np.array([0.0, -1.0, 0.0])  # image right = body right
        y_c = np.cross(z_c, x_c)  # image down
        return np.column_stack((x_c, y_c, z_c))


class Distortion(Settings):
    """Lens distortion, Brown-Conrady as OpenCV writes it (``plumb_bob``): radial ``k1, k2, k3``
    and tangential ``p1, p2`` on normalised image coordinates. All zero: the paper's pinhole."""

    k1: float = Field(0.0, ge=-2, le=2, description="radial, r^2 term [-]")
    k2: float = Field(0.0, ge=-2, le=2, description="radial, r^4 term [-]")
    p1: float = Field(0.0, ge=-0.1, le=0.1, description="tangential [-]")
    p2: float = Field(0.0, ge=-0.1, le=0.1, description="tangential [-]")
    k3: float = Field(0.0, ge=-2, le=2, description="radial, r^6 term [-]")

    def coefficients(self) -> np.ndarray:
        """``[k1, k2, p1, p2, k3]``, OpenCV's order."""
        return np.array([self.k1, self.k2, self.p1, self.p2, self.k3])

    @property
    def none(self) -> bool:
        return not np.any(self.coefficients())


class CameraConfig(Settings):
    """A camera: intrinsics, mount and lens (defaults: the paper's camera, ``vehicles/params``)."""

    intrinsics: Intrinsics = Field(default_factory=lambda: _paper().intrinsics)
    mount: Mount = Field(default_factory=lambda: _paper().mount)
    distortion: Distortion | None = Field(
        None,
        description="the lens's distortion, as calibrated (the planner undistorts pixels with it "
        "and the simulated lens has it); null: the navigation profile's lens (ideal: a pinhole)",
    )


def _paper() -> CameraConfig:
    from encircle.vehicles.params.paper_camera import PAPER_CAMERA

    return PAPER_CAMERA


@dataclass(frozen=True)
class CameraPose:
    """The drone's pose from its navigation system: ENU position [m], Z-Y-X attitude [rad]."""

    position: tuple[float, float, float]
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    #: the camera's gimbal tilt on its mount [deg] (negative: further down; 0: the mount's
    #: pitch, as the paper's fixed camera): the gimbal's own reading, as the drone knows it
    gimbal_tilt_deg: float = 0.0


def drone_camera(config: CameraConfig, navigation: str = "ideal") -> Camera:
    """The calibrated camera of a scenario's drone: its lens from ``config``, or, when that is
    null, the navigation profile's (``simulation.navigation``)."""
    from encircle.vehicles.sensors import PROFILES

    k1, k2, p1, p2 = PROFILES[navigation].lens_distortion
    return Camera.from_config(config, Distortion(k1=k1, k2=k2, p1=p1, p2=p2))


def _monotonic_radius(lens: Distortion, limit: float = 4.0) -> float:
    """The normalised radius up to which ``r (1 + k1 r^2 + k2 r^4 + k3 r^6)`` grows (the radial
    model is one-to-one there); ``limit`` when it grows all the way."""
    r = np.linspace(0.0, limit, 4001)
    r2 = r * r
    grows = 1.0 + r2 * (3 * lens.k1 + r2 * (5 * lens.k2 + r2 * 7 * lens.k3)) > 0
    bad = np.flatnonzero(~grows)
    return float(r[bad[0] - 1]) if len(bad) else limit


class Camera:
    """The pinhole camera of eqs. 49-52 on its mount (default: the paper's camera)."""

    def __init__(
        self,
        intrinsics: Intrinsics | None = None,
        mount: Mount | None = None,
        distortion: Distortion | None = None,
    ) -> None:
        paper = _paper()
        self.intrinsics = intrinsics if intrinsics is not None else paper.intrinsics
        self.mount = mount if mount is not None else paper.mount
        self.distortion = distortion if distortion is not None and not distortion.none else None
        self._max_radius = _monotonic_radius(self.distortion) if self.distortion else math.inf
        self._bounds: tuple[tuple[float, float], tuple[float, float]] | None = None

    @classmethod
    def from_config(cls, config: CameraConfig, distortion: Distortion | None = None) -> Camera:
        """The camera of ``config``; ``distortion`` stands in when its lens is left null."""
        lens = config.distortion if config.distortion is not None else distortion
        return cls(config.intrinsics, config.mount, lens)

    # -- the lens: pinhole pixels <-> the pixels of the distorted image ---------------------
    def distort(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where pinhole pixels ``(N, 2)`` land in the image the lens makes, and a mask of those
        within the radius where the model is one-to-one (beyond it a barrel lens's polynomial
        folds back: such a point is not in view)."""
        pix = np.asarray(pixels, dtype=float).reshape(-1, 2)
        if self.distortion is None:
            return pix, np.isfinite(pix).all(axis=1)
        k1, k2, p1, p2, k3 = self.distortion.coefficients()
        i = self.intrinsics
        x, y = (pix[:, 0] - i.cx) / i.fx, (pix[:, 1] - i.cy) / i.fy
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        ok = np.isfinite(r2) & (r2 <= self._max_radius**2)
        return np.column_stack((i.fx * xd + i.cx, i.fy * yd + i.cy)), ok

    def pinhole_bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """A box of pinhole pixels that holds every image pixel's ray: the image itself, or,
        through a distorted lens, the extent of its undistorted border (a barrel lens sees
        wider than its pinhole)."""
        if self._bounds is None:
            w, h = self.intrinsics.width_px - 1.0, self.intrinsics.height_px - 1.0
            if self.distortion is None:
                self._bounds = ((0.0, 0.0), (w, h))
            else:
                e = np.linspace(0.0, 1.0, 33)
                border = np.vstack(
                    [
                        np.column_stack((e * w, np.zeros_like(e))),
                        np.column_stack((e * w, np.full_like(e, h))),
                        np.column_stack((np.zeros_like(e), e * h)),
                        np.column_stack((np.full_like(e, w), e * h)),
                    ]
                )
                p = self.undistort(border)
                lo, hi = p.min(axis=0) - 1.0, p.max(axis=0) + 1.0
                self._bounds = ((float(lo[0]), float(lo[1])), (float(hi[0]), float(hi[1])))
        return self._bounds

    def undistort(self, pixels: np.ndarray) -> np.ndarray:
        """Pinhole pixels of image pixels ``(N, 2)``: the inverse of :meth:`distort`, solved
        iteratively (OpenCV's undistortPointsIter, to 1e-10 of a normalised coordinate)."""
        pix = np.asarray(pixels, dtype=float).reshape(-1, 2)
        if self.distortion is None or len(pix) == 0:
            return pix
        k = self.intrinsics.matrix()
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
        out = cv2.undistortPointsIter(
            np.ascontiguousarray(pix[:, None, :]),
            k,
            self.distortion.coefficients(),
            np.eye(3),
            k,
            criteria,
        )
        return out.reshape(-1, 2)

    def extrinsics(self, pose: CameraPose) -> tuple[np.ndarray, np.ndarray]:
        """``(R_CU, T_CU)``: world to camera, ``x_C = R_CU x_U + T_CU`` (eq. 50)."""
        r_ub = rot_zyx(pose.roll, pose.pitch, pose.yaw)
        r_bc = self.mount.body_from_camera(pose.gimbal_tilt_deg)
        r_uc = r_ub @ r_bc
        cam_u = np.asarray(pose.position, dtype=float) + r_ub @ np.asarray(self.mount.offset_m)
        r_cu = r_uc.T
        return r_cu, -r_cu @ cam_u

    def projection_matrix(self, pose: CameraPose) -> np.ndarray:
        """``Omega = K [R_CU | T_CU]`` (eq. 51), 3 x 4."""
        r_cu, t_cu = self.extrinsics(pose)
        return self.intrinsics.matrix() @ np.column_stack((r_cu, t_cu))

    def plane_homography(self, pose: CameraPose) -> np.ndarray:
        """``H`` with ``lambda [x, y, 1] = H [X, Y, 1]`` for points on ``Z_U = 0`` (eq. 52)."""
        omega = self.projection_matrix(pose)
        return omega[:, [0, 1, 3]]

    def world_to_pixel(self, points, pose: CameraPose) -> tuple[np.ndarray, np.ndarray]:
        """Pixels ``(N, 2)`` of world points ``(N, 3)`` and a mask of those in front of the camera.

        The mask says nothing of the image bounds; see :meth:`in_image`.
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        h = self.projection_matrix(pose) @ np.column_stack((pts, np.ones(len(pts)))).T
        depth = h[2]
        front = depth > 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            pix = (h[:2] / np.where(front, depth, np.nan)).T
        if self.distortion is not None:
            with np.errstate(over="ignore", invalid="ignore"):
                pix, one_to_one = self.distort(pix)
            front &= one_to_one
        return pix, front

    def in_image(self, pixels) -> np.ndarray:
        pix = np.atleast_2d(np.asarray(pixels, dtype=float))
        w, h = self.intrinsics.width_px, self.intrinsics.height_px
        return (
            np.isfinite(pix).all(axis=1)
            & (pix[:, 0] >= 0)
            & (pix[:, 0] <= w - 1)
            & (pix[:, 1] >= 0)
            & (pix[:, 1] <= h - 1)
        )

    def pixel_to_plane(
        self, pixels, pose: CameraPose, max_range_m: float = 1000.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Sea-surface points ``(M, 2)`` of pixels ``(N, 2)`` by eq. 52, and the kept-pixel mask.

        A pixel is kept when its ray meets ``Z_U = 0`` in front of the camera within
        ``max_range_m`` of it; pixels at or above the horizon, and non-finite ones, are dropped.
        """
        pix = np.atleast_2d(np.asarray(pixels, dtype=float)).reshape(-1, 2)
        with np.errstate(over="ignore", invalid="ignore"):
            h = self.plane_homography(pose)
        try:
            h_inv = np.linalg.inv(h)
        except np.linalg.LinAlgError:  # the camera centre lies on the plane
            return np.zeros((0, 2)), np.zeros(len(pix), dtype=bool)
        if not np.all(np.isfinite(h_inv)):
            return np.zeros((0, 2)), np.zeros(len(pix), dtype=bool)
        finite = np.isfinite(pix).all(axis=1)
        if self.distortion is not None:  # the calibrated lens first, then eq. 52
            pix = np.where(finite[:, None], pix, 0.0)
            pix = self.undistort(pix)
            finite &= np.isfinite(pix).all(axis=1)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            hom = (
                h_inv @ np.column_stack((np.where(finite[:, None], pix, 0.0), np.ones(len(pix)))).T
            )
            inv_depth = hom[2]
            keep = finite & (inv_depth > 1.0 / max_range_m)
            xy = hom[:2] / np.where(keep, inv_depth, 1.0)
        keep &= np.isfinite(xy).all(axis=0)  # a pixel far outside the image can overflow
        return xy[:, keep].T, keep

    def ground_footprint(self, pose: CameraPose, per_side: int = 9) -> np.ndarray:
        """Sea-surface points of the image border (``per_side`` per edge, clockwise from the
        top left), those that meet the sea: the camera's view as a polygon."""
        w, h = self.intrinsics.width_px - 1.0, self.intrinsics.height_px - 1.0
        e = np.linspace(0.0, 1.0, per_side)
        border = np.vstack(
            [
                np.column_stack((e * w, np.zeros(per_side))),
                np.column_stack((np.full(per_side, w), e * h)),
                np.column_stack((e[::-1] * w, np.full(per_side, h))),
                np.column_stack((np.zeros(per_side), e[::-1] * h)),
            ]
        )
        return self.pixel_to_plane(border, pose, 1e4)[0]

    def nearest_visible_m(self, pose: CameraPose) -> float | None:
        """How far ahead (horizontally) the view of the sea begins: the bottom row's centre,
        0 when that lies behind the drone (a camera tilted past the vertical's field of view
        sees the sea under it); None when it does not meet the sea."""
        intr = self.intrinsics
        pts, ok = self.pixel_to_plane([[intr.cx, intr.height_px - 1.0]], pose, 1e4)
        if not ok.all():
            return None
        d = pts[0] - np.asarray(pose.position[:2], dtype=float)
        if d[0] * math.cos(pose.yaw) + d[1] * math.sin(pose.yaw) < 0.0:
            return 0.0
        return float(np.hypot(*d))
