"""Parametric paths ``p_d(gamma)`` with the derivatives the path-following laws need (sec. 4).

Every path returns its position and its first, second and third derivatives with respect to the
path parameter ``gamma`` (``p_d``, ``p_d'``, ``p_d''``, ``p_d'''``). The third derivative is what a
formation offset (eq. 67) needs to give its own second derivative.

Scale of ``gamma``: a line, an arc and a lemniscate loop each span ``gamma in [0, 1]``; a sequence
of sections spans ``[0, number of sections]``; a B-spline spans ``[0, number of segments]``. So
``|p_d'|`` is the section length in metres, and the speed profile (eq. 70) turns it into
``gamma``-per-second. The event-trigger threshold of Table A1 (c = 0.001, in gamma units) is
only meaningful at this scale (see ``docs/reference.md``).

Outside its domain a path continues its end sections' formulas, so evaluation never fails.
"""

from __future__ import annotations

import bisect
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from encircle.geometry.bspline import UniformCubicBSpline, evaluate_few, scalar_basis_rows

MAX_ORDER = 3

#: ``[p, p', ...]`` at one gamma in plain floats, one tuple of ``dim`` floats per order
Floats = tuple[tuple[float, ...], ...]


#: scalar evaluations a path remembers (see ``Path._memo``)
_MEMO_SIZE = 4
#: up to this many gammas, a spline's array evaluation takes the small-batch path (order 2:
#: 70-210 us against 150-190 us from 2 to 256 gammas; bit-identical to the scalar path)
_FEW = 256


class Path(ABC):
    """A curve ``p_d(gamma)`` in R^2 or R^3 (world frame, metres)."""

    dim: int = 2
    gamma_min: float = 0.0
    gamma_max: float = 1.0
    #: Closed paths repeat with period ``gamma_max - gamma_min``.
    periodic: bool = False
    #: the last few scalar evaluations ``gamma -> (order, [p, p', ...])``: a vehicle's law, its
    #: speed profile, its coordination and the recorder ask for the same gamma within a tick,
    #: between which the yaw look-ahead asks for another (one entry alone was evicted by it)
    _memo: dict[float, tuple[int, list[np.ndarray]]] | None = None
    #: the same for :meth:`scalar_derivatives` (the speed profile and the formation's
    #: reference ask in floats, the laws in arrays)
    _scalar_memo: dict[float, Floats] | None = None

    @abstractmethod
    def evaluate(self, gamma: np.ndarray, order: int) -> list[np.ndarray]:
        """``[p, p', ...]`` up to ``order`` for a 1-D array of gamma; each ``(q, dim)``
        (what every path implements; :meth:`derivatives` is the convenient form)."""

    def scalar(self, g: float, order: int) -> Floats:
        """``[p, p', ...]`` up to ``order`` at one gamma, each a tuple of plain floats: the
        controllers' per-step call, where numpy's cost per small array exceeds the arithmetic.
        Paths on that hot path override it with the same formulas in floats (bit-identical to
        :meth:`evaluate`, tested); this default goes through :meth:`evaluate`."""
        return tuple(tuple(float(v) for v in a[0]) for a in self.evaluate(np.array([g]), order))

    def scalar_derivatives(self, g: float, order: int = 2) -> Floats:
        """:meth:`scalar` with the memo of the last few gammas (see ``_scalar_memo``)."""
        memo = self._scalar_memo
        if memo is None:
            memo = self._scalar_memo = {}
        hit = memo.get(g)
        if hit is not None and len(hit) > order:
            return hit[: order + 1]
        values = self.scalar(g, order)
        if len(memo) >= _MEMO_SIZE:
            del memo[next(iter(memo))]  # the oldest entry
        memo[g] = values
        return values

    def derivatives(self, gamma, order: int = 2) -> list[np.ndarray]:
        """``[p_d, p_d', ..., p_d^(order)]`` at ``gamma`` (scalar gives ``(dim,)`` arrays)."""
        if not 0 <= order <= MAX_ORDER:
            raise ValueError(f"order must be in 0..{MAX_ORDER}, got {order}")
        if isinstance(gamma, float) or np.ndim(gamma) == 0:
            g = float(gamma)
            memo = self._memo
            if memo is None:
                memo = self._memo = {}
            hit = memo.get(g)
            if hit is not None and hit[0] >= order:
                return hit[1][: order + 1]
            values = [np.array(v) for v in self.scalar_derivatives(g, order)]
            for a in values:
                a.setflags(write=False)  # shared with the next caller at this gamma
            if len(memo) >= _MEMO_SIZE:
                del memo[next(iter(memo))]  # the oldest entry
            memo[g] = (order, values)
            return list(values)
        return self.evaluate(np.asarray(gamma, dtype=float).reshape(-1), order)

    def position(self, gamma) -> np.ndarray:
        return self.derivatives(gamma, 0)[0]

    def first_derivative(self, gamma) -> np.ndarray:
        return self.derivatives(gamma, 1)[1]

    def second_derivative(self, gamma) -> np.ndarray:
        return self.derivatives(gamma, 2)[2]

    def tangent_angle(self, gamma) -> np.ndarray:
        """Heading of the tangent in the horizontal plane [rad], ENU (0 = east, CCW positive)."""
        d1 = self.first_derivative(gamma)
        return np.arctan2(d1[..., 1], d1[..., 0])

    def curvature(self, gamma) -> np.ndarray:
        """Signed curvature of the horizontal projection [1/m], positive when turning left."""
        _, d1, d2 = self.derivatives(gamma, 2)
        cross = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        speed = np.hypot(d1[..., 0], d1[..., 1])
        return cross / np.maximum(speed, 1e-12) ** 3

    def length(self, nodes_per_unit: int = 24) -> float:
        """Arc length over the domain [m]: Gauss-Legendre on each unit of gamma.

        Sections and spline segments join at integer gamma, where ``|p_d'|`` may jump, so the
        rule is applied piecewise between consecutive integers.
        """
        lo, hi = self.gamma_min, self.gamma_max
        cuts = np.unique(np.concatenate(([lo, hi], np.arange(math.ceil(lo), math.floor(hi) + 1))))
        x, w = np.polynomial.legendre.leggauss(nodes_per_unit)
        a, b = cuts[:-1, None], cuts[1:, None]
        g = (0.5 * (b - a) * x + 0.5 * (b + a)).reshape(-1)
        speed = np.linalg.norm(self.first_derivative(g), axis=-1).reshape(a.shape[0], -1)
        return float(np.sum(0.5 * (b - a) * speed * w))


