"""Formation paths and the common speed profile (paper sec. 6.4, eqs. 67-70).

Each vehicle ``i`` follows ``p_di(gamma) = C(gamma) + R_T(gamma) mu_i`` (eq. 67), where the
tangential frame ``{T}`` (eqs. 68-69) has ``r1`` along the tangent of the reference curve ``C``,
``r3 = e3`` (up, since the vehicles move in the horizontal plane) and ``r2 = r3 x r1``, the left
normal. So ``mu = [along, left, up]``: ``mu_y > 0`` puts the vehicle left of the direction of
travel.

All vehicles share the speed profile of the *reference* curve, ``v_L(gamma) = V / |C'(gamma)|``
(eq. 70): with equal gammas the formation is rigid, whatever each offset path's own length.
"""

from __future__ import annotations

import math

import numpy as np

from encircle.geometry.paths import Floats, Path

_EPS = 1e-9


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


class FormationPath(Path):
    """``C(gamma) + R_T(gamma) mu`` for a formation vector ``mu = [along, left, up]`` (eq. 67).

    The result is planar (``dim = 2``) for a planar reference and ``mu_z == 0``; it is 3-D when
    the reference is 3-D or ``three_d`` is set (then ``mu_z`` adds height).
    Derivatives use the rotation rate of the tangent, ``theta' = (C' x C'') / |C'|^2``, so the
    second derivative needs the reference's third derivative; this path provides order <= 2.
    """

    def __init__(self, reference: Path, mu, three_d: bool = False) -> None:
        mu = np.asarray(mu, dtype=float).reshape(-1)
        if mu.size == 2:
            mu = np.append(mu, 0.0)
        if mu.shape != (3,) or not np.all(np.isfinite(mu)):
            raise ValueError(f"mu must be a finite 3-vector [along, left, up], got {mu!r}")
        self.reference = reference
        self.mu = mu
        self._mx, self._my = float(mu[0]), float(mu[1])
        self.dim = 3 if (three_d or reference.dim == 3) else 2
        self.gamma_min, self.gamma_max = reference.gamma_min, reference.gamma_max
        self.periodic = reference.periodic

    def evaluate(self, gamma, order):
        if order > 2:
            raise NotImplementedError("a formation path provides derivatives up to order 2")
        if gamma.size == 1 and self.dim == 2:  # one gamma: in plain floats
            return [np.array([row]) for row in self.scalar(float(gamma[0]), order)]
        ref = self.reference.evaluate(gamma, order + 1)
        c = [arr[:, :2] for arr in ref]
        d1 = c[1]
        speed = np.maximum(np.linalg.norm(d1, axis=1), _EPS)
        r1 = d1 / speed[:, None]
        n = np.stack((-r1[:, 1], r1[:, 0]), axis=1)  # r3 x r1 with r3 = e3
        mx, my, mz = self.mu
        out = [c[0] + mx * r1 + my * n]
        if order >= 1:
            dtheta = _cross2(d1, c[2]) / speed**2
            out.append(c[1] + (mx * dtheta)[:, None] * n - (my * dtheta)[:, None] * r1)
            if order >= 2:
                d2, d3 = c[2], c[3]
                ddtheta = (
                    _cross2(d1, d3) / speed**2
                    - 2.0 * _cross2(d1, d2) * np.sum(d1 * d2, axis=1) / speed**4
                )
                w2 = dtheta**2
                out.append(
                    d2
                    + mx * (ddtheta[:, None] * n - w2[:, None] * r1)
                    - my * (ddtheta[:, None] * r1 + w2[:, None] * n)
                )
        if self.dim == 3:
            zref = ref[0][:, 2] if self.reference.dim == 3 else np.zeros(gamma.size)
            full = []
            for k, arr in enumerate(out):
                if k == 0:
                    z = zref + mz
                elif self.reference.dim == 3:
                    z = ref[k][:, 2]
                else:
                    z = np.zeros(gamma.size)
                full.append(np.column_stack((arr, z)))
            out = full
        return out

    def scalar(self, g: float, order: int) -> Floats:
        """The formulas of :meth:`evaluate` in plain floats for one gamma (the controllers'
        per-step call)."""
        if order > 2:
            raise NotImplementedError("a formation path provides derivatives up to order 2")
        if self.dim != 2:
            return super().scalar(g, order)
        ref = self.reference.scalar_derivatives(g, order + 1)  # it remembers its last gammas
        (px, py), (x1, y1) = ref[0][:2], ref[1][:2]
        speed = max(math.hypot(x1, y1), _EPS)
        tx, ty = x1 / speed, y1 / speed
        nx, ny = -ty, tx
        mx, my = self._mx, self._my
        out = [(px + mx * tx + my * nx, py + mx * ty + my * ny)]
        if order >= 1:
            x2, y2 = ref[2][0], ref[2][1]
            s2 = speed * speed
            w = (x1 * y2 - y1 * x2) / s2
            out.append((x1 + w * (mx * nx - my * tx), y1 + w * (mx * ny - my * ty)))
            if order >= 2:
                x3, y3 = ref[3][0], ref[3][1]
                dw = (x1 * y3 - y1 * x3) / s2 - 2.0 * (x1 * y2 - y1 * x2) * (x1 * x2 + y1 * y2) / (
                    s2 * s2
                )
                w2 = w * w
                out.append(
                    (
                        x2 + mx * (dw * nx - w2 * tx) - my * (dw * tx + w2 * nx),
                        y2 + mx * (dw * ny - w2 * ty) - my * (dw * ty + w2 * ny),
                    )
                )
        return tuple(out)


class SpeedProfile:
    """``v_L(gamma) = V / |C'(gamma)|`` (eq. 70) and ``dv_L/dgamma``, from the reference curve.

    ``V`` [m/s] is the desired inertial speed along the reference; ``v_L`` is in gamma per second.
    Only the horizontal components of ``C'`` count (vehicles move in the plane).
    """

    def __init__(self, reference: Path, speed_mps: float) -> None:
        if not speed_mps >= 0:
            raise ValueError(f"speed_mps must be >= 0, got {speed_mps}")
        self.reference = reference
        self.speed_mps = float(speed_mps)

    def __call__(self, gamma):
        """``(v_L, dv_L/dgamma)`` at gamma."""
        if isinstance(gamma, float) or np.ndim(gamma) == 0:  # one gamma: plain floats
            _, (x1, y1, *_), (x2, y2, *_) = self.reference.scalar_derivatives(float(gamma), 2)
            norm = max(math.hypot(x1, y1), _EPS)
            return self.speed_mps / norm, -self.speed_mps * (x1 * x2 + y1 * y2) / norm**3
        _, d1, d2 = self.reference.derivatives(gamma, 2)
        d1, d2 = d1[..., :2], d2[..., :2]
        norm = np.maximum(np.linalg.norm(d1, axis=-1), _EPS)
        v = self.speed_mps / norm
        dv = -self.speed_mps * np.sum(d1 * d2, axis=-1) / norm**3
        return v, dv
