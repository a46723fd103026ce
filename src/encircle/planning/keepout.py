"""Keep-out zones round charted obstacles (issue 16; the paper's sec. 9 lists obstacle
avoidance as future work): a vessel's path is moved out of the water within ``keep_out_m`` of a
quay, a shoreline, a moored ship or a buoy, and no nearer than that ever.

The obstacles are a chart (static and known before the mission, as a harbour's quays and its
moored ships are): onboard knowledge, not the world's truth. A path's target points (its offset
points before the fit) within ``keep_out_m + margin_m`` of an obstacle are moved to that
distance from it, along the line from the obstacle's nearest point (a point on land goes to the
nearest point of the zone's edge); the smoothed fit of those points can cut inside a bulge
round an obstacle, so after the fit the path's clearance is checked on a fine grid and the
target points where it falls short (of keep-out plus margin, less ``CHECK_SLACK_M``) are
moved out by the shortfall and the path refitted. The margin is what the vessel's own errors
need on top: it follows its path by its navigation, and a GNSS bias of 0.7 m sigma per axis
(the realistic profile) put one 1.6 m off its path towards a quay (encircle-harbour seed 10,
with a 1.5 m margin checked at half: 2.97 m from the quay against a 3 m keep-out).
Where a quay runs along the boundary the vessel so follows it as close as the zone allows and
rejoins its offset after, at the same gamma: the team's coordination does not change.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

#: a fitted path may come this much inside keep-out plus margin before it is refitted [m]
CHECK_SLACK_M = 0.25


class KeepOut:
    """The water within ``keep_out_m`` of ``obstacles`` (a shapely geometry, their union)."""

    def __init__(
        self,
        obstacles: BaseGeometry,
        keep_out_m: float,
        margin_m: float = 3.0,
        max_slope: float = 0.5,
    ):
        self.obstacles = obstacles
        #: a detour's sideways shift grows by at most this per metre along the path (0.5:
        #: 27 deg), so that a vessel can follow it: a shift that jumps from 0 to 3.5 m between
        #: two points is a bump no Medusa at 0.5 m/s tracks (it cut one by 2.8 m past a buoy)
        self.max_slope = float(max_slope)
        self.keep_out_m = float(keep_out_m)
        self.margin_m = float(margin_m)
        self.radius_m = self.keep_out_m + self.margin_m
        #: the zone a target point is moved out of (its outline, for points on land)
        self.zone = obstacles.buffer(self.radius_m, quad_segs=16)
        self._edge = self.zone.boundary
        shapely.prepare(self.obstacles)

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Distance of each point ``(N, 2)`` from the nearest obstacle [m] (0 on land)."""
        pts = shapely.points(np.asarray(points, dtype=float)[:, :2])
        return shapely.distance(self.obstacles, pts)

    def push(
        self,
        points: np.ndarray,
        extra_m: np.ndarray | float = 0.0,
        feet: np.ndarray | None = None,
        sides: np.ndarray | None = None,
    ) -> np.ndarray:
        """``points`` with those nearer than ``radius_m + extra_m`` to an obstacle moved out to
        that distance (NaN rows stay NaN). With ``feet`` (the reference's points each offset
        point stands off from) a point moves along its own normal line, to the clear spot
        nearest its offset (either side: round a ship, or inside the offset along a quay), so
        that the points keep their order along the path; ``sides`` (filled in when given,
        +1 / -1 / 0) keeps each point on the side it first went to, so that a refit moving
        points further out does not flip them across an obstacle. Else (or where no spot on
        that line is clear) straight out from the obstacle's nearest point."""
        out = np.array(points, dtype=float)
        ok = np.isfinite(out).all(axis=1)
        want = self.radius_m + np.broadcast_to(np.asarray(extra_m, dtype=float), len(out))
        clear = np.full(len(out), np.inf)
        clear[ok] = self.clearance(out[ok])
        move = ok & (clear < want)
        if feet is not None:
            move &= np.isfinite(feet).all(axis=1)
        for i in np.flatnonzero(move):
            moved = None
            if feet is not None:
                side = 0 if sides is None else int(sides[i])
                moved, side = self._along_normal(out[i], feet[i], want[i], side)
                if sides is not None:
                    sides[i] = side
            out[i] = moved if moved is not None else self._radial(out[i], clear[i], want[i])
        return out

    def _along_normal(
        self, point: np.ndarray, foot: np.ndarray, want: float, side: int
    ) -> tuple[np.ndarray | None, int]:
        """The clear spot on the line from ``foot`` through ``point`` nearest ``point``, on
        the foot's side of every obstacle (never beyond a quay or across a moored ship: the
        spline between would run over it; in encircle-harbour seed 15 a path went 16 m into
        a quay that way)."""
        v = point - foot
        s = float(np.hypot(*v))
        if s < 1e-9:
            return None, side
        n = v / s
        if float(self.clearance(foot[None, :])[0]) <= 0.0:
            # a map of the edge on land (it cannot be: the slick stops at the quay) is taken
            # to the water's edge nearest it, so that the spot is sought on the water's side
            moved = self._radial(foot, 0.0, 0.05)
            s = float(np.dot(point - moved, n))
            foot = moved
        reach = abs(s) + 2.0 * want + 10.0
        cand = np.arange(-reach, reach + 1e-9, 0.25)
        clear = self.clearance(foot + cand[:, None] * n)
        ok = clear >= want
        zero = int(np.argmin(np.abs(cand)))
        if clear[zero] > 0.0:  # the foot is in the water: only spots not behind land
            land = clear <= 0.0
            ahead = np.cumsum(land[zero:]) == 0
            behind = (np.cumsum(land[zero::-1]) == 0)[::-1]
            ok &= np.concatenate((behind[:-1], ahead))
        if side:
            ok &= (cand - s) * side >= 0.0
        if not ok.any():
            return None, side
        best = cand[ok][np.argmin(np.abs(cand[ok] - s))]
        return foot + best * n, side or (1 if best >= s else -1)

    def _radial(self, point: np.ndarray, d: float, want: float) -> np.ndarray:
        pt = shapely.Point(point)
        if d > 1e-6:  # in the water: straight out from the obstacle's nearest point
            q = np.asarray(shapely.get_coordinates(shapely.shortest_line(self.obstacles, pt))[0])
            return q + (point - q) * (want / d)
        # on land: to the nearest point of the zone's edge, then out to want
        edge = np.asarray(self._edge.interpolate(self._edge.project(pt)).coords[0])
        line = shapely.shortest_line(self.obstacles, shapely.Point(edge))
        q = np.asarray(shapely.get_coordinates(line)[0])
        v = edge - q
        return q + v * (want / max(float(np.hypot(*v)), 1e-9))

    def refit(self, fit, target: np.ndarray, check, feet: np.ndarray | None = None, rounds=4):
        """``fit(points) -> path`` of ``target`` moved out of the zone, then moved out further
        where ``check(path) -> (sample points (M, 2), index (M,) of the target point nearest
        each)`` finds the path nearer than ``keep_out_m + margin_m - CHECK_SLACK_M`` to an
        obstacle."""
        extra = np.zeros(len(target))
        sides = np.zeros(len(target), dtype=int)

        def pushed(extra_m):
            moved = self.push(target, extra_m, feet, sides)
            return moved if feet is None else self._ramp(target, moved, feet)

        path = fit(pushed(0.0))
        best, best_clear = path, -np.inf
        for _ in range(rounds):
            samples, nearest = check(path)
            clearance = self.clearance(samples)
            if clearance.min() > best_clear:  # the refits need not improve: keep the best
                best, best_clear = path, float(clearance.min())
            short = self.radius_m - CHECK_SLACK_M - clearance
            if not (short > 0).any():
                return path
            np.maximum.at(extra, nearest[short > 0], short[short > 0] + CHECK_SLACK_M)
            if sides.any():  # a point moved only now goes the way its moved neighbours went
                done = np.flatnonzero(sides)
                gap = np.abs(np.arange(len(sides))[:, None] - done[None, :])
                fill = done[gap.argmin(axis=1)]
                near = gap.min(axis=1) <= 8  # one obstacle's detour, not another's
                sides = np.where((sides == 0) & near, sides[fill], sides)
            path = fit(pushed(extra))
        samples, _ = check(path)
        return path if self.clearance(samples).min() > best_clear else best

    def _ramp(self, target: np.ndarray, moved: np.ndarray, feet: np.ndarray) -> np.ndarray:
        """The points' sideways shifts (along each one's normal line) spread so that they grow
        by at most ``max_slope`` per metre along the reference: each point shifted by the
        largest of its neighbours' shifts less ``max_slope`` times the distance between
        their feet (a max-plus dilation), the way its largest neighbour went."""
        v = target - feet
        s0 = np.hypot(*v.T)
        ok = np.isfinite(s0) & (s0 > 1e-9)
        n = np.zeros_like(v)
        n[ok] = v[ok] / s0[ok, None]
        shift = np.where(ok, np.einsum("ij,ij->i", moved - target, n), 0.0)
        if not np.any(np.abs(shift) > 1e-9):
            return moved
        along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(feet, axis=0).T))))
        src = np.flatnonzero(np.abs(shift) > 1e-9)
        reach = np.abs(shift[src])[None, :] - self.max_slope * np.abs(
            along[:, None] - along[src][None, :]
        )
        best = reach.argmax(axis=1)
        size = np.maximum(reach[np.arange(len(along)), best], 0.0)
        signed = np.where(np.abs(shift) >= size, shift, np.sign(shift[src][best]) * size)
        out = target + signed[:, None] * n
        return np.where(ok[:, None], out, moved)


def union(shapes: list[BaseGeometry]) -> BaseGeometry | None:
    """One geometry of every obstacle (None when there are none)."""
    return shapely.union_all(shapes) if shapes else None