def _zeros(q: int, dim: int) -> np.ndarray:
    return np.zeros((q, dim))


class Line(Path):
    """Straight segment from ``start`` to ``end``, ``gamma in [0, 1]``."""

    def __init__(self, start, end) -> None:
        self.start = np.asarray(start, dtype=float)
        self.end = np.asarray(end, dtype=float)
        if self.start.shape != (2,) or self.end.shape != (2,):
            raise ValueError("a line needs 2-D start and end points")
        if np.linalg.norm(self.end - self.start) <= 0:
            raise ValueError("a line needs distinct start and end points")
        self.dim = 2

    def evaluate(self, gamma, order):
        q = gamma.size
        delta = self.end - self.start
        out = [self.start + gamma[:, None] * delta]
        if order >= 1:
            out.append(np.broadcast_to(delta, (q, 2)).copy())
        out.extend(_zeros(q, 2) for _ in range(2, order + 1))
        return out


class Arc(Path):
    """Circular arc of ``radius`` about ``center``, from ``start_angle`` sweeping ``sweep`` rad.

    A positive sweep turns counter-clockwise (left); any sweep, including more than a full turn.
    ``gamma in [0, 1]`` covers the whole sweep.
    """

    def __init__(self, center, radius: float, start_angle: float, sweep: float) -> None:
        self.center = np.asarray(center, dtype=float)
        if self.center.shape != (2,):
            raise ValueError("an arc needs a 2-D center")
        if not radius > 0:
            raise ValueError(f"an arc needs a positive radius, got {radius}")
        if sweep == 0 or not math.isfinite(sweep):
            raise ValueError(f"an arc needs a finite, non-zero sweep, got {sweep}")
        self.radius = float(radius)
        self.start_angle = float(start_angle)
        self.sweep = float(sweep)
        self.dim = 2

    @classmethod
    def from_start(cls, start, heading: float, radius: float, sweep: float) -> Arc:
        """The arc that leaves ``start`` tangent to ``heading`` and turns by ``sweep``."""
        start = np.asarray(start, dtype=float)
        side = 1.0 if sweep > 0 else -1.0  # centre on the left for a left turn
        normal = np.array([-math.sin(heading), math.cos(heading)])
        center = start + side * radius * normal
        return cls(center, radius, heading - side * math.pi / 2.0, sweep)

    def end_heading(self) -> float:
        return self.start_angle + self.sweep + math.copysign(math.pi / 2.0, self.sweep)

    def evaluate(self, gamma, order):
        theta = self.start_angle + self.sweep * gamma
        c, s = np.cos(theta), np.sin(theta)
        r, w = self.radius, self.sweep
        # d^k/dgamma^k [cos, sin] = w^k [cos(theta + k pi/2), sin(theta + k pi/2)]
        phases = [(c, s), (-s, c), (-c, -s), (s, -c)]
        out = []
        for k in range(order + 1):
            pc, ps = phases[k]
            # the same values as np.stack((pc, ps), axis=-1), which cost more than the rest
            # of a one-gamma call (the loiter circles' speed profiles ask millions of times)
            vec = np.empty((len(pc), 2))
            vec[:, 0], vec[:, 1] = pc, ps
            vec *= r * w**k
            out.append(vec + self.center if k == 0 else vec)
        return out


