"""The fast paths give what the plain computation gives (issue 13's speed work), and the engine's
account of its wall time adds up."""

import cv2
import numpy as np
import pytest

from encircle.perception.camera import Camera, CameraPose
from encircle.perception.detection import _edges_of_mask
from encircle.perception.rendering import FrameRenderer, horizon_mask, sees_only_sea


def _reference_edges(mask: np.ndarray, min_area_px: int, largest_only: bool):
    """The detector written out on the whole frame, without cropping or look-up tables."""
    mask = (mask > 0).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    areas = [int(stats[i, cv2.CC_STAT_AREA]) for i in range(n)]
    kept = [i for i in range(1, n) if areas[i] >= max(min_area_px, 1)]
    if largest_only and n > 2:
        big = max(range(1, n), key=lambda i: (areas[i], -i))
        kept = [big] if areas[big] >= max(min_area_px, 1) else []
    mask = np.isin(labels, kept).astype(np.uint8)
    area = int(mask.sum())  # the red pixels kept (before holes are filled)
    if area == 0:
        return None
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    mask = cv2.drawContours(np.zeros_like(mask), contours, -1, 1, thickness=cv2.FILLED)
    rows, cols = np.nonzero(cv2.Canny(mask * 255, 50, 150))
    h, w = mask.shape
    inside = (cols > 0) & (cols < w - 1) & (rows > 0) & (rows < h - 1)
    ys, xs = np.nonzero(mask)  # the centroid of the filled region
    return np.column_stack((cols[inside], rows[inside])), (xs.mean(), ys.mean()), area


@pytest.mark.parametrize("seed", range(6))
def test_cropped_detection_equals_the_whole_frame(seed):
    rng = np.random.default_rng(seed)
    for _ in range(25):
        mask = np.zeros((120, 160), np.uint8)
        for _ in range(rng.integers(1, 5)):  # blobs, some cut by the frame's border
            centre = (int(rng.integers(-20, 180)), int(rng.integers(-20, 140)))
            axes = (int(rng.integers(2, 60)), int(rng.integers(2, 40)))
            cv2.ellipse(mask, centre, axes, float(rng.uniform(0, 180)), 0, 360, 255, -1)
        mask[rng.random(mask.shape) < 0.004] = 255  # specks
        for min_area, largest in ((0, False), (30, False), (30, True)):
            got = _edges_of_mask(mask, min_area, largest)
            want = _reference_edges(mask, min_area, largest)
            if want is None:
                assert got.region_centroid is None
                continue
            pixels, centroid, area = want
            assert np.array_equal(got.pixels, pixels.astype(float))
            assert got.region_area_px == area
            assert got.region_centroid == pytest.approx(centroid, abs=1e-9)


def test_sea_only_test_agrees_with_the_per_pixel_horizon():
    cam = Camera()
    rng = np.random.default_rng(4)
    outcomes = set()
    for _ in range(60):
        pose = CameraPose(
            (0.0, 0.0, float(rng.uniform(5, 60))),
            float(rng.uniform(-0.6, 0.6)),
            float(rng.uniform(-1.2, 1.2)),
            float(rng.uniform(-3, 3)),
        )
        inv = np.linalg.inv(cam.plane_homography(pose))
        h, w = cam.intrinsics.height_px, cam.intrinsics.width_px
        u, v = np.meshgrid(np.arange(w), np.arange(h))
        every = bool(np.all(inv[2, 0] * u + inv[2, 1] * v + inv[2, 2] > 1e-3))
        assert sees_only_sea(cam, pose) == every
        assert horizon_mask(cam, pose).all() == every
        outcomes.add(every)
    assert outcomes == {True, False}  # both cases were met


def test_saturating_noise_equals_clipped_integer_sum():
    cam = Camera()
    renderer = FrameRenderer(cam, np.random.default_rng(0))
    img = np.random.default_rng(1).integers(0, 256, (cam.intrinsics.height_px, 640, 3))
    img = img.astype(np.uint8)
    renderer._draw_bank()  # drawn at the first frame otherwise
    up, down = renderer._bank[0]
    signed = up.astype(np.int16) - down.astype(np.int16)
    assert not np.any((up > 0) & (down > 0))  # one of the two parts is zero at each pixel
    want = np.clip(img.astype(np.int16) + signed, 0, 255).astype(np.uint8)
    got = cv2.subtract(cv2.add(img, up), down)
    assert np.array_equal(got, want)


