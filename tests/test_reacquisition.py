"""A drone that lost the boundary after first sight and sees it again: it flies onto the edge
the way the encircling goes (beyond the paper: issue 12's reacquisition)."""

import math

import numpy as np
import pytest

from encircle.config.loading import load_scenario
from encircle.perception.camera import CameraPose
from encircle.perception.geometric import geometric_detection
from encircle.planning.planner import refusal_kind
from encircle.sim.engine import Simulation


def _flown(duration_s: float) -> Simulation:
    """paper-encircle (geometric camera, ideal navigation, no log) flown for ``duration_s``."""
    sc = load_scenario(
        "paper-encircle",
        [
            "vehicles[0].camera.render.mode=geometry",
            "simulation.navigation=ideal",
            "outputs.mcap=false",
        ],
        duration_s=duration_s,
    )
    sim = Simulation(sc)
    sim.run()
    return sim


@pytest.fixture
def lost_drone():
    """paper-encircle flown to 40 s (first sight at 26 s), then declared lost at 40 s."""
    sim = _flown(40.0)
    follower = sim.mission.follower
    assert follower.first_sight_t is not None
    t = 40.0
    follower.lost_since = follower.last_seen_t = t - 10.0
    follower.planner.reacquiring = True
    follower.planner._last_t = None  # the rate limit: this frame may re-plan
    return sim, follower, t


def _frame(follower, t, square):
    position, (roll, pitch, yaw) = follower.drone.estimated_pose(t)
    pose = CameraPose(tuple(position), roll, pitch, yaw, follower.drone.gimbal_tilt_at(t))
    return geometric_detection(follower.planner.camera, pose, [square])


def _square(origin, along, inward, length=200.0, depth=200.0):
    """A spill whose edge runs from ``origin`` along ``along``, the spill on ``inward``."""
    o, a, n = (np.asarray(v, dtype=float) for v in (origin, along, inward))
    return np.array(
        [o - length * a, o + length * a, o + length * a + depth * n, o - length * a + depth * n]
    )


def _heading(path, gamma):
    d1 = path.first_derivative(np.atleast_1d(gamma))[0]
    return np.array([d1[0], d1[1]]) / math.hypot(d1[0], d1[1])


def _line_distance(points, origin, along):
    rel = np.asarray(points) - origin
    return np.abs(rel[:, 0] * along[1] - rel[:, 1] * along[0])


def test_an_edge_with_the_spill_on_the_wrong_side_is_joined_turning_round(lost_drone):
    """The edge runs 7 m ahead of the drone's re-planning point, parallel to its heading, with
    the spill on its left (paper-encircle keeps it on the right): the planner finds no arm to
    take (every arm has the spill on the wrong side). The lost drone plans a turn onto the
    edge, and the plan ends running along it the other way, the spill on its right."""
    sim, follower, t = lost_drone
    spline = follower.planner.spline
    gamma_s, _ = spline.replanning_start(follower.drone.gamma_at(t))
    p_s = spline.path().position(float(gamma_s))[:2]
    h = _heading(spline.path(), float(gamma_s))
    left = np.array([-h[1], h[0]])
    origin = p_s + 7.0 * left
    square = _square(origin, h, left)  # spill on the left of the heading
    detection = _frame(follower, t, square)
    assert len(detection.pixels) > 50
    outcome = follower.on_detection(detection, t, sim.network)
    assert refusal_kind(outcome.boundary_refused) == "wrong_side", outcome.boundary_refused
    assert outcome.kind == "approach" and outcome.result.updated
    path = outcome.result.path
    end = path.gamma_max
    g = np.linspace(end - 3.0, end, 20)
    # the plan's last metres run back along the edge (the spill on the right) and on it
    # measured: 2.2 degrees off the edge, within 0.81 m of it
    assert float(_heading(path, end - 1.0) @ -h) > math.cos(math.radians(5.0))
    assert _line_distance(path.position(g)[:, :2], origin, h).max() < 1.0