class Circle(Arc):
    """Full circle, periodic: each unit of ``gamma`` is one turn (CCW unless ``clockwise``)."""

    periodic = True

    def __init__(self, center, radius: float, start_angle: float = 0.0, clockwise: bool = False):
        super().__init__(center, radius, start_angle, -2 * math.pi if clockwise else 2 * math.pi)


def _quotient_derivatives(num: list[np.ndarray], den: list[np.ndarray]) -> list[np.ndarray]:
    """Derivatives of ``f = N / D`` from those of N and D (Leibniz rule solved for f^(k))."""
    out: list[np.ndarray] = []
    for k in range(len(num)):
        acc = num[k].copy()
        for j in range(k):
            acc -= math.comb(k, j) * out[j] * den[k - j]
        out.append(acc / den[0])
    return out


class Lemniscate(Path):
    """Lemniscate of Bernoulli (a figure eight) of half-width ``a`` [m], periodic.

    ``x = a cos t / (1 + sin^2 t)``, ``y = a sin t cos t / (1 + sin^2 t)``, ``t = 2 pi gamma``;
    rotated by ``rotation`` and centred on ``center``. One unit of gamma is one full figure eight.
    """

    periodic = True

    def __init__(self, center, a: float, rotation: float = 0.0) -> None:
        if not a > 0:
            raise ValueError(f"a lemniscate needs a positive half-width, got {a}")
        self.center = np.asarray(center, dtype=float)
        self.a = float(a)
        self.rotation = float(rotation)
        self.dim = 2

    def evaluate(self, gamma, order):
        w = 2.0 * math.pi
        t = w * gamma
        ct, st = np.cos(t), np.sin(t)
        c2, s2 = np.cos(2 * t), np.sin(2 * t)
        a = self.a
        # numerators and denominator as functions of t, with their t-derivatives up to 3
        nx = [a * ct, -a * st, -a * ct, a * st]
        ny = [0.5 * a * s2, a * c2, -2.0 * a * s2, -4.0 * a * c2]
        den = [1.5 - 0.5 * c2, s2, 2.0 * c2, -4.0 * s2]  # 1 + sin^2 t
        fx = _quotient_derivatives(nx[: order + 1], den[: order + 1])
        fy = _quotient_derivatives(ny[: order + 1], den[: order + 1])
        cr, sr = math.cos(self.rotation), math.sin(self.rotation)
        out = []
        for k in range(order + 1):
            x, y = fx[k] * w**k, fy[k] * w**k
            vec = np.stack((cr * x - sr * y, sr * x + cr * y), axis=-1)
            out.append(vec + self.center if k == 0 else vec)
        return out


