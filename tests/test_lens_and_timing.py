"""The camera of the realistic profile (issue 12): a distorted lens that the planner undistorts
with its calibration (checked against OpenCV's own projection), and frames that reach the
planner late, stamped by a camera clock that is off, re-planned with the pose at the stamp."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from encircle.config.loading import load_scenario
from encircle.perception.camera import Camera, CameraPose, Distortion
from encircle.perception.detection import RedThresholdCanny
from encircle.perception.geometric import geometric_detection
from encircle.perception.rendering import FrameRenderer
from encircle.sim.engine import Simulation
from encircle.vehicles.sensors import REALISTIC

LENS = Distortion(**dict(zip(("k1", "k2", "p1", "p2"), REALISTIC.lens_distortion, strict=True)))


def _circle(centre, radius, n=720):
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.column_stack((centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)))


def test_the_lens_projects_as_opencv_does():
    """world_to_pixel through the lens against cv2.projectPoints with the same K, D and pose."""
    camera = Camera(distortion=LENS)
    rng = np.random.default_rng(0)
    for _ in range(5):
        pose = CameraPose(
            (float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)), float(rng.uniform(15, 45))),
            float(rng.uniform(-0.2, 0.2)),
            float(rng.uniform(-0.2, 0.2)),
            float(rng.uniform(-3, 3)),
        )
        ground = np.column_stack((rng.uniform(-40, 80, 200), rng.uniform(-60, 60, 200)))
        world = np.column_stack((ground, np.zeros(200)))
        pix, front = camera.world_to_pixel(world, pose)
        r_cu, t_cu = camera.extrinsics(pose)
        depth = (world @ r_cu.T + t_cu)[:, 2]
        ahead = depth > 1.0
        # within the field of view (where the polynomial is used), OpenCV's model is the same
        in_view = ahead & camera.in_image(pix)
        assert in_view.sum() > 20
        rvec, _ = cv2.Rodrigues(r_cu)
        want, _ = cv2.projectPoints(
            world[in_view], rvec, t_cu, camera.intrinsics.matrix(), LENS.coefficients()
        )
        assert pix[in_view] == pytest.approx(want.reshape(-1, 2), abs=1e-6)
        assert front[in_view].all()


def test_undistortion_inverts_the_lens_over_the_whole_image():
    camera = Camera(distortion=LENS)
    u, v = np.meshgrid(np.arange(0.0, 640.0, 7.0), np.arange(0.0, 480.0, 7.0))
    pixels = np.column_stack((u.ravel(), v.ravel()))
    back, ok = camera.distort(camera.undistort(pixels))
    assert ok.all() and back == pytest.approx(pixels, abs=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_circle_through_the_lens_is_found_where_it_is(seed):
    """A 25 m circle 40 m ahead of the drone at 30 m, rendered through the lens and detected:
    the calibrated planner puts its boundary pixels on the circle (measured median 0.06 m);
    a planner that takes the lens for a pinhole misplaces them by metres (measured 1.5 m)."""
    lensed, pinhole = Camera(distortion=LENS), Camera()
    pose = CameraPose((0.0, 0.0, 30.0), 0.0, 0.0, 0.0)
    circle = _circle((40.0, 0.0), 25.0)
    image = FrameRenderer(lensed, np.random.default_rng(seed)).render_polygons(pose, [circle])
    pixels = RedThresholdCanny().detect(image).pixels
    errors = {}
    for name, camera in (("calibrated", lensed), ("pinhole", pinhole)):
        points, _ = camera.pixel_to_plane(pixels, pose)
        errors[name] = np.abs(np.hypot(points[:, 0] - 40.0, points[:, 1]) - 25.0)
    assert len(errors["calibrated"]) > 800
    assert np.median(errors["calibrated"]) < 0.09
    assert np.median(errors["pinhole"]) > 1.2


@pytest.mark.parametrize("lens", [None, LENS], ids=["pinhole", "lens"])
def test_both_camera_modes_give_the_same_pixels_and_paths(lens):
    """Issue 13's geometric mode against the rendered frame, on the same frames (circles of
    10-30 m whose near edge is 7.5-9.5 m ahead, small tilts, any heading): every geometric
    boundary pixel lies within 1 px of a detected one with a pinhole, 2 px through the lens
    (its resampling moves edges by up to a pixel), but where the boundary grazes the image's
    border, and the paths the planner fits to the two agree (measured with nearest-pixel
    resampling: median distance <= 0.1 m, largest 0.43 m with a pinhole and 0.85 m through the
    lens, at the far end of the view; the bounds hold with bilinear)."""
    from scipy.spatial import cKDTree

    from encircle.geometry.paths import Line
    from encircle.planning.planner import BoundaryPlanner, PlannerConfig

    camera = Camera(distortion=lens)
    rng = np.random.default_rng(0)
    compared = agreed = 0
    apart: list[float] = []
    for i in range(12):
        yaw = rng.uniform(-3, 3)
        pose = CameraPose((0.0, 0.0, 30.0), rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), yaw)
        ahead = np.array([np.cos(yaw), np.sin(yaw)])
        r = rng.uniform(10, 30)
        side = np.array([-ahead[1], ahead[0]]) * rng.uniform(-15, 15)
        spill = _circle(ahead * (r + rng.uniform(7.5, 9.5)) + side, r)
        image = FrameRenderer(camera, np.random.default_rng(i)).render_polygons(pose, [spill])
        detections = (RedThresholdCanny().detect(image), geometric_detection(camera, pose, [spill]))
        from_image, from_geometry = (d.pixels for d in detections)
        gap, _ = cKDTree(from_image).query(from_geometry)
        assert len(from_geometry) > 200
        # beyond that only where the boundary grazes the image's border (measured 3.4 % of
        # one frame's pixels with a pinhole, none through the lens)
        far = np.mean(gap > (1.0 if lens is None else 2.0) + 1e-9)
        assert far <= 0.05
        apart.append(far)
        results = [
            BoundaryPlanner(PlannerConfig(), camera).update(
                d, pose, Line(np.zeros(2), 10 * ahead), 0.0, t=0.0
            )
            for d in detections
        ]
        # at a threshold (the start's reach, the curvature limit) the two may decide apart
        agreed += results[0].updated == results[1].updated
        if not (results[0].updated and results[1].updated):
            continue
        a, b = (res.path for res in results)
        assert a is not None and b is not None
        other = cKDTree(b.position(np.linspace(b.gamma_min, b.gamma_max, 2000)))
        span = np.linspace(max(a.gamma_min, b.gamma_min), min(a.gamma_max, b.gamma_max), 300)
        d, _ = other.query(a.position(span))
        assert np.median(d) < 0.15 and d.max() < (0.6 if lens is None else 1.0)
        compared += 1
    # measured: 5 and 6 frames compared, 9 and 11 of 12 decided alike
    assert compared >= 4 and agreed >= 9
    assert np.median(apart) == 0.0


def test_a_late_frame_is_planned_with_the_pose_at_its_stamp():
    """Frames reach the planner 0.5 s after exposure, stamped 0.1 s late by the camera's clock:
    each is handled 50 ticks after it was taken, with the navigation's pose at the stamp, which
    (noiseless sensors) is where the drone truly was then, not where it is when the frame is
    handled (0.5 m/s x 0.4 s = 0.2 m away)."""
    sc = load_scenario(
        "paper-encircle",
        [
            "simulation.navigation=ideal",
            "simulation.sensor_noise=false",
            "vehicles[0].camera.latency_s=0.5",
            "vehicles[0].camera.time_offset_s=0.1",
            "outputs.animation=false",
        ],
        duration_s=30.0,
    )
    sim = Simulation(sc)
    mission = sim.mission
    drone = mission.drone
    truth: dict[int, np.ndarray] = {}
    handled = []
    tick = drone.on_tick

    def on_tick(ctx):
        truth[ctx.k] = np.array(drone.model.state.position[:2], dtype=float)
        tick(ctx)

    follow = mission.follower.on_frame

    def on_frame(image, t, network, stamp=None):
        handled.append((t, stamp, drone.estimated_pose_at(stamp)[0][:2]))
        return follow(image, t, network, stamp)

    drone.on_tick = on_tick
    mission.follower.on_frame = on_frame
    sim.run()
    assert len(handled) == 30  # frames at 0, 1, ..., 29 s, each handled 0.5 s on
    hz = sc.simulation.physics_hz
    to_stamp, to_now = [], []
    for t, stamp, position in handled[2:]:
        assert t - (stamp - 0.1) == pytest.approx(0.5, abs=1e-9)
        to_stamp.append(np.hypot(*(np.asarray(position) - truth[round(stamp * hz)])))
        to_now.append(np.hypot(*(np.asarray(position) - truth[round(t * hz) - 1])))
    # measured: 1.0 mm from the truth at the stamp; 0.14 m (median 0.19 m) from where it is
    assert np.max(to_stamp) < 0.005
    assert np.min(to_now) > 0.1 and np.median(to_now) > 0.15


def test_a_footprint_bowed_past_the_border_by_the_lens_does_not_crash_the_geometric_mode():
    """A frame from the 40 x 3 evaluation (ragged corpus spill, seed 0) where the footprint's
    chords, bowed past the image's bottom border by the lens and clipped back onto it, made a
    self-touching ring and shapely's union raised (25 of 120 missions failed to run). The
    geometric mode now finds what the rendered frame shows."""
    from pathlib import Path

    from scipy.spatial import cKDTree

    from encircle.perception.camera import Mount

    case = np.load(Path(__file__).parent / "data" / "lens_border_case.npz")
    camera = Camera(mount=Mount(offset_m=(0.0, 0.0, -0.021), pitch_deg=float(case["pitch_deg"])))
    camera = Camera(camera.intrinsics, camera.mount, LENS)
    pose = CameraPose(tuple(case["position"]), *case["attitude"])
    polygon = case["polygon"]
    detection = geometric_detection(camera, pose, [polygon])
    image = FrameRenderer(camera, np.random.default_rng(0)).render_polygons(pose, [polygon])
    rendered = RedThresholdCanny().detect(image)
    assert len(detection.pixels) > 300 and len(rendered.pixels) > 300
    # measured: region areas 12,045 and 12,390 px; 55 of 510 geometric pixels more than 2 px
    # from a detected one, every one of them on the row next to the bottom border, where a
    # sliver of the spill grazes it (the detector drops edges on the border itself)
    assert detection.region_area_px == pytest.approx(rendered.region_area_px, rel=0.05)
    gap, _ = cKDTree(rendered.pixels).query(detection.pixels)
    assert np.median(gap) <= 1.0
    far = detection.pixels[gap > 2.0]
    h = camera.intrinsics.height_px
    assert len(far) < 0.15 * len(gap) and np.all(far[:, 1] >= h - 3)


def test_the_lens_tables_are_shared_by_equal_lenses_only():
    """The remap tables are computed once per lens (they took 0.25 s of every mission's
    build): equal cameras share them, another lens gets its own, and they are read only.
    Each image pixel's entry is the pinhole pixel that OpenCV's forward model
    (cv2.projectPoints through the lens) takes back to that image pixel."""
    from encircle.perception.rendering import LensMap

    first, again = LensMap(Camera(distortion=LENS)), LensMap(Camera(distortion=LENS))
    assert again.map_x is first.map_x and again.map_y is first.map_y
    other = LensMap(Camera(distortion=LENS.model_copy(update={"k1": LENS.k1 * 0.5})))
    assert other.map_x is not first.map_x and not np.allclose(other.map_x, first.map_x)
    assert not first.map_x.flags.writeable
    k = Camera(distortion=LENS).intrinsics.matrix()
    u, v = np.array([0, 320, 639, 100, 600]), np.array([0, 240, 479, 400, 20])
    pinhole = np.column_stack(
        (first.map_x[v, u] - first.shift[0, 2], first.map_y[v, u] - first.shift[1, 2])
    )
    rays = np.column_stack(
        ((pinhole[:, 0] - k[0, 2]) / k[0, 0], (pinhole[:, 1] - k[1, 2]) / k[1, 1], np.ones(5))
    )
    back, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), k, LENS.coefficients())
    assert back.reshape(-1, 2) == pytest.approx(np.column_stack((u, v)), abs=5e-5)  # 1.5e-5
