"""Where the drone goes when it cannot see the boundary: guide points for a continuation.

While the boundary is out of view (round a tight tip the fixed camera looks out to sea; a
detection dropout; the slick drifted), the drone must not fly a stale path's straight end into
or away from the spill. The planner continues the path through these points instead, C2 like
any re-plan, and shares it, so the vessels hold formation on it:

* :func:`search_spiral`: turn towards the spill's side on a spiral whose radius grows each turn
  (the camera sweeps ever wider rings until the edge is back in view);
* :func:`turn_towards`: turn round and head for a point (the operating area's centre, when the
  drone is near the area's edge);
* :func:`join_line`: before first sight, fly onto the edge seen ahead along it, meeting it at a
  bounded angle (a head-on approach leaves the first plan a right-angle turn at the edge).
"""

from __future__ import annotations

import math

import numpy as np

from encircle.geometry.frames import unit


def search_spiral(
    start: np.ndarray,
    heading: float,
    side: float,
    radius_m: float,
    growth_per_turn_m: float,
    length_m: float,
    spacing_m: float = 1.0,
) -> np.ndarray:
    """Points along a spiral tangent to ``heading`` at ``start``, turning to ``side`` (+1 left,
    -1 right); its radius grows by ``growth_per_turn_m`` per turn from ``radius_m``."""
    n = max(2, int(length_m / spacing_m))
    pts = np.empty((n, 2))
    p = np.asarray(start, dtype=float).copy()
    psi, s = float(heading), 0.0
    for i in range(n):
        r = math.sqrt(radius_m * radius_m + growth_per_turn_m * s / math.pi)
        psi += side * spacing_m / r
        p = p + spacing_m * unit(psi)
        s += spacing_m
        pts[i] = p
    return pts


def turn_towards(
    start: np.ndarray,
    heading: float,
    target: np.ndarray,
    radius_m: float,
    length_m: float,
    spacing_m: float = 1.0,
) -> np.ndarray:
    """Points that turn (radius ``radius_m``) until they head for ``target``, then go straight."""
    n = max(2, int(length_m / spacing_m))
    pts = np.empty((n, 2))
    p = np.asarray(start, dtype=float).copy()
    psi = float(heading)
    max_turn = spacing_m / radius_m
    for i in range(n):
        to = np.asarray(target, dtype=float) - p
        want = math.atan2(to[1], to[0])
        err = (want - psi + math.pi) % (2 * math.pi) - math.pi
        psi += max(-max_turn, min(max_turn, err))
        p = p + spacing_m * unit(psi)
        pts[i] = p
    return pts


def join_line(
    start: np.ndarray,
    heading: float,
    point: np.ndarray,
    direction: np.ndarray,
    radius_m: float,
    length_m: float,
    max_join_deg: float = 45.0,
    spacing_m: float = 1.0,
) -> np.ndarray:
    """Points that turn (radius ``radius_m`` at most) onto the line through ``point`` along
    ``direction`` and then follow it. Each step aims at a point of the line ahead of its own
    projection by the distance to the line (at least ``radius_m``), so the line is met at no
    more than ``max_join_deg`` (45 degrees: the pursuit's lead equals the cross distance)."""
    n = max(2, int(length_m / spacing_m))
    t = np.asarray(direction, dtype=float)
    t = t / float(np.hypot(*t))
    normal = np.array([-t[1], t[0]])
    o = np.asarray(point, dtype=float)
    lead_per_cross = 1.0 / math.tan(math.radians(max_join_deg))
    pts = np.empty((n, 2))
    p = np.asarray(start, dtype=float).copy()
    psi = float(heading)
    max_turn = spacing_m / radius_m
    for i in range(n):
        along, cross = float((p - o) @ t), float((p - o) @ normal)
        aim = o + t * (along + max(radius_m, lead_per_cross * abs(cross)))
        want = math.atan2(aim[1] - p[1], aim[0] - p[0])
        err = (want - psi + math.pi) % (2 * math.pi) - math.pi
        psi += max(-max_turn, min(max_turn, err))
        p = p + spacing_m * unit(psi)
        pts[i] = p
    return pts
