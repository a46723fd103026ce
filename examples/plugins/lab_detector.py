"""A user's boundary detector, plugged in from a scenario file (``detector: {type: ...}``).

It segments the spill on the CIELAB a* channel (the red-green axis), thresholded by Otsu's
method, instead of the paper's HSV hue window: a different algorithm under the same contract
(``encircle.contracts.Detector``): a BGR image in, a ``Detection`` out, never NaN.
"""

from __future__ import annotations

import cv2
import numpy as np
from pydantic import BaseModel, Field

from encircle.perception.detection import Detection, MaskDetector


class LabDetector:
    class Config(BaseModel):
        """Parameters, validated when the scenario loads."""

        min_a: int = Field(150, ge=128, le=255, description="least a* (128 = neutral) of red")
        min_area_px: int = Field(30, ge=0, description="smaller regions are specks [px]")

    def __init__(self, min_a: int = 150, min_area_px: int = 30) -> None:
        self.min_a = min_a
        self.edges = MaskDetector(min_area_px=min_area_px, largest_only=False)

    def detect(self, image: np.ndarray) -> Detection:
        a_star = cv2.cvtColor(np.ascontiguousarray(image, dtype=np.uint8), cv2.COLOR_BGR2LAB)[
            ..., 1
        ]
        if int(a_star.max()) < self.min_a:
            return Detection.empty()  # nothing red enough for Otsu to split
        level, _ = cv2.threshold(a_star, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        return self.edges.detect((a_star > max(level, self.min_a - 1)).astype(np.uint8))