def test_an_edge_too_far_to_start_on_is_flown_onto(lost_drone):
    """The edge crosses 25 m ahead (farther than the 10 m a first plan needs): the lost drone
    flies onto it instead of searching on (before: a search turn or the stale path)."""
    sim, follower, t = lost_drone
    spline = follower.planner.spline
    gamma_s, _ = spline.replanning_start(follower.drone.gamma_at(t))
    p_s = spline.path().position(float(gamma_s))[:2]
    h = _heading(spline.path(), float(gamma_s))
    right = np.array([h[1], -h[0]])
    origin = p_s + 25.0 * h
    square = _square(origin, right, h)  # the spill beyond the edge, ahead
    outcome = follower.on_detection(_frame(follower, t, square), t, sim.network)
    assert refusal_kind(outcome.boundary_refused) == "too_far_to_start", outcome.boundary_refused
    assert outcome.kind == "approach" and outcome.result.updated
    path = outcome.result.path
    end = path.gamma_max
    # the plan ends on the edge, along it with the spill (ahead, beyond it) on the right
    # measured: 0.15 degrees off the edge, within 0.63 m of it
    assert float(_heading(path, end - 1.0) @ -right) > math.cos(math.radians(3.0))
    tail = path.position(np.linspace(end - 3.0, end, 20))[:, :2]
    assert _line_distance(tail, origin, right).max() < 0.8


def test_a_join_whose_edge_leaves_the_view_gives_way_to_the_search(lost_drone):
    """The lost drone flies onto an edge seen 25 m ahead; the next frame shows nothing (a
    sliver that was glimpsed, or the turn took the edge out of view): it turns back to search
    at once instead of flying the rest of the join into empty sea."""
    from encircle.perception.detection import Detection

    sim, follower, t = lost_drone
    spline = follower.planner.spline
    gamma_s, _ = spline.replanning_start(follower.drone.gamma_at(t))
    p_s = spline.path().position(float(gamma_s))[:2]
    h = _heading(spline.path(), float(gamma_s))
    square = _square(p_s + 25.0 * h, np.array([h[1], -h[0]]), h)
    assert follower.on_detection(_frame(follower, t, square), t, sim.network).kind == "approach"
    outcome = follower.on_detection(Detection.empty(), t + 1.0, sim.network)
    assert outcome.kind == "search" and outcome.result.updated


def test_an_approach_whose_spill_leaves_the_view_turns_back_to_search():
    """Before first sight: the drone plans an approach onto an edge seen 40 m ahead, then no
    frame shows the spill. For ``lost_after_s`` it flies the approach; then it turns back to
    where it saw the spill, instead of flying the approach and its straight extrapolation on
    until the operating area's edge (039-ragged-375m seed 0 under constrain: 600 s, out of
    the area)."""
    from encircle.perception.detection import Detection

    sim = _flown(3.0)
    follower = sim.mission.follower
    assert follower.first_sight_t is None
    t = 3.0
    drone = follower.drone
    gamma = drone.gamma_at(t)
    p = drone.reference.position(gamma)[:2]
    h = _heading(drone.reference, gamma)
    # an edge across the track 40 m ahead (the spill beyond it), far from the real spill
    square = _square(p + 40.0 * h, np.array([h[1], -h[0]]), h)
    outcome = follower.on_detection(_frame(follower, t, square), t, sim.network)
    assert outcome.kind == "approach" and outcome.result.updated
    seen = p + 45.0 * h  # inside the spill, 5 m beyond the edge
    lost_after = follower.planner.config.lost_after_s
    kinds = []
    for k in range(1, int(lost_after) + 2):
        follower.planner._last_t = None
        out = follower.on_detection(Detection.empty(), t + k, sim.network)
        kinds.append(out.kind if out.result.updated else "held")
    # held while out of view for less than lost_after_s (6 s), a search plan at 6 s
    assert kinds == ["held"] * (int(lost_after) - 1) + ["search", "held"], kinds
    assert follower.first_sight_t is None
    # the search plan turns towards where the spill was seen: its end is nearer to that
    # point than its start (the straight run on would pass it)
    path = drone.reference
    start, end = path.position(path.gamma_min)[:2], path.position(path.gamma_max)[:2]
    assert np.hypot(*(end - seen)) < np.hypot(*(start - seen))
