"""A vessel's offset path on a drifting search pattern (beyond the paper: issue 12's
search from a report). The pattern's later loops pass within metres of its earlier ones;
they are not a bay too narrow for the formation, so they must not blank the offset targets."""

from __future__ import annotations

import numpy as np

from encircle.geometry.paths import BSplinePath
from encircle.planning.offset import FormationConfig, OffsetPathBuilder, offset_points


def _arc(centre, radius, a0_deg, a1_deg, n):
    a = np.radians(np.linspace(a0_deg, a1_deg, n))[1:-1]
    return np.column_stack((centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)))


def _two_loops(shift_m: float) -> BSplinePath:
    """Two passes of a 4-leg lawn-mower (legs 80 m long, 26.5 m apart, joined by half
    circles; control points about every 4 m) with a wide half circle back to its start, the
    second pass moved ``shift_m`` north as a drifting pattern's next loop is."""
    r, x = 26.5 / 2.0, np.arange(0.0, 80.0 + 1e-9, 4.0)
    pts = [
        np.column_stack((x, np.zeros_like(x))),
        _arc((80.0, r), r, -90.0, 90.0, 12),  # left turn onto leg 2
        np.column_stack((x[::-1], np.full_like(x, 2 * r))),
        _arc((0.0, 3 * r), r, -90.0, -270.0, 12),  # right turn onto leg 3
        np.column_stack((x, np.full_like(x, 4 * r))),
        _arc((80.0, 5 * r), r, -90.0, 90.0, 12),
        np.column_stack((x[::-1], np.full_like(x, 6 * r))),
        _arc((0.0, 3 * r), 3 * r, 90.0, 270.0, 32),  # back to the start, heading east
    ]
    one = np.vstack(pts)
    return BSplinePath(np.vstack((one, one + np.array([0.0, shift_m]))))


def test_a_later_loop_passing_close_does_not_blank_the_offset_targets():
    reference = _two_loops(shift_m=2.0)  # the next loop 2 m north: within 0.8 x 5 m
    gamma = np.arange(0.0, reference.gamma_max, 0.25)
    whole = offset_points(reference, gamma, 5.0, -5.0, 0.0)
    local = offset_points(reference, gamma, 5.0, -5.0, 0.0, local_m=20.0)
    lost_whole = float(np.mean(~np.isfinite(whole).all(axis=1)))
    lost_local = float(np.mean(~np.isfinite(local).all(axis=1)))
    # measured: 43 % of the targets blanked by the whole pattern (the first loop), none by
    # its own bends
    assert lost_whole > 0.35
    assert lost_local < 0.01
    # where both are finite they are the same points
    both = np.isfinite(whole).all(axis=1) & np.isfinite(local).all(axis=1)
    assert np.array_equal(whole[both], local[both])


def test_a_vessels_search_path_starts_beside_the_drones():
    """The vessel's search-phase path (``boundary=False``) starts 5 m to the left of the
    pattern's start, as eq. 67's formation puts it; before, with the later loop blanking the
    first loop's targets, the fit's extrapolation put it up to 292 m away (corpus job 49)."""
    reference = _two_loops(shift_m=2.0)
    smoothing = FormationConfig(curvature_limit="smooth")  # named: constrain starts it behind
    path = OffsetPathBuilder(5.0, -5.0, smoothing).build(reference, boundary=False)
    start = reference.position(0.0)[:2]
    d1 = reference.first_derivative(np.atleast_1d(0.0))[0][:2]
    left = np.array([-d1[1], d1[0]]) / np.hypot(*d1)
    assert np.hypot(*(path.position(0.0)[:2] - (start + 5.0 * left))) < 0.5  # measured 0.13
    # the path runs through its targets along the whole first loop
    g = np.arange(0.0, 0.5 * reference.gamma_max, 0.25)
    target = offset_points(reference, g, 5.0, -5.0, 0.0, local_m=20.0)
    ok = np.isfinite(target).all(axis=1)
    miss = np.hypot(*(path.position(g[ok])[:, :2] - target[ok]).T)
    assert miss.max() < 0.9, miss.max()  # measured 0.60 m


def test_a_constrained_vessels_search_path_starts_behind_without_a_cusp():
    """With the curvature constrained, the vessel 5 m behind the pattern's start stands on the
    start tangent's straight continuation (as the closed targets do), not on the start point:
    clamped there, its first 1.25 gammas of targets were one point and the fit turned in a
    cusp (2e19 x the 4 m limit on corpus job 23, 6e24 x on job 77)."""
    reference = _two_loops(shift_m=2.0)
    constrained = FormationConfig(curvature_limit="constrain")
    path = OffsetPathBuilder(5.0, -5.0, constrained).build(reference, boundary=False)
    start = reference.position(0.0)[:2]
    d1 = reference.first_derivative(np.atleast_1d(0.0))[0][:2]
    ahead = d1 / np.hypot(*d1)
    left = np.array([-ahead[1], ahead[0]])
    behind = start - 5.0 * ahead + 5.0 * left
    # measured: 5e-10 m off (5.5 m before, on the start point); on the straight first leg, a
    # steady speed and no bend (before: the speed down to 3e-4 of its median, 3e5 x the limit)
    assert np.hypot(*(path.position(0.0)[:2] - behind)) < 1e-6
    g = np.linspace(0.0, 3.0, 3001)
    speed = np.hypot(*path.first_derivative(g)[:, :2].T)
    assert speed.min() > 0.99 * np.median(speed)
    assert np.abs(path.curvature(g)).max() < 1e-6
