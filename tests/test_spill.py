"""The spill field: exact drift, conserved mass, stability at any step, the true boundary."""

import numpy as np
import shapely

from encircle.perception.camera import Camera, CameraPose
from encircle.perception.detection import RedThresholdCanny
from encircle.perception.rendering import FrameRenderer
from encircle.world.shapes import irregular_spill
from encircle.world.spill import SpillField, SpillFieldConfig

OUTLINE = irregular_spill(60.0, 40.0)


def test_initial_boundary_is_the_outline():
    field = SpillField(OUTLINE)
    b = field.boundary()[0]
    assert shapely.hausdorff_distance(shapely.LinearRing(b), shapely.LinearRing(OUTLINE)) < 0.3


def test_uniform_drift_moves_the_boundary_exactly():
    field = SpillField(
        OUTLINE, SpillFieldConfig(diffusivity_m2ps=0.0), current=(0.05, -0.02), wind=(5.0, 0.0)
    )
    c0 = np.array(shapely.Polygon(field.boundary()[0]).centroid.coords[0])
    for _ in range(100):
        field.step(1.0)
    c1 = np.array(shapely.Polygon(field.boundary()[0]).centroid.coords[0])
    np.testing.assert_allclose(c1 - c0, 100 * np.array([0.05 + 0.03 * 5.0, -0.02]), atol=1e-6)


def test_a_deflected_wind_drift_moves_both_spill_models_to_the_right_of_downwind():
    """3 % of a 10 m/s north wind turned 20 degrees clockwise: 0.3 m/s towards bearing 020,
    (0.3 sin 20, 0.3 cos 20) = (0.1026, 0.2819) m/s, by hand; both models' centroids move by
    that over 100 s (shapely's centroid, not the models' drift property)."""
    from encircle.world.boundary_spill import LagrangianSpill

    expected = np.array([10.26, 28.19])  # 100 s of (0.1026, 0.2819) m/s
    config = SpillFieldConfig(
        diffusivity_m2ps=0.0, wind_drift_factor=0.03, wind_drift_deflection_deg=20.0
    )
    for model in (SpillField, LagrangianSpill):
        spill = model(OUTLINE, config, current=(0.0, 0.0), wind=(0.0, 10.0))
        c0 = np.array(shapely.Polygon(spill.boundary()[0]).centroid.coords[0])
        for _ in range(100):
            spill.step(1.0)
        c1 = np.array(shapely.Polygon(spill.boundary()[0]).centroid.coords[0])
        np.testing.assert_allclose(c1 - c0, expected, atol=0.01)


def test_diffusion_conserves_mass_and_is_stable_at_huge_steps():
    field = SpillField(OUTLINE, SpillFieldConfig(diffusivity_m2ps=0.01))
    mass = field.c.sum()
    field.step(1e4)  # sigma of 14 m in one step: still a valid field
    assert np.all(np.isfinite(field.c)) and field.c.max() <= 1.0 + 1e-6 and field.c.min() >= 0
    assert abs(field.c.sum() - mass) / mass < 0.02  # only what leaves the raster is lost


def test_spatially_varying_current_rotates_the_spill():
    def vortex(x, y, t):
        return -0.01 * y, 0.01 * x  # solid rotation at 0.01 rad/s about the origin

    field = SpillField(OUTLINE, SpillFieldConfig(diffusivity_m2ps=0.0), current=vortex)
    for _ in range(30):
        field.step(5.0)  # 150 s: 1.5 rad
    b = field.boundary()[0]
    angle = 1.5
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    expected = shapely.LinearRing(OUTLINE @ rot.T)
    assert shapely.hausdorff_distance(shapely.LinearRing(b), expected) < 1.5


def test_truth_render_and_detection_agree_with_noise_free_navigation():
    field = SpillField(OUTLINE, current=(0.05, 0.0))
    for _ in range(60):
        field.step(1.0)
    truth = shapely.LinearRing(field.boundary()[0])
    cam = Camera()
    renderer = FrameRenderer(cam, np.random.default_rng(0))
    b = field.boundary()[0]
    distances = []
    for i in (0, 100, 300, 500, 700):
        p, t = b[i], b[i - 3] - b[(i + 3) % len(b)]
        pose = CameraPose((p[0], p[1], 30.0), yaw=float(np.arctan2(t[1], t[0])))
        det = RedThresholdCanny().detect(
            renderer.render_field(pose, field.c, field.grid_to_world(), 0.5)
        )
        pts, _ = cam.pixel_to_plane(det.pixels, pose)
        distances.append(shapely.distance(shapely.points(pts), truth))
    assert np.median(np.concatenate(distances)) < 0.5
