"""The spill as its boundary: material points that drift, spread and smooth (spill model
``lagrangian``, the default).

A surface slick's edge moves with the water and a share of the wind (the drift ``w(x, t)``:
the ocean current, uniform or varying in space, plus ``wind_drift_factor`` of the wind), so the
boundary is carried as material points, ``x' = w(x, t)`` (midpoint rule): a current gradient or
an eddy shears and stretches it exactly, at any scale. Diffusion of the concentration moves its
threshold contour along the normal by ``-K kappa`` (for a profile symmetric about the
threshold, ``c_t = K (c_nn + kappa c_n)`` and ``c_nn = 0`` there: curvature flow), which smooths
ragged edges the way a real slick's edge softens; ``spreading_mps`` adds an outward normal speed
(the slick grows). Points are kept ``resolution_m`` apart (inserted where the edge stretches,
merged where it shrinks); a ring that pinches is split and tiny pieces dropped.

Cheaper than a raster at any size (a 600 m perimeter is about 1,200 points), exact for rigid
drift, and the true boundary is always at hand for the camera and the metrics.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import shapely
from shapely.geometry.polygon import orient

from encircle.world.spill import SpillFieldConfig
from encircle.world.wind import wind_drift

Drift = Callable[[np.ndarray, np.ndarray, float], tuple]


def resample(ring: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points every ``spacing_m`` (about) along a closed ring, counter-clockwise."""
    closed = np.vstack((ring, ring[:1]))
    seg = np.hypot(*np.diff(closed, axis=0).T)
    s = np.concatenate(([0.0], np.cumsum(seg)))
    n = max(8, round(float(s[-1]) / spacing_m))
    q = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.column_stack((np.interp(q, s, closed[:, 0]), np.interp(q, s, closed[:, 1])))


def signed_curvature(ring: np.ndarray) -> np.ndarray:
    """Menger curvature at each point of a closed ring [1/m], > 0 where it turns left (convex
    parts of a counter-clockwise ring)."""
    a = ring - np.roll(ring, 1, axis=0)
    b = np.roll(ring, -1, axis=0) - ring
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    la, lb = np.hypot(*a.T), np.hypot(*b.T)
    lc = np.hypot(*(a + b).T)
    return 2.0 * cross / np.maximum(la * lb * lc, 1e-12)


def outward_normals(ring: np.ndarray) -> np.ndarray:
    """Unit outward normals of a counter-clockwise ring (the tangent turned clockwise)."""
    t = np.roll(ring, -1, axis=0) - np.roll(ring, 1, axis=0)
    t /= np.maximum(np.hypot(*t.T), 1e-12)[:, None]
    return np.column_stack((t[:, 1], -t[:, 0]))


class LagrangianSpill:
    """The spill model ``lagrangian`` (see the module's docstring)."""

    def __init__(
        self,
        outline: np.ndarray,
        config: SpillFieldConfig | None = None,
        current: Drift | tuple[float, float] = (0.0, 0.0),
        wind: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        self.config = config or SpillFieldConfig()
        self.wind = np.asarray(wind, dtype=float)
        self.uniform_current = None if callable(current) else np.asarray(current, dtype=float)
        self.current_fn = current if callable(current) else None
        self.t = 0.0
        ring = np.asarray(outline, dtype=float)
        if not shapely.LinearRing(ring).is_ccw:
            ring = ring[::-1]
        self.rings = [resample(ring, self.config.resolution_m)]
        self._min_area_m2 = 4.0 * self.config.resolution_m**2

    @property
    def drift(self) -> np.ndarray:
        """The uniform part of the drift velocity [m/s]."""
        base = self.uniform_current if self.uniform_current is not None else np.zeros(2)
        cfg = self.config
        return base + wind_drift(self.wind, cfg.wind_drift_factor, cfg.wind_drift_deflection_deg)

    def velocity(self, pts: np.ndarray, t: float | None = None) -> np.ndarray:
        """The water's (and the wind drift's) velocity at points (N, 2) [m/s], now or at
        ``t``: what carries the edge's material points."""
        return self._velocity(np.asarray(pts, dtype=float), self.t if t is None else t)

    def _velocity(self, pts: np.ndarray, t: float) -> np.ndarray:
        v = np.broadcast_to(self.drift, pts.shape).copy()
        if self.current_fn is not None:
            u, w = self.current_fn(pts[:, 0], pts[:, 1], t)
            v[:, 0] += np.asarray(u)
            v[:, 1] += np.asarray(w)
        return v

    def step(self, dt: float) -> None:
        if not dt > 0:
            return
        cfg = self.config
        moved = []
        for ring in self.rings:
            mid = ring + 0.5 * dt * self._velocity(ring, self.t)
            ring = ring + dt * self._velocity(mid, self.t + 0.5 * dt)
            ring = self._normal_motion(ring, dt)
            moved.append(resample(ring, cfg.resolution_m))
        self.rings = self._untangled(moved)
        self.t += dt

    def _normal_motion(self, ring: np.ndarray, dt: float) -> np.ndarray:
        """Curvature flow (diffusion) and spreading, explicit, sub-stepped for stability."""
        cfg = self.config
        k, spread = cfg.diffusivity_m2ps, getattr(cfg, "spreading_mps", 0.0)
        if k <= 0 and spread == 0:
            return ring
        h = cfg.resolution_m
        n_sub = max(1, int(np.ceil(dt * k / (0.2 * h * h)))) if k > 0 else 1
        step = dt / n_sub
        for _ in range(n_sub):
            speed = spread - k * signed_curvature(ring)
            ring = ring + (step * speed)[:, None] * outward_normals(ring)
        return ring

    def _untangled(self, rings: list[np.ndarray]) -> list[np.ndarray]:
        """Rings that crossed themselves (a pinched inlet) become simple polygons again."""
        out = []
        for ring in rings:
            shape = shapely.Polygon(ring)
            if not shape.is_valid:
                fixed = shapely.make_valid(shape)
                parts = [
                    g for g in getattr(fixed, "geoms", [fixed]) if isinstance(g, shapely.Polygon)
                ]
            else:
                parts = [shape]
            for part in parts:
                if part.area >= self._min_area_m2:
                    exterior = orient(part, 1.0).exterior
                    out.append(resample(np.asarray(exterior.coords)[:-1], self.config.resolution_m))
        out.sort(key=lambda r: -abs(_area(r)))
        return out or rings[:1]

    def boundary(self) -> list[np.ndarray]:
        """The true boundary now: closed rings, largest first (copies)."""
        return [r.copy() for r in self.rings]

    def concentration(self, points) -> np.ndarray:
        """1 inside the spill, 0 outside (the model carries the edge, not a profile)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        inside = np.zeros(len(pts), dtype=bool)
        for ring in self.rings:
            inside |= shapely.contains_xy(shapely.Polygon(ring), pts[:, 0], pts[:, 1])
        return inside.astype(float)


def _area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
