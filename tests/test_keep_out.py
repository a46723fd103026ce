"""Keep-out zones round charted obstacles (issue 16): a vessel's offset path bends round a
moored ship, runs along a quay as close as its keep-out allows, and is unchanged elsewhere;
checked by distances computed with shapely from the obstacles as given."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from encircle.config.loading import load_scenario
from encircle.errors import ScenarioError
from encircle.geometry.paths import BSplinePath
from encircle.geometry.periodic import PeriodicBSplinePath
from encircle.planning.closed import fit_periodic_bspline, periodic_offset
from encircle.planning.keepout import KeepOut
from encircle.planning.offset import FormationConfig, OffsetPathBuilder

R, OFFSET = 40.0, 5.0  # a round spill of radius 40 m, the vessel 5 m outside
N_CONTROL = 60


def _circle() -> PeriodicBSplinePath:
    th = np.linspace(0.0, 2 * np.pi, 600, endpoint=False)
    pts = np.column_stack((R * np.cos(th), R * np.sin(th)))  # anticlockwise: outside is right
    return PeriodicBSplinePath(fit_periodic_bspline(pts, N_CONTROL, 0.0, 0.01).control_points)


def _samples(path) -> np.ndarray:
    return path.position(np.linspace(0.0, N_CONTROL, 20000, endpoint=False))[:, :2]


def test_without_obstacles_the_offset_is_a_circle_of_r_plus_the_offset():
    r = np.hypot(*_samples(periodic_offset(_circle(), -OFFSET)).T)
    assert r.min() == pytest.approx(R + OFFSET, abs=0.01)
    assert r.max() == pytest.approx(R + OFFSET, abs=0.01)


@pytest.mark.parametrize(
    "obstacle, where",
    [
        (shapely.Point(47.0, 0.0).buffer(4.0, quad_segs=32), "a ship across the offset path"),
        (shapely.box(43.0, -100.0, 200.0, 100.0), "a quay 3 m off the spill's edge"),
        (shapely.Point(0.0, -46.0).buffer(1.0, quad_segs=32), "a buoy on the offset path"),
    ],
)
def test_the_offset_path_keeps_its_keep_out_from_an_obstacle_and_its_offset_elsewhere(
    obstacle, where
):
    """Keep-out 3 m with 1.5 m of margin: the fitted path stays at least 4.25 m clear (the
    refit's check, keep-out plus margin less 0.25 m); measured 4.58 / 4.55 / 4.53 m. Beyond
    15 m of the obstacle's zone the path is the plain offset within 0.1 m (measured 0.036)."""
    keep = KeepOut(obstacle, 3.0, 1.5)
    pts = _samples(periodic_offset(_circle(), -OFFSET, keep_out=keep))
    clearance = shapely.distance(obstacle, shapely.points(pts))
    assert clearance.min() >= 4.25, where
    assert clearance.min() <= 4.8, where  # bent round it, not far out of the way
    far = clearance > 4.5 + 15.0
    assert far.sum() > 0.5 * len(pts)
    np.testing.assert_allclose(np.hypot(*pts[far].T), R + OFFSET, atol=0.1)


def test_a_point_on_land_goes_to_the_edge_of_the_zone():
    quay = shapely.box(0.0, 0.0, 100.0, 20.0)
    keep = KeepOut(quay, 3.0, 1.5)
    moved = keep.push(np.array([[50.0, 2.0], [50.0, 25.0], [50.0, -2.0], [np.nan, 1.0]]))
    assert moved[0] == pytest.approx([50.0, -4.5], abs=0.05)  # on land, nearest face: south
    assert moved[1] == pytest.approx([50.0, 25.0])  # 5 m clear: stays
    assert moved[2] == pytest.approx([50.0, -4.5], abs=1e-9)  # 2 m off: straight out
    assert np.isnan(moved[3, 0]) and moved[3, 1] == 1.0  # not a point: left as it is


def test_an_open_offset_path_bends_round_a_buoy_and_rejoins_its_offset():
    """A straight reference along x; the vessel 5 m to its right; a buoy of 1 m radius on that
    line: the grown offset path passes it at least 4.25 m clear (measured 4.48 m) and is
    within 0.1 m of its -5 m offset from 20 m before to 20 m after (measured 0.028 m)."""
    line = np.column_stack((np.linspace(-10.0, 130.0, 36), np.zeros(36)))
    reference = BSplinePath(line)
    builder = OffsetPathBuilder(-OFFSET, 0.0, FormationConfig())
    buoy = shapely.Point(60.0, -5.0).buffer(1.0, quad_segs=32)
    builder.keep_out = KeepOut(buoy, 3.0, 1.5)
    path = builder.build(reference)
    g = np.linspace(path.gamma_min, path.gamma_max, 4000)
    pts = path.position(g)[:, :2]
    clearance = shapely.distance(buoy, shapely.points(pts))
    assert clearance.min() >= 4.25
    away = (np.abs(pts[:, 0] - 60.0) > 20.0) & (pts[:, 0] > 0.0) & (pts[:, 0] < 110.0)
    np.testing.assert_allclose(pts[away, 1], -OFFSET, atol=0.1)


def test_an_obstacle_is_one_shape_or_refused_naming_the_field():
    sc = load_scenario("encircle-harbour")
    assert [o.name for o in sc.world.obstacles] == ["quay", "moored ship", "mooring buoy"]
    with pytest.raises(ScenarioError, match=r"world\.obstacles\[0\].*exactly one"):
        load_scenario(
            "paper-encircle",
            ["world.obstacles=[{name: x, center: [0, 0], radius_m: 1, points: [[0, 0], [1, 0]]}]"],
        )
    with pytest.raises(ScenarioError, match=r"world\.obstacles\[0\].*3 vertices"):
        load_scenario("paper-encircle", ["world.obstacles=[{name: x, points: [[0, 0], [1, 0]]}]"])
    assert math.isfinite(sc.vehicles[1].limits.keep_out_m)


def test_the_harbour_vessels_keep_clear_of_the_quay_the_ship_and_the_buoy():
    """encircle-harbour, seed 2, 450 s (the boundary closes at about 255 s; both vessels are
    then on the closed path, one past the quay): no record tick with a vessel inside its
    3 m keep-out. Over 20 full missions (scripts/team_seeds.py harbour) all 20 keep clear, the
    least clearance 3.23 m on seed 0 (docs/results.md, session 14)."""
    from encircle.runner import run_scenario

    metrics = run_scenario(load_scenario("encircle-harbour", seed=2, duration_s=450.0))[1]
    enc = metrics["encircling"]
    assert enc["team"]["closed_at_s"] is not None
    assert enc["keep_out_violations"] == 0
    assert min(enc["obstacle_clearance_m"].values()) > 3.0


def _least(obstacle, path) -> float:
    return float(shapely.distance(obstacle, shapely.points(_samples(path))).min())


def test_a_vessel_refuses_a_closed_path_whose_offset_enters_its_keep_out_zone():
    """A closed-path update whose vessel offset would still run through a quay after the
    refit (a map folded near one turned its normals: encircle-harbour seed 15 with a 3 m
    margin, 9 m onto the quay) is refused while the path the vessel follows is clear; one that
    keeps clear is taken, and its offset built once."""
    from types import SimpleNamespace

    from encircle.missions.perimeter import PerimeterTeam

    quay = shapely.box(-100.0, 52.0, 100.0, 80.0)  # 7 m beyond the offset circle's top
    keep = KeepOut(quay, 3.0, 2.5)
    circle = _circle()
    team = SimpleNamespace(refused_updates={}, _built={})
    vessel = SimpleNamespace(name="v", kind="asv", keep_out=keep)
    make = PerimeterTeam._path_maker(team, vessel, -OFFSET)
    vessel.path = make(circle)
    assert shapely.distance(quay, shapely.points(_samples(vessel.path))).min() > 3.0
    # what a folded map's offset looked like: its top 10 m onto the quay
    folded = PeriodicBSplinePath(circle.closed_points * np.array([1.0, 1.0]) + [0.0, 17.0])
    vessel.path_maker = lambda ref: folded if ref is folded else make(ref)
    assert PerimeterTeam._enters_keep_out(team, vessel, folded)
    assert team.refused_updates == {"v": 1}
    # clear of the keep-out zone (3 m) but 3.5 m from the quay, short of the zone and half the
    # margin (4.25 m), and closer than the path followed (7 m): refused too
    top = _least(quay, circle)  # the reference circle's own distance (12 m)
    near = PeriodicBSplinePath(circle.closed_points + np.array([0.0, top - 3.5]))
    vessel.path_maker = lambda ref: ref if ref is near else make(ref)
    assert _least(quay, near) == pytest.approx(3.5, abs=0.05)
    assert PerimeterTeam._enters_keep_out(team, vessel, near)
    assert team.refused_updates == {"v": 2}
    # ... but taken by a vessel whose own path is as near: no worse than what it follows
    followed, vessel.path = vessel.path, near
    nearer = PeriodicBSplinePath(circle.closed_points + np.array([0.0, top - 3.2]))
    vessel.path_maker = lambda ref: ref if ref is nearer else make(ref)
    assert not PerimeterTeam._enters_keep_out(team, vessel, near)
    assert PerimeterTeam._enters_keep_out(team, vessel, nearer)  # 3.2 m: worse, refused
    vessel.path = followed
    # the map where it was: taken, and the offset set_reference asks for is the one checked
    vessel.path_maker = make
    assert not PerimeterTeam._enters_keep_out(team, vessel, circle)
    checked = team._built["v"][1]
    assert make(circle) is checked and team._built == {}
    assert make(circle) is not checked  # built afresh when not just checked
