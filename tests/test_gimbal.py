"""The camera's gimbal tilt (issue 16, keeping the boundary in view): eqs. 49-52 with a tilted
camera against pixels computed by hand, the governor's decisions on synthetic frames, the tilt
a stamped frame was taken with (the plan report carrying it: tests/test_transport.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from encircle.perception.camera import Camera, CameraPose
from encircle.planning.gimbal import GimbalConfig, GimbalGovernor

FX = 381.4  # the paper's camera (vehicles/params/paper_camera.py)
CX, CY = 320.5, 240.5
OFFSET_Z = -0.021  # the mount is 21 mm below the centre of mass


def test_tilted_straight_down_a_pixel_maps_to_the_sea_by_hand():
    """Mount -45 deg, tilt -45 deg: the optical axis points down, image right is body right
    (world -y at yaw 0) and image down is body backward (world -x). A pixel (cx + a fx,
    cy + b fy) looks along (a, b, 1) in the camera frame: on the sea at (-b H, -a H), with H
    the camera's height (the drone's less 21 mm)."""
    h = 30.0
    pose = CameraPose((5.0, -2.0, h), gimbal_tilt_deg=-45.0)
    cam_h = h + OFFSET_Z
    a = np.array([0.0, 0.4, -0.3, 0.7])
    b = np.array([0.0, -0.2, 0.5, 0.6])
    pixels = np.column_stack((CX + a * FX, CY + b * FX))
    pts, keep = Camera().pixel_to_plane(pixels, pose)
    assert keep.all()
    expected = np.column_stack((5.0 - b * cam_h, -2.0 - a * cam_h))
    np.testing.assert_allclose(pts, expected, atol=1e-9)


def test_a_tilt_turns_the_view_as_a_pitch_would_by_hand():
    """The principal point's ray pitched down by mount + tilt meets the sea H / tan(pitch)
    ahead; at yaw 90 deg, ahead is north."""
    h = 30.0
    for tilt in (0.0, -15.0, -30.0):
        pose = CameraPose((0.0, 0.0, h), yaw=math.pi / 2, gimbal_tilt_deg=tilt)
        pts, _ = Camera().pixel_to_plane([[CX, CY]], pose)
        ahead = (h + OFFSET_Z) / math.tan(math.radians(45.0 - tilt))
        np.testing.assert_allclose(pts[0], [0.0, ahead], atol=1e-9)


def test_the_view_begins_under_the_drone_once_its_bottom_row_looks_behind():
    h = 30.0
    level = Camera().nearest_visible_m(CameraPose((0.0, 0.0, h)))
    # the bottom row's centre, (479 - cy) / fy below the axis, 45 deg below the horizon
    depression = math.radians(45.0) + math.atan((479.0 - CY) / FX)
    assert level == pytest.approx((h + OFFSET_Z) / math.tan(depression), abs=1e-9)
    assert Camera().nearest_visible_m(CameraPose((0.0, 0.0, h), gimbal_tilt_deg=-45.0)) == 0.0


def _line(x0: float, x1: float, n: int = 50) -> np.ndarray:
    return np.column_stack((np.linspace(x0, x1, n), np.zeros(n)))


def _governor(**kw) -> GimbalGovernor:
    return GimbalGovernor(GimbalConfig(mode="tilt", **kw), Camera())


POSE = CameraPose((0.0, 0.0, 30.0))  # heading east


def test_the_governor_tilts_down_while_the_boundary_is_out_of_view_and_stops_at_its_limit():
    g = _governor(step_deg=15.0, max_tilt_deg=40.0)
    tilts = [g.decide(t, False, np.zeros((0, 2)), POSE) for t in range(4)]
    assert tilts == [-15.0, -30.0, -40.0, -40.0]
    # in view, but the planner placed no points (a frame too soon after the last plan): hold
    assert g.decide(4.0, True, np.zeros((0, 2)), POSE) == -40.0
    assert g.decide(5.0, True, np.array([[1.0, 2.0], [np.nan, 0.0]]), POSE) == -40.0


def test_the_governor_tilts_back_up_only_while_the_view_up_would_keep_the_boundary():
    """From 30 m: one step up from -30 deg the view runs from about 1 m behind the drone to
    56 m ahead (the mount's -45 deg plus -15, 32 deg of half field of view each way), and at
    the mount's pitch from 7 m to 132 m ahead. A stretch from 8 to 30 m ahead stays in view
    at every tilt; one from 10 m behind to 5 m ahead would keep 6 m: hold."""
    g = _governor(step_deg=15.0, min_visible_m=20.0, hold_s=5.0)
    for t in (0.0, 1.0):
        g.decide(t, False, np.zeros((0, 2)), POSE)
    assert g.tilt_deg == -30.0
    ahead, under = _line(8.0, 30.0), _line(-10.0, 5.0)
    tilted = [replace(POSE, gimbal_tilt_deg=-30.0), replace(POSE, gimbal_tilt_deg=-15.0)]
    assert [g.decide(t, True, ahead, tilted[0]) for t in (2.0, 3.0, 6.0)] == [-30.0] * 3
    assert g.decide(7.0, True, ahead, tilted[0]) == -15.0  # in view since t = 2 s: 5 s held
    assert g.decide(8.0, True, under, tilted[1]) == -15.0  # would be lost: the hold restarts
    assert [g.decide(t, True, ahead, tilted[1]) for t in (9.0, 13.0)] == [-15.0, -15.0]
    assert g.decide(14.0, True, ahead, tilted[1]) == 0.0
    assert g.decide(30.0, True, ahead, POSE) == 0.0  # never above the mount's pitch
    for t in (31.0, 40.0):  # under the drone: in view straight down, never tilted up
        g.decide(t, False, np.zeros((0, 2)), POSE)
    down = replace(POSE, gimbal_tilt_deg=-30.0)
    assert [g.decide(t, True, under, down) for t in np.arange(41.0, 60.0)] == [-30.0] * 19


def test_a_stamped_frame_gets_the_tilt_that_held_when_it_was_taken():
    from encircle.config.loading import load_scenario
    from encircle.sim.engine import Simulation

    sim = Simulation(load_scenario("encircle-dynamic-altitude", [], duration_s=1.0))
    drone = next(a for a in sim.agents if a.kind == "quadrotor")
    assert drone.gimbal_tilt_at(0.5) == 0.0
    drone.set_gimbal(-15.0, 10.0)
    drone.set_gimbal(-30.0, 11.0)
    assert [drone.gimbal_tilt_at(t) for t in (9.9, 10.0, 10.5, 11.2)] == [0.0, -15.0, -15.0, -30.0]
    assert drone.gimbal_tilt_deg == -30.0


def _nadir_mission(duration_s: float, seed: int):
    """encircle-dynamic-altitude (the deep crescent) with the camera held straight down from
    first sight on (a governor that always answers the full tilt), and each frame's planner
    points with their distance to the true boundary when the frame was handled."""
    import shapely

    from encircle.config.loading import load_scenario
    from encircle.sim.engine import Simulation

    sets = [
        "vehicles[0].camera.gimbal.mode=tilt",
        "vehicles[0].camera.render.mode=geometry",
        "vehicles[0].altitude_control.mode=fixed",
    ]
    sim = Simulation(
        load_scenario("encircle-dynamic-altitude", sets, seed=seed, duration_s=duration_s)
    )
    mission = sim.mission
    follower = mission.follower
    follower.gimbal.decide = lambda t, in_view, points, pose, lost_since=None: -45.0
    handle, seen = follower.on_detection, []

    def on_detection(detection, t, *args, **kw):
        tilt = follower.drone.gimbal_tilt_deg
        out = handle(detection, t, *args, **kw)
        if tilt == -45.0 and len(out.result.points):
            d = shapely.distance(mission.ring, shapely.points(out.result.points))
            seen.append(float(np.median(d)))
        return out

    follower.on_detection = on_detection
    return sim.run(), np.array(seen)


@pytest.mark.parametrize(
    "seed, duration_s, median_m, p90_m", [(0, 75.0, 0.45, 0.6), (2, 100.0, 1.5, 1.8)]
)
def test_frames_taken_straight_down_place_the_boundary_where_it_is(
    seed, duration_s, median_m, p90_m
):
    """The planner is given the tilt each frame was taken with: the points of frames taken
    straight down lie on the true edge, within the navigation's errors (measured: each
    frame's median distance, median over frames 0.31 m and 1.31 m, 90th percentile 0.43 and
    1.55 m; the same frames untilted 0.42 and 2.27 m, their points farther ahead). Ignoring
    the tilt would put them about 30 m off (the principal point's ground point moves from
    under the drone to 30 m ahead)."""
    _, medians = _nadir_mission(duration_s, seed)
    assert len(medians) >= 50
    assert np.median(medians) < median_m
    assert np.percentile(medians, 90) < p90_m


@pytest.mark.parametrize(
    "sets, says",
    [
        (["vehicles[0].camera.gimbal.max_tilt_deg=60"], "would look behind the drone; at most 45"),
        (["vehicles[0].camera.gimbal.step_deg=0"], "step_deg: must be > 0"),
        (["vehicles[0].camera.gimbal.mode=pan"], "gimbal.mode: must be one of"),
    ],
)
def test_a_gimbal_that_would_look_behind_or_a_bad_value_is_refused_naming_the_field(sets, says):
    from encircle.config.loading import load_scenario
    from encircle.errors import ScenarioError

    with pytest.raises(ScenarioError, match=says):
        load_scenario("encircle-dynamic-altitude", ["vehicles[0].camera.gimbal.mode=tilt", *sets])


def test_a_drone_lost_long_enough_searches_with_the_camera_looking_ahead():
    """Lost since t = 100 s: out of view, the camera tilts down as ever for the first 20 s
    (the edge may be under the drone), then goes back to the mount's pitch to search."""
    g = _governor(step_deg=15.0, search_after_s=20.0)
    nothing = np.zeros((0, 2))
    assert [g.decide(t, False, nothing, POSE, 100.0) for t in (100.0, 101.0, 119.0)] == [
        -15.0,
        -30.0,
        -45.0,
    ]
    assert g.decide(120.0, False, nothing, POSE, 100.0) == 0.0
    assert g.decide(121.0, False, nothing, POSE, 100.0) == 0.0  # it stays up while searching
    assert g.decide(122.0, False, nothing, POSE, None) == -15.0  # not lost: down again


