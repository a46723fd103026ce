"""Camera model: round trip world -> pixel -> plane, horizon handling, the paper's geometry."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from encircle.perception.camera import Camera, CameraPose


def _pose(rng):
    return CameraPose(
        position=(rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(10, 60)),
        roll=rng.uniform(-0.3, 0.3),
        pitch=rng.uniform(-0.3, 0.3),
        yaw=rng.uniform(-math.pi, math.pi),
    )


def test_round_trip_world_pixel_world():
    cam = Camera()
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(50):
        pose = _pose(rng)
        pts = np.column_stack((rng.uniform(-300, 300, (400, 2)), np.zeros(400)))
        pix, front = cam.world_to_pixel(pts, pose)
        visible = front & cam.in_image(pix)
        if not visible.any():
            continue
        back, keep = cam.pixel_to_plane(pix[visible], pose)
        assert keep.all()
        np.testing.assert_allclose(back, pts[visible, :2], atol=1e-6)
        checked += visible.sum()
    assert checked > 500


def test_paper_geometry_nearest_and_farthest_visible_sea():
    # 30 m up, camera pitched -45 deg, 64 deg vertical FOV: sea from about 7 m to 130 m ahead
    cam = Camera()
    pose = CameraPose(position=(0.0, 0.0, 30.0))
    bottom, _ = cam.pixel_to_plane([[320.5, 479.0]], pose)
    top, _ = cam.pixel_to_plane([[320.5, 0.0]], pose)
    assert bottom[0, 0] == pytest.approx(30 * math.tan(math.radians(45 - 32.2)), rel=0.02)
    assert 6.0 < bottom[0, 0] < 8.0
    assert 120.0 < top[0, 0] < 140.0
    assert abs(bottom[0, 1]) < 1e-9 and abs(top[0, 1]) < 1e-9  # straight ahead (east)


@given(
    roll=st.floats(-0.5, 0.5),
    pitch=st.floats(-0.5, 0.5),
    yaw=st.floats(-3.2, 3.2),
    z=st.floats(1.0, 100.0),
)
@settings(max_examples=200, deadline=None)
def test_pixels_above_the_horizon_yield_no_points(roll, pitch, yaw, z):
    cam = Camera()
    pose = CameraPose(position=(0.0, 0.0, z), roll=roll, pitch=pitch, yaw=yaw)
    u, v = np.meshgrid(np.linspace(0, 639, 33), np.linspace(0, 479, 25))
    pixels = np.column_stack((u.ravel(), v.ravel()))
    points, keep = cam.pixel_to_plane(pixels, pose)
    # a kept pixel's ray must point down from the camera and hit the plane in front
    r_cu, t_cu = cam.extrinsics(pose)
    centre = -r_cu.T @ t_cu
    k_inv = np.linalg.inv(cam.intrinsics.matrix())
    rays = (r_cu.T @ k_inv @ np.column_stack((pixels, np.ones(len(pixels)))).T).T
    assert np.all(rays[keep, 2] < 0)
    assert not np.any(keep & (rays[:, 2] >= 0))
    assert np.all(np.isfinite(points))
    # each kept point lies on its pixel's ray
    for p, ray in zip(points[:20], rays[keep][:20], strict=False):
        s = -centre[2] / ray[2]
        np.testing.assert_allclose(centre[:2] + s * ray[:2], p, atol=1e-6 * max(1.0, s))


def test_camera_looking_at_the_sky_gives_nothing_and_bad_pixels_are_dropped():
    cam = Camera()
    sky = CameraPose(position=(0, 0, 30), pitch=-1.2)  # nose up 69 deg: axis 24 deg above horizon
    pts, keep = cam.pixel_to_plane([[320.5, 100.0], [320.5, 240.5]], sky)
    assert not keep.any() and pts.shape == (0, 2)
    pts, keep = cam.pixel_to_plane(
        [[np.nan, 1.0], [np.inf, 3.0], [320.5, 400.0]], CameraPose(position=(0, 0, 30))
    )
    assert keep.tolist() == [False, False, True]
    assert np.all(np.isfinite(pts))
