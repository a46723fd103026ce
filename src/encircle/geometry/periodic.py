"""A closed (periodic) uniform cubic B-spline path (issue 17: the spill's boundary once the
drone has gone round it).

``n`` control points ``P_0 .. P_{n-1}`` and ``n`` segments: segment ``i`` covers ``gamma in
[i, i + 1]`` and uses ``P_i .. P_{i+3}`` with indices taken mod ``n`` (eq. 6 with a cyclic
index), so the curve is C2 everywhere, the seam included. Gamma is unbounded: a vehicle that
goes round keeps counting, and the curve repeats with period ``n``. It is the open spline of
eqs. 2-7 on the points ``P_0 .. P_{n-1}, P_0, P_1, P_2`` evaluated at ``gamma mod n``.
"""

from __future__ import annotations

import numpy as np

from encircle.geometry.paths import BSplinePath, Floats


class PeriodicBSplinePath(BSplinePath):
    periodic = True

    def __init__(self, control_points) -> None:
        pts = np.asarray(control_points, dtype=float)
        if pts.ndim != 2 or len(pts) < 4:
            raise ValueError(f"a closed spline needs >= 4 control points, got {pts.shape}")
        self.closed_points = pts.copy()
        self.closed_points.setflags(write=False)
        super().__init__(np.vstack((pts, pts[:3])))
        self.period = float(len(pts))
        self.gamma_min, self.gamma_max = 0.0, self.period

    @property
    def n_control(self) -> int:
        return len(self.closed_points)

    def evaluate(self, gamma, order):
        return super().evaluate(np.mod(gamma, self.period), order)

    def scalar(self, g: float, order: int) -> Floats:
        return super().scalar(g % self.period, order)  # the sign convention of np.mod

    def wrap(self, gamma):
        """``gamma`` taken into ``[0, n)``."""
        return np.mod(gamma, self.period)

    def nearest_gamma(self, points, per_segment: int = 20) -> tuple[np.ndarray, np.ndarray]:
        """Gamma in ``[0, n)`` of the curve's point nearest each of ``points`` (sampled
        ``per_segment`` times per segment, then refined by one Newton step), and the
        distances [m]."""
        from scipy.spatial import cKDTree

        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        g = np.arange(0.0, self.period, 1.0 / per_segment)
        _, idx = cKDTree(self.position(g)[:, :2]).query(pts)
        gamma = g[idx]
        p, d1, d2 = self.derivatives(gamma, 2)
        r = p[:, :2] - pts
        num = np.einsum("ij,ij->i", r, d1[:, :2])
        den = np.einsum("ij,ij->i", d1[:, :2], d1[:, :2]) + np.einsum("ij,ij->i", r, d2[:, :2])
        step = np.where(den > 1e-9, num / np.maximum(den, 1e-9), 0.0)
        gamma = self.wrap(gamma - np.clip(step, -0.5 / per_segment, 0.5 / per_segment))
        dist = np.hypot(*(self.position(gamma)[:, :2] - pts).T)
        return gamma, dist
