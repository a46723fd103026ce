"""The guide points a lost or approaching drone plans through, against plane geometry."""

import math

import numpy as np
import pytest

from encircle.missions.boundary_follower import _edge_direction
from encircle.planning.continuation import join_line
from encircle.planning.pointcloud import bounded_join


def _headings(start, pts):
    steps = np.diff(np.vstack((start, pts)), axis=0)
    return np.unwrap(np.arctan2(steps[:, 1], steps[:, 0]))


@pytest.mark.parametrize("distance", [15.0, 40.0, 120.0])
def test_join_line_meets_the_line_at_a_bounded_angle_and_follows_it(distance):
    """Head-on at the line y = 0 from ``distance`` below it: the turn never exceeds 1/R, the
    path meets the line at 45 degrees or less, and ends on it heading along it."""
    radius = 12.0
    start = np.array([0.0, -distance])
    pts = join_line(
        start, math.pi / 2, np.zeros(2), np.array([1.0, 0.0]), radius, 2 * distance + 80.0
    )
    psi = _headings(start, pts)
    assert np.max(np.abs(np.diff(psi))) <= 1.0 / radius + 1e-9
    near = np.abs(pts[:, 1]) < 2.0
    assert near.any()
    first = int(np.argmax(near))
    assert abs(psi[first]) <= math.radians(45.0) + 1e-6
    assert abs(pts[-1, 1]) < 0.05 and abs(psi[-1]) < math.radians(1.0)
    assert np.all(pts[:, 1] < 2.0)  # it does not overshoot the line by more than the turn


def test_join_line_turns_round_when_the_line_runs_the_other_way():
    """Flying -x above the line that runs +x: a U-turn of radius R, then the line."""
    radius = 10.0
    start = np.array([0.0, 30.0])
    pts = join_line(start, math.pi, np.zeros(2), np.array([1.0, 0.0]), radius, 150.0)
    psi = _headings(start, pts)
    assert np.max(np.abs(np.diff(psi))) <= 1.0 / radius + 1e-9
    assert abs(pts[-1, 1]) < 0.05
    assert math.cos(psi[-1]) > math.cos(math.radians(1.0))


@pytest.mark.parametrize("side, expected", [("right", 1.0), ("left", -1.0)])
def test_edge_direction_puts_the_spill_on_its_side(side, expected):
    """An edge along x with the spill below it (y < 0): with the spill on the right the
    encircling runs +x; on the left, -x."""
    rng = np.random.default_rng(0)
    edge = np.column_stack((np.linspace(-10, 10, 40), rng.normal(0.0, 0.2, 40)))
    t = _edge_direction(edge, np.zeros(2), np.array([0.0, -15.0]), side)
    assert t is not None
    assert t[0] == pytest.approx(expected, abs=0.01)
    assert _edge_direction(edge[:2], edge[0], np.array([0.0, -15.0]), side) is None


def _edge_chain(p_s, xs):
    """``p_s`` then points of the edge x = 10 at heights ``xs`` (in order of travel, +y)."""
    return np.vstack((p_s, np.column_stack((np.full(len(xs), 10.0), xs))))


def test_bounded_join_drops_the_points_abeam():
    """p_s 10 m west of an edge running north, heading north-east: the points of the chain
    with y < 10 make a chord more than 45 degrees off the edge; the first kept is at y = 10
    (chord at 45 degrees to both the heading and the edge)."""
    ordered = _edge_chain(np.zeros(2), np.arange(-2.0, 40.0, 0.5))
    kept = bounded_join(ordered, math.radians(45.0), 45.0)
    assert np.array_equal(kept[0], ordered[0])
    assert kept[1, 1] == pytest.approx(10.0, abs=0.5)  # 45 degrees exactly: either side
    assert np.array_equal(kept[1:], ordered[ordered[:, 1] >= kept[1, 1]])


def test_bounded_join_keeps_a_chain_ahead_and_a_corner():
    """On the edge (p_s just below the chain's start, heading along it) nothing is dropped;
    nor when the edge turns a right angle just ahead (the chord to the first point runs along
    the chain)."""
    along = _edge_chain(np.array([10.0, -1.0]), np.arange(0.0, 30.0, 0.5))
    assert np.array_equal(bounded_join(along, math.pi / 2, 45.0), along)
    corner = np.vstack(
        (
            [[10.0, -3.0]],
            np.column_stack((np.full(6, 10.0), np.arange(0.0, 3.0, 0.5))),
            np.column_stack((np.arange(10.5, 30.0, 0.5), np.full(39, 3.0))),
        )
    )
    assert np.array_equal(bounded_join(corner, math.pi / 2, 45.0), corner)
    assert np.array_equal(
        bounded_join(
            _edge_chain(np.zeros(2), np.arange(-2.0, 40.0, 0.5)), math.radians(45.0), 180.0
        )[1],
        [10.0, -2.0],
    )
