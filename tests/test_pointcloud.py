"""Algorithms 2 and 3: points behind p_s dropped; chain ordered; outliers and blobs discarded."""

import math

import numpy as np

from encircle.planning.pointcloud import order_points, remove_behind


def test_remove_behind_uses_the_tangent_frame_at_p_s():
    pts = np.array([[1.0, 5.0], [-0.1, 0.5], [0.0, -3.0], [-2.0, 2.0]])
    kept = remove_behind(pts, (0.0, 0.0), 0.0)  # heading east: x >= 0 kept
    np.testing.assert_array_equal(kept, pts[[0, 2]])
    kept = remove_behind(pts, (0.0, 0.0), math.pi / 2)  # heading north: y >= 0 kept
    np.testing.assert_array_equal(kept, pts[[0, 1, 3]])


def _arc_points(rng, n=600, noise=0.05, length=60.0):
    s = np.linspace(0, length, n) + rng.uniform(-0.03, 0.03, n)  # about 0.1 m apart, no gaps
    pts = np.column_stack((10 + s, 8 * np.sin(s / 15)))
    return s, pts + rng.normal(scale=noise, size=pts.shape)


def test_chain_follows_the_curve_from_a_distant_p_s_and_drops_outliers_and_blobs():
    rng = np.random.default_rng(1)
    _, curve = _arc_points(rng)
    outliers = rng.uniform([0, -20], [80, 20], (60, 2))
    blob = rng.normal([40.0, 18.0], 1.0, (150, 2))  # a second, disconnected patch
    pts = np.vstack((curve, outliers, blob))
    res = order_points(pts, (0.0, 0.0), radius_m=0.6)  # p_s is 10 m from the nearest point
    chain = res.points
    assert np.allclose(chain[0], (0.0, 0.0))
    assert chain[1, 0] > 9.5  # linked to the curve 10 m away, not to a nearer outlier
    # the chain runs along the curve, almost monotonically in its parameter
    assert len(chain) > 0.8 * len(curve)
    assert np.all(np.hypot(chain[1:, 0] - 40.0, chain[1:, 1] - 18.0) > 3.0)  # no blob point
    x = chain[1:, 0]
    assert np.mean(np.diff(x) > -0.3) > 0.97 and x[-1] > 65
    assert res.discarded >= len(blob)


def test_side_hint_chooses_the_direction_with_the_spill_on_the_right():
    rng = np.random.default_rng(2)
    t = np.linspace(-30, 30, 500)
    line = np.column_stack((t, np.full_like(t, 15.0))) + rng.normal(scale=0.03, size=(500, 2))
    p_s = (2.0, 0.0)  # below the middle of a boundary running east-west, spill to the north
    east = order_points(line, p_s, 0.6, inside_point=(0.0, 40.0), spill_side="left")
    west = order_points(line, p_s, 0.6, inside_point=(0.0, 40.0), spill_side="right")
    assert east.points[-1, 0] > 25  # travelling east, north is on the left
    assert west.points[-1, 0] < -25  # travelling west, north is on the right


def test_empty_and_single_point_clouds():
    res = order_points(np.zeros((0, 2)), (1.0, 2.0), 0.6)
    assert res.points.shape == (1, 2)
    res = order_points(np.array([[3.0, 4.0]]), (0.0, 0.0), 0.6)
    np.testing.assert_allclose(res.points, [[0.0, 0.0], [3.0, 4.0]])


def test_large_cloud_is_handled_sparsely():
    rng = np.random.default_rng(3)
    _, pts = _arc_points(rng, n=20_000, noise=0.02, length=600.0)
    res = order_points(pts, (0.0, 0.0), 0.6)  # a dense 20k x 20k matrix would need 3.2 GB
    assert len(res.points) > 0.8 * 20_000 and res.points[-1, 0] > 600  # end to end