class BSplinePath(Path):
    """A uniform cubic B-spline as a path (eqs. 2-7).

    ``gamma in [gamma_offset, gamma_offset + number of segments]``: a growing spline that drops
    control points it no longer needs raises ``gamma_offset`` by as many, so that the gamma of
    every point on the curve, and of every vehicle on it, never changes.
    """

    def __init__(self, control_points, gamma_offset: int = 0) -> None:
        self.spline = UniformCubicBSpline(control_points)
        self.dim = self.spline.control_points.shape[1]
        self._points = [tuple(float(v) for v in p) for p in self.spline.control_points]
        self.gamma_offset = int(gamma_offset)
        self.gamma_min = float(self.gamma_offset)
        self.gamma_max = self.gamma_offset + self.spline.gamma_max

    @property
    def control_points(self) -> np.ndarray:
        return self.spline.control_points

    def evaluate(self, gamma, order):
        if gamma.size == 1:  # one gamma: the controllers' per-step call, in plain floats
            return [np.array([row]) for row in self.scalar(float(gamma[0]), order)]
        local = gamma - self.gamma_offset
        if local.size <= _FEW:
            return list(evaluate_few(self.spline.control_points, local, order))
        return [self.spline.evaluate(local, der=k) for k in range(order + 1)]

    def scalar(self, g: float, order: int) -> Floats:
        g = g - self.gamma_offset
        pts = self._points
        i = min(max(math.floor(g), 0), len(pts) - 4)
        p0, p1, p2, p3 = pts[i], pts[i + 1], pts[i + 2], pts[i + 3]
        if self.dim == 2:  # the plane unrolled: 3.8 against 6.6 us a call at order 3
            return tuple(
                (
                    b0 * p0[0] + b1 * p1[0] + b2 * p2[0] + b3 * p3[0],
                    b0 * p0[1] + b1 * p1[1] + b2 * p2[1] + b3 * p3[1],
                )
                for b0, b1, b2, b3 in scalar_basis_rows(g - i, order)
            )
        return tuple(
            tuple(b0 * p0[d] + b1 * p1[d] + b2 * p2[d] + b3 * p3[d] for d in range(self.dim))
            for b0, b1, b2, b3 in scalar_basis_rows(g - i, order)
        )


class PathSequence(Path):
    """Sections joined end to end; section ``k`` spans ``gamma in [k, k + 1]`` (its own domain
    shifted), so the whole spans ``[0, total]``."""

    def __init__(self, sections: Sequence[Path], periodic: bool = False) -> None:
        if not sections:
            raise ValueError("a path sequence needs at least one section")
        dims = {s.dim for s in sections}
        if len(dims) != 1:
            raise ValueError("all sections of a path sequence must have the same dimension")
        self.sections = list(sections)
        self.dim = dims.pop()
        spans = [s.gamma_max - s.gamma_min for s in self.sections]
        self.breaks = np.concatenate(([0.0], np.cumsum(spans)))
        self._break_list = [float(b) for b in self.breaks]
        self.gamma_max = float(self.breaks[-1])
        self.periodic = periodic

    def section_at(self, gamma) -> np.ndarray:
        """Index of the section that holds each gamma (clipped to the first and last)."""
        g = np.asarray(gamma, dtype=float)
        if self.periodic:
            g = np.mod(g, self.gamma_max)
        idx = np.searchsorted(self.breaks, g, side="right") - 1
        return np.clip(idx, 0, len(self.sections) - 1)

    def evaluate(self, gamma, order):
        if self.periodic:
            gamma = np.mod(gamma, self.gamma_max)
        if gamma.size == 1:  # one gamma: find its section without array bookkeeping
            k = self._section_of(float(gamma[0]))
            section = self.sections[k]
            return section.evaluate(gamma - self.breaks[k] + section.gamma_min, order)
        return self._evaluate_sections(gamma, order)

    def scalar(self, g: float, order: int) -> Floats:
        if self.periodic:
            g = g % self.gamma_max  # the sign convention of np.mod
        k = self._section_of(g)
        section = self.sections[k]
        return section.scalar(g - self._break_list[k] + section.gamma_min, order)

    def _section_of(self, g: float) -> int:
        """The section that holds one (wrapped) gamma, clipped to the first and last."""
        return min(max(bisect.bisect_right(self._break_list, g) - 1, 0), len(self.sections) - 1)

    def _evaluate_sections(self, gamma, order):
        idx = self.section_at(gamma)
        out = [np.empty((gamma.size, self.dim)) for _ in range(order + 1)]
        for k in np.unique(idx):
            mask = idx == k
            section = self.sections[k]
            local = gamma[mask] - self.breaks[k] + section.gamma_min
            for arr, val in zip(out, section.evaluate(local, order), strict=True):
                arr[mask] = val
        return out