def test_engine_accounts_for_its_wall_time_by_component(tmp_path):
    import time

    from encircle.config.loading import load_scenario
    from encircle.runner import run_scenario

    sc = load_scenario("paper-encircle", duration_s=40.0)
    t0 = time.perf_counter()
    _, metrics = run_scenario(sc, out=tmp_path)
    wall = time.perf_counter() - t0
    timing = dict(metrics["timing_s"])
    post = timing.pop("post_run")
    beside = timing.pop("post_run_beside")  # the animation, drawn beside the figures
    assert set(beside) == {"animation"} and beside["animation"] > 0
    assert set(timing) == {
        "build",
        "metrics",
        "logging",
        "network",
        "mission",
        "coordination",
        "control",
        "physics",
        "spill",
        "camera",
        "planner",
    }
    assert all(v >= 0 for v in timing.values())
    assert timing["camera"] > 0 and timing["logging"] > 0  # 40 frames, an MCAP log
    # the parts cover the simulation loop: what is left is the loop's own bookkeeping
    loop = metrics["wall_time_s"] - post["close_logs"]
    assert 0.8 * loop <= sum(timing.values()) <= loop
    assert {"close_logs", "tables", "figures", "animation"} <= set(post)
    assert sum(timing.values()) + sum(post.values()) <= wall


def _paths():
    """One of each path the controllers follow: a spline, its formation offsets, the drone's
    elevated formation path (with and without a dynamic altitude), a periodic lawn-mower."""
    from encircle.geometry.formation import FormationPath
    from encircle.geometry.paths import BSplinePath, Elevated, PathSequence, lawn_mower
    from encircle.geometry.periodic import PeriodicBSplinePath
    from encircle.planning.altitude import AltitudeProfile

    rng = np.random.default_rng(7)
    angles = np.sort(rng.uniform(0, 2 * np.pi, 24))
    ring = np.column_stack((40 * np.cos(angles), 25 * np.sin(angles))) + rng.normal(0, 2, (24, 2))
    spline = BSplinePath(ring, gamma_offset=5)
    formation = FormationPath(spline, (-5.0, 5.0, 0.0))
    mower = lawn_mower(n_legs=3)
    profile = AltitudeProfile(8.0, 14.0, 30.0, 18.0, d0=0.5)  # a quintic ramp down
    paths = {
        "spline": spline,
        "formation": formation,
        "elevated": Elevated(formation, 30.0),
        "mower": PathSequence(mower.sections, periodic=True),
        "elevated mower": Elevated(mower, 12.0),
    }
    paths["elevated, dynamic altitude"] = Elevated(formation, 30.0, profile)
    closed = PeriodicBSplinePath(ring)
    paths["closed spline"] = closed
    paths["formation on the closed spline"] = FormationPath(closed, (-5.0, 5.0, 0.0))
    return paths


@pytest.mark.parametrize("name", list(_paths()))
def test_scalar_evaluation_matches_the_array_formulas(name):
    """The per-step float path (``Path.scalar``) against the array formulas, which the
    planner and the metrics use (another code path: vectorised, numpy's norms and products),
    at gammas inside, on the knots and beyond both ends; and ``derivatives`` of a scalar gives
    the scalar path's values as arrays."""
    path = _paths()[name]
    order = 2
    lo, hi = path.gamma_min, path.gamma_max
    if path.periodic:  # round it and back: gamma is unbounded on a closed path
        lo, hi = lo - 2.0 * (hi - lo), hi + 2.0 * (hi - lo)
    gammas = np.concatenate(
        (np.linspace(lo - 0.7, hi + 0.7, 301), np.arange(np.ceil(lo), np.floor(hi) + 1))
    )
    # above 256 gammas the spline takes its matrix form, not the small-batch rows
    want = path.evaluate(gammas, order)
    for i, g in enumerate(gammas):
        got = path.scalar(float(g), order)
        for k in range(order + 1):
            assert np.allclose(got[k], want[k][i], rtol=1e-12, atol=1e-9), (g, k)
        arrays = path.derivatives(float(g), order)
        assert all(np.array_equal(a, np.array(r)) for a, r in zip(arrays, got, strict=True))


def test_the_thrust_axis_in_floats_is_the_rotations_third_column_bit_for_bit():
    """``body_z_axis`` (the quadrotor's per-step eq. 10) against ``rot_zyx(...)[:, 2]``, and
    the acceleration built on it against the matrix form, over random attitudes."""
    from encircle.geometry.frames import GRAVITY, body_z_axis, rot_zyx
    from encircle.vehicles.quadrotor import Quadrotor, QuadrotorState

    rng = np.random.default_rng(1)
    quad = Quadrotor(QuadrotorState())
    for roll, pitch, yaw in rng.uniform(-np.pi, np.pi, (2000, 3)):
        column = rot_zyx(roll, pitch, yaw)[:, 2]
        assert np.array_equal(np.array(body_z_axis(roll, pitch, yaw)), column)
        s = quad.state
        s.roll, s.pitch, s.yaw, s.thrust = roll, pitch, yaw, rng.uniform(0.0, 30.0)
        quad.disturbance = rng.normal(0.0, 1.0, 3)
        gravity = np.array([0.0, 0.0, -GRAVITY])
        want = gravity + column * (s.thrust / quad.params.mass_kg) + quad.disturbance
        assert np.array_equal(quad.acceleration(), want)
