"""Boundary detection in the drone's image (paper sec. 7): pixels on the spill's edge.

A detector turns an image into a :class:`Detection`: the boundary pixels ``(N, 2)`` as
``(x, y)`` = (column, row), and the centroid of the detected region, which tells the planner on
which side of the boundary the spill lies. The default follows the paper: threshold the red
colours (HSV), then Canny edges on the binary mask. :class:`MaskDetector` takes a binary mask
from a user's own segmentation instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import Field

from encircle.schema import Settings


@dataclass
class Detection:
    pixels: np.ndarray  # (N, 2) float, (x = column, y = row)
    region_centroid: np.ndarray | None  # (2,) pixel, or None when nothing was detected
    region_area_px: int
    regions: int = 1  # red regions in the frame (above the minimum area) before any was dropped

    @classmethod
    def empty(cls) -> Detection:
        return cls(np.zeros((0, 2)), None, 0)


#: zeros kept round the red pixels' bounding box (Canny's 3 x 3 gradients and its hysteresis
#: reach two pixels)
_MARGIN_PX = 4


def _edges_of_mask(mask: np.ndarray, min_area_px: int, largest_only: bool = True) -> Detection:
    """Edges of a binary mask. Specks below ``min_area_px`` go; with ``largest_only`` only the
    largest region is kept: the spill is what the drone follows, and a smaller red patch in view
    (a buoy, a false blob, a detached droplet) must not pull the boundary towards it."""
    mask = (mask > 0).astype(np.uint8)
    h, w = mask.shape
    # the work below needs only the red pixels' bounding box; a margin of zeros keeps Canny's
    # gradients and hysteresis exactly as on the whole frame (the frame's own border stays one)
    x, y, bw, bh = cv2.boundingRect(mask)
    if bw == 0:
        return Detection.empty()
    x0, y0 = max(x - _MARGIN_PX, 0), max(y - _MARGIN_PX, 0)
    x1, y1 = min(x + bw + _MARGIN_PX, w), min(y + bh + _MARGIN_PX, h)
    mask = mask[y0:y1, x0:x1].copy()
    regions = 1
    if min_area_px > 1 or largest_only:
        _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        areas = stats[:, cv2.CC_STAT_AREA].copy()
        areas[0] = 0  # the background
        regions = int(np.count_nonzero(areas >= max(min_area_px, 1)))
        keep = areas >= max(min_area_px, 1)
        if largest_only and len(areas) > 2:
            keep = np.zeros(len(areas), dtype=bool)
            keep[int(np.argmax(areas))] = areas.max() >= max(min_area_px, 1)
        if not keep[1:].all():
            # a look-up per label: 1 kept, 0 dropped
            mask = keep.astype(np.uint8)[np.asarray(labels)]
    area = int(mask.sum())
    if area == 0:
        return Detection.empty()
    # fill holes (glare, foam or a boat inside the slick): only the outer boundary is wanted
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    mask = cv2.drawContours(np.zeros_like(mask), contours, -1, 1, thickness=cv2.FILLED)
    edges = cv2.Canny(mask * 255, 50, 150)
    rows, cols = np.nonzero(edges)
    rows, cols = rows + y0, cols + x0
    # edges along the image border are the frame, not the spill's boundary
    inside = (cols > 0) & (cols < w - 1) & (rows > 0) & (rows < h - 1)
    pixels = np.column_stack((cols[inside], rows[inside])).astype(float)
    m = cv2.moments(mask, binaryImage=True)
    centroid = np.array([m["m10"] / m["m00"] + x0, m["m01"] / m["m00"] + y0])
    return Detection(pixels, centroid, area, regions)


class RedThresholdCanny(Settings):
    """The paper's detector: red hues in HSV (both ends of the hue circle), then Canny."""

    min_saturation: int = Field(100, ge=0, le=255, description="least HSV saturation of red")
    min_value: int = Field(60, ge=0, le=255, description="least HSV value (brightness) of red")
    hue_width: int = Field(
        10, ge=1, le=89, description="red is hue < width or hue > 180 - width (OpenCV: 0..180)"
    )
    min_area_px: int = Field(30, ge=0, description="smaller red regions are specks: dropped [px]")
    largest_only: bool = Field(
        True,
        description="keep only the largest red region (false: every region, e.g. a "
        "crescent's two horns)",
    )

    def mask(self, image_bgr: np.ndarray) -> np.ndarray:
        if image_bgr.ndim != 3 or image_bgr.shape[2] != 3:
            raise ValueError(f"expected a BGR image of shape (H, W, 3), got {image_bgr.shape}")
        hsv = cv2.cvtColor(np.ascontiguousarray(image_bgr, dtype=np.uint8), cv2.COLOR_BGR2HSV)
        lo1 = np.array([0, self.min_saturation, self.min_value], dtype=np.uint8)
        hi1 = np.array([self.hue_width, 255, 255], dtype=np.uint8)
        lo2 = np.array([180 - self.hue_width, self.min_saturation, self.min_value], dtype=np.uint8)
        hi2 = np.array([180, 255, 255], dtype=np.uint8)
        mask = cv2.bitwise_or(cv2.inRange(hsv, lo1, hi1), cv2.inRange(hsv, lo2, hi2))
        # close pinholes left by noise and glare before taking edges
        return cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))

    def detect(self, image_bgr: np.ndarray) -> Detection:
        return _edges_of_mask(self.mask(image_bgr), self.min_area_px, self.largest_only)


class MaskDetector(Settings):
    """Boundary of a user's binary segmentation mask (non-zero = spill)."""

    min_area_px: int = Field(30, ge=0, description="smaller regions are specks: dropped [px]")
    largest_only: bool = Field(True, description="keep only the largest region")

    def detect(self, mask: np.ndarray) -> Detection:
        mask = np.asarray(mask)
        if mask.ndim != 2:
            raise ValueError(f"expected a 2-D mask, got shape {mask.shape}")
        return _edges_of_mask(mask, self.min_area_px, self.largest_only)