def lawn_mower(
    start=(0.0, 0.0),
    heading: float = 0.0,
    leg_length_m: float | Sequence[float] = 60.0,
    spacing_m: float = 26.5,
    n_legs: int = 4,
    first_turn: str = "left",
) -> PathSequence:
    """Straight legs joined by half circles of radius ``spacing_m / 2`` (the lab's pattern).

    Defaults follow the lab's mission: four legs, 26.5 m apart, half circles of radius 13.25 m.
    ``leg_length_m`` is one length for all legs or one per leg.
    """
    if n_legs < 1:
        raise ValueError(f"a lawn-mower needs at least one leg, got {n_legs}")
    if first_turn not in ("left", "right"):
        raise ValueError(f"first_turn must be 'left' or 'right', got {first_turn!r}")
    lengths = (
        [float(leg_length_m)] * n_legs
        if isinstance(leg_length_m, int | float)
        else [float(v) for v in leg_length_m]
    )
    if len(lengths) != n_legs:
        raise ValueError(f"leg_length_m has {len(lengths)} values for {n_legs} legs")
    if not spacing_m > 0:
        raise ValueError(f"spacing_m must be > 0, got {spacing_m}")
    sections: list[Path] = []
    point = np.asarray(start, dtype=float)
    h = float(heading)
    turn = 1.0 if first_turn == "left" else -1.0
    for i, length in enumerate(lengths):
        end = point + length * np.array([math.cos(h), math.sin(h)])
        sections.append(Line(point, end))
        point = end
        if i < n_legs - 1:
            arc = Arc.from_start(point, h, spacing_m / 2.0, turn * math.pi)
            sections.append(arc)
            point = arc.position(1.0)
            h += turn * math.pi
            turn = -turn
    return PathSequence(sections)


class Elevated(Path):
    """A planar path flown at ``altitude`` [m]: ``[x(gamma), y(gamma), altitude]``; with a
    ``profile`` (an :class:`~encircle.planning.altitude.AltitudeProfile`, anything with
    ``evaluate(gamma, order)``) the altitude is ``profile(gamma)`` instead (issue 16's dynamic
    altitude)."""

    def __init__(self, planar: Path, altitude: float, profile=None) -> None:
        if planar.dim != 2:
            raise ValueError("Elevated takes a planar (2-D) path")
        self.planar = planar
        self.altitude = float(altitude)
        self.profile = profile
        self.dim = 3
        self.gamma_min, self.gamma_max = planar.gamma_min, planar.gamma_max
        self.periodic = planar.periodic

    def scalar(self, g: float, order: int) -> Floats:
        planar = self.planar.scalar(g, order)
        if self.profile is None:
            z = self.altitude
            return tuple((x, y, z if k == 0 else 0.0) for k, (x, y) in enumerate(planar))
        heights = self.profile.evaluate(np.array([g]), order)
        return tuple((x, y, float(heights[k][0])) for k, (x, y) in enumerate(planar))

    def evaluate(self, gamma, order):
        planar = self.planar.evaluate(gamma, order)
        heights = None if self.profile is None else self.profile.evaluate(gamma, order)
        out = []
        for k, arr in enumerate(planar):
            full = np.empty((arr.shape[0], 3))
            full[:, :2] = arr
            if heights is not None:
                full[:, 2] = heights[k]
            else:
                full[:, 2] = self.altitude if k == 0 else 0.0
            out.append(full)
        return out
