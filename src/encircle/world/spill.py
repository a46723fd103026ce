"""The spill: a concentration field on a raster in the world frame, advected and diffused.

``c(x, y)`` in [0, 1] starts as the (slightly smoothed) indicator of the initial outline and
evolves by ``c' + w . grad c = K lap c`` with the drift ``w`` = ocean current + a share of the wind
(3 % by default, the usual rule for surface slicks) and the diffusivity ``K``.

Numerics, stable at any step:
* a uniform drift translates the raster's origin exactly (no numerical diffusion);
* a spatially varying current is applied semi-Lagrangian (trace back, interpolate);
* diffusion is the exact heat kernel, a Gaussian of ``sigma = sqrt(2 K dt)``.

The true boundary is the iso-contour at the detection threshold (marching squares, contourpy): a
polygon for metrics and figures only. No vehicle reads it; they see the spill through the camera.
"""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np
from contourpy import contour_generator
from pydantic import Field
from scipy.ndimage import gaussian_filter, map_coordinates

from encircle.schema import Settings
from encircle.world.wind import wind_drift


class SpillFieldConfig(Settings):
    """The spill field's settings: raster, detection threshold, spreading and drift."""

    resolution_m: float = Field(
        0.25,
        gt=0,
        description="raster cell size (advection_diffusion), or spacing of the boundary's "
        "points (lagrangian) [m]",
    )
    margin_m: float = Field(
        30.0, ge=0, description="raster border around the initial outline (room to spread) [m]"
    )
    threshold: float = Field(0.5, gt=0, lt=1, description="concentration seen as spill")
    diffusivity_m2ps: float = Field(0.002, ge=0, description="diffusivity K [m^2/s]")
    wind_drift_factor: float = Field(
        0.03, ge=0, le=0.2, description="share of the wind speed the slick drifts at"
    )
    wind_drift_deflection_deg: float = Field(
        0.0,
        ge=-45,
        le=45,
        description="angle the slick's wind drift is turned clockwise from downwind (to the "
        "right: northern hemisphere; negative: southern) [deg]",
    )
    edge_width_m: float = Field(
        0.5, ge=0, description="initial smoothing of the outline's indicator (sub-cell edge) [m]"
    )
    spreading_mps: float = Field(
        0.0,
        ge=0,
        le=0.1,
        description="outward normal speed of the edge: the slick grows (lagrangian model) [m/s]",
    )
    update_hz: float = Field(1.0, gt=0, description="rate at which the spill evolves [Hz]")


class SpillField:
    def __init__(
        self,
        outline: np.ndarray,
        config: SpillFieldConfig | None = None,
        current: Callable[[np.ndarray, np.ndarray, float], tuple] | tuple = (0.0, 0.0),
        wind=(0.0, 0.0),
    ) -> None:
        """``outline`` (N, 2) world metres; ``current`` a constant ``(east, north)`` [m/s] or a
        function ``(x, y, t) -> (u, v)`` arrays for a spatially varying one."""
        self.config = cfg = config or SpillFieldConfig()
        outline = np.asarray(outline, dtype=float)
        lo = outline.min(axis=0) - cfg.margin_m
        hi = outline.max(axis=0) + cfg.margin_m
        self.shape = tuple(np.ceil((hi - lo) / cfg.resolution_m).astype(int)[::-1] + 1)  # (ny, nx)
        self.origin = lo.copy()  # world position of cell (0, 0)'s centre
        mask = np.zeros(self.shape, dtype=np.uint8)
        pix = (outline - lo) / cfg.resolution_m
        cv2.fillPoly(mask, [np.round(pix * 16).astype(np.int32)], 1, cv2.LINE_8, shift=4)
        c = mask.astype(np.float32)
        sigma = cfg.edge_width_m / cfg.resolution_m
        self.c = gaussian_filter(c, sigma) if sigma > 0 else c
        self.wind = np.asarray(wind, dtype=float)
        self.uniform_current = None if callable(current) else np.asarray(current, dtype=float)
        self.current_fn = current if callable(current) else None
        self.t = 0.0

    @property
    def drift(self) -> np.ndarray:
        """The uniform part of the drift velocity [m/s]."""
        base = self.uniform_current if self.uniform_current is not None else np.zeros(2)
        cfg = self.config
        return base + wind_drift(self.wind, cfg.wind_drift_factor, cfg.wind_drift_deflection_deg)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        r = self.config.resolution_m
        ny, nx = self.shape
        return self.origin[0] + r * np.arange(nx), self.origin[1] + r * np.arange(ny)

    def step(self, dt: float) -> None:
        if dt <= 0:
            return
        cfg = self.config
        self.origin = self.origin + self.drift * dt
        if self.current_fn is not None:  # semi-Lagrangian: c(x, t + dt) = c(x - w dt, t)
            xs, ys = self.cell_centres()
            gx, gy = np.meshgrid(xs, ys)
            u, v = self.current_fn(gx, gy, self.t)
            back_x = (gx - np.asarray(u) * dt - self.origin[0]) / cfg.resolution_m
            back_y = (gy - np.asarray(v) * dt - self.origin[1]) / cfg.resolution_m
            self.c = map_coordinates(self.c, [back_y, back_x], order=1, mode="constant", cval=0.0)
        if cfg.diffusivity_m2ps > 0:
            sigma = np.sqrt(2.0 * cfg.diffusivity_m2ps * dt) / cfg.resolution_m
            self.c = gaussian_filter(self.c, sigma, mode="constant", truncate=4.0)
        self.t += dt

    def concentration(self, points) -> np.ndarray:
        """Concentration at world points (N, 2), bilinear; 0 outside the raster."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        r = self.config.resolution_m
        col = (pts[:, 0] - self.origin[0]) / r
        row = (pts[:, 1] - self.origin[1]) / r
        return map_coordinates(self.c, [row, col], order=1, mode="constant", cval=0.0)

    def boundary(self) -> list[np.ndarray]:
        """The true boundary now: closed iso-contours at the threshold, largest first."""
        xs, ys = self.cell_centres()
        gen = contour_generator(xs, ys, self.c, line_type="Separate")
        lines = [np.asarray(ln) for ln in gen.lines(self.config.threshold) if len(ln) >= 4]
        lines.sort(key=lambda ln: -abs(_area(ln)))
        return lines

    def grid_to_world(self) -> np.ndarray:
        """3 x 3 affine map from raster (col, row, 1) to world (x, y, 1)."""
        r = self.config.resolution_m
        return np.array([[r, 0.0, self.origin[0]], [0.0, r, self.origin[1]], [0.0, 0.0, 1.0]])


def _area(line: np.ndarray) -> float:
    x, y = line[:, 0], line[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
