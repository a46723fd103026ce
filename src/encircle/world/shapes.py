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