def test_a_drone_lost_long_enough_sweeps_its_camera_from_ahead_to_straight_down():
    """With when_lost: sweep, after the first 20 s lost it sweeps, a step a frame: back to
    the mount's pitch (the view ahead), down to straight below, and round again."""
    g = _governor(step_deg=15.0, search_after_s=20.0, when_lost="sweep")
    nothing = np.zeros((0, 2))
    assert [g.decide(t, False, nothing, POSE, 100.0) for t in (100.0, 101.0, 119.0)] == [
        -15.0,
        -30.0,
        -45.0,
    ]
    sweep = [g.decide(120.0 + k, False, nothing, POSE, 100.0) for k in range(9)]
    assert sweep == [0.0, -15.0, -30.0, -45.0, 0.0, -15.0, -30.0, -45.0, 0.0]
    assert g.decide(129.5, False, nothing, POSE, None) == -15.0  # not lost: down again


def _beside_edge(follower, behind_m: float, ahead_m: float, off_m: float):
    """A refused frame's points: a straight edge along the drone's re-planning start's heading,
    ``off_m`` to the spill's side, from ``behind_m`` behind it to ``ahead_m`` ahead."""
    from encircle.planning.planner import PlanResult

    spline = follower.planner.spline
    gamma_s, _ = spline.replanning_start(follower.drone.gamma_at(0.0))
    p, d1 = spline.path().derivatives(float(gamma_s), 1)
    along = np.asarray(d1[:2]) / np.hypot(d1[0], d1[1])
    side = np.array([along[1], -along[0]])  # right of the way (paper-encircle's spill side)
    s = np.arange(-behind_m, ahead_m, 0.3)
    edge = np.asarray(p[:2]) + np.outer(s, along) + off_m * side
    reason = "edge behind the re-planning start"
    return PlanResult(None, reason, points=edge, inside=edge[len(s) // 2] + 10.0 * side), edge


def test_a_lost_drone_with_its_camera_down_joins_the_edge_beside_it():
    """paper-encircle after 80 s; a frame shows a straight edge 6 m to the spill's side, from
    25 m behind the re-planning start to 2 m ahead of it (as a camera looking straight down
    from 40 m sees it). Taken with the camera at its mount's pitch (the edge ahead only), the
    rejoin refuses it (under 2 m of edge ahead); taken tilted down, it joins it: a plan
    whose last 10 m lie on the edge's line, along it (measured: 6 mm off, 0.04 deg)."""
    from encircle.config.loading import load_scenario
    from encircle.sim.engine import Simulation

    sim = Simulation(load_scenario("paper-encircle", duration_s=80.0))
    sim.run()
    follower = sim.mission.follower
    refused, edge = _beside_edge(follower, 25.0, 2.0, 6.0)
    gamma_d = follower.drone.gamma_at(80.0)
    ahead = follower._approach(refused, gamma_d, 80.0, rejoin=True, beside=False)
    assert not ahead.updated
    joined = follower._approach(refused, gamma_d, 80.0, rejoin=True, beside=True)
    assert joined.updated
    path = joined.path
    g = np.linspace(path.gamma_max - 2.5, path.gamma_max, 20)  # the last 10 m (4 m a gamma)
    tail, d1 = path.derivatives(g, 1)
    along = (edge[-1] - edge[0]) / np.hypot(*(edge[-1] - edge[0]))
    side = np.array([along[1], -along[0]])
    off = (tail[:, :2] - edge[0]) @ side
    angle = np.degrees(np.arccos(np.clip((d1[:, :2] @ along) / np.hypot(*d1[:, :2].T), -1, 1)))
    assert np.abs(off).max() < 0.01 and angle.max() < 0.1


@pytest.mark.parametrize("level_error_deg", [0.0, 0.1])
def test_a_stabilised_camera_stays_level_while_the_wind_tilts_the_drone(level_error_deg):
    """``camera.gimbal.stabilized``: in 6 m/s of wind the drone rolls and pitches by degrees;
    the camera's true pose keeps its roll and pitch at the gimbal's level error (a normal
    draw per frame: 0 exactly, or a spread of 0.1 deg), and the planner is told level (0),
    never the truth (the same frames unstabilised carry the drone's attitude)."""
    from encircle.config.loading import load_scenario
    from encircle.sim.engine import Simulation

    sets = [
        "vehicles[0].camera.render.mode=geometry",
        "world.wind=[6,0]",
        "vehicles[0].camera.gimbal.stabilized=true",
        f"vehicles[0].camera.gimbal.level_error_deg={level_error_deg}",
    ]
    sim = Simulation(load_scenario("paper-encircle", sets, seed=1, duration_s=60.0))
    mission = sim.mission
    sensor, planner = mission.camera_sensor, mission.follower.planner
    camera_poses, planner_poses, drone_tilts = [], [], []
    detect, update = sensor.detect_geometric, planner.update

    def spy_detect(pose, *args, **kw):
        s = mission.drone.state
        drone_tilts.append(max(abs(s.roll), abs(s.pitch)))
        camera_poses.append((pose.roll, pose.pitch, pose.yaw - s.yaw))
        return detect(pose, *args, **kw)

    def spy_update(detection, pose, *args, **kw):
        planner_poses.append((pose.roll, pose.pitch))
        return update(detection, pose, *args, **kw)

    sensor.detect_geometric, planner.update = spy_detect, spy_update
    sim.run()
    camera = np.degrees(np.array(camera_poses))
    assert len(camera) == 60 and len(planner_poses) == 60
    assert np.degrees(max(drone_tilts)) > 10.0  # measured 15.2 deg (seed 1)
    assert np.all(camera[:, 2] == 0.0)  # the gimbal turns with the drone's heading
    if level_error_deg == 0.0:
        assert np.all(camera[:, :2] == 0.0)
    else:
        assert 0.08 < np.std(camera[:, :2]) < 0.12  # measured 0.097 over 120 draws
    assert all(r == 0.0 and p == 0.0 for r, p in planner_poses)
