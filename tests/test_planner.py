"""The planner on rendered frames: truth, render, detection and fit agree (paper sec. 6)."""

import math

import numpy as np
import pytest
import shapely

from encircle.geometry.paths import Line
from encircle.perception.camera import Camera, CameraPose
from encircle.perception.detection import Detection, MaskDetector, RedThresholdCanny
from encircle.perception.rendering import render_polygons
from encircle.planning.planner import BoundaryPlanner, PlannerConfig, refusal_kind
from encircle.world.shapes import irregular_spill

SPILL = irregular_spill(60.0, 45.0)
RING = shapely.LinearRing(SPILL)


def _frame(index, rng, outliers=0.0, blob=False):
    """A frame from above boundary vertex ``index``, heading clockwise (spill on the right)."""
    p = SPILL[index]
    t = SPILL[index - 1] - SPILL[(index + 1) % len(SPILL)]
    yaw = math.atan2(t[1], t[0])
    pose = CameraPose(position=(p[0], p[1], 30.0), yaw=yaw)
    polygons = [SPILL]
    blob_xy = None
    if blob:  # a separate patch well off the boundary, ahead and to the left
        ahead = p + 35 * np.array([math.cos(yaw), math.sin(yaw)])
        left = np.array([-math.sin(yaw), math.cos(yaw)])
        blob_xy = ahead + 18 * left
        ang = np.linspace(0, 2 * np.pi, 40, endpoint=False)
        polygons.append(blob_xy + 2.5 * np.column_stack((np.cos(ang), np.sin(ang))))
    cam = Camera()
    img = render_polygons(cam, pose, polygons, rng)
    det = RedThresholdCanny().detect(img)
    if outliers:
        n = int(outliers * len(det.pixels))
        noise = np.column_stack((rng.uniform(0, 639, n), rng.uniform(0, 479, n)))
        det = Detection(np.vstack((det.pixels, noise)), det.region_centroid, det.region_area_px)
    current = Line(p, p + 10 * np.array([math.cos(yaw), math.sin(yaw)]))
    return cam, pose, det, current, blob_xy


def _distances(res):
    g = np.linspace(*res.seen_span, 800)
    return shapely.distance(shapely.points(res.path.position(g)), RING)


@pytest.mark.parametrize("index", [0, 37, 90, 150, 222, 301, 355])
def test_fit_matches_the_true_boundary_over_the_seen_span(index):
    rng = np.random.default_rng(index)
    cam, pose, det, current, _ = _frame(index, rng)
    res = BoundaryPlanner(camera=cam).update(det, pose, current, 0.0)
    assert res.updated, res.reason
    d = _distances(res)
    assert np.median(d) < 0.3
    assert d.max() < 1.0
    assert res.seen_span[1] - res.seen_span[0] > 2  # several segments of boundary


@pytest.mark.parametrize("index", [0, 90, 222, 355])
def test_outlier_pixels_and_a_second_blob_do_not_spoil_the_fit(index):
    rng = np.random.default_rng(100 + index)
    cam, pose, det, current, blob = _frame(index, rng, outliers=0.10, blob=True)
    res = BoundaryPlanner(camera=cam).update(det, pose, current, 0.0)
    assert res.updated, res.reason
    d = _distances(res)
    assert np.median(d) < 0.3 and d.max() < 1.0
    assert np.all(np.hypot(*(res.ordered - blob).T) > 3.0)  # the blob is discarded


def test_detected_pixels_project_onto_the_true_boundary():
    rng = np.random.default_rng(7)
    cam, pose, det, _, _ = _frame(120, rng)
    pts, keep = cam.pixel_to_plane(det.pixels, pose)
    assert keep.mean() > 0.99
    d = shapely.distance(shapely.points(pts), RING)
    assert np.median(d) < 0.5


def test_second_update_grows_the_path_c2_and_keeps_the_start():
    rng = np.random.default_rng(3)
    cam, pose, det, current, _ = _frame(50, rng)
    planner = BoundaryPlanner(camera=cam)
    first = planner.update(det, pose, current, 0.0, t=0.0)
    assert first.updated
    assert planner.update(det, pose, current, 0.0, t=0.5).reason.startswith("rate")
    # fly 8 m along the new path and look again
    g = 2.0
    p, d1 = first.path.derivatives(g, 1)
    pose2 = CameraPose(position=(p[0], p[1], 30.0), yaw=math.atan2(d1[1], d1[0]))
    det2 = RedThresholdCanny().detect(render_polygons(cam, pose2, [SPILL], rng))
    second = planner.update(det2, pose2, first.path, g, t=1.0)
    assert second.updated, second.reason
    assert second.gamma_s == 2
    keep = np.linspace(0, 2, 30)
    np.testing.assert_allclose(second.path.position(keep), first.path.position(keep), atol=1e-12)
    assert np.median(_distances(second)) < 0.3


def test_nothing_to_see_gives_a_reason_not_an_exception():
    cam = Camera()
    planner = BoundaryPlanner(camera=cam)
    current = Line((0, 0), (10, 0))
    pose = CameraPose(position=(0.0, 0.0, 30.0))
    for det in (
        Detection.empty(),
        Detection(np.full((50, 2), np.nan), None, 0),
        Detection(np.full((50, 2), 100.0), None, 0),
    ):
        res = planner.update(det, pose, current, 0.0)
        assert not res.updated and res.reason
    sky = CameraPose(position=(0.0, 0.0, 30.0), pitch=-1.3)
    res = planner.update(MaskDetector().detect(np.ones((480, 640), np.uint8)), sky, current, 0.0)
    assert not res.updated
    res = planner.update_from_points(np.ones((40, 2)), current, math.nan)
    assert not res.updated and "not finite" in res.reason
    assert planner.path is None


def test_mask_detector_and_config_validation():
    mask = np.zeros((480, 640), np.uint8)
    mask[200:300, 100:400] = 1
    det = MaskDetector().detect(mask)
    assert len(det.pixels) > 700
    np.testing.assert_allclose(det.region_centroid, (249.5, 249.5), atol=0.6)
    with pytest.raises(ValueError, match=r"rho_m\n  Input should be greater than 0"):
        PlannerConfig(rho_m=-1)
    with pytest.raises(ValueError, match="BGR"):
        RedThresholdCanny().detect(mask)


def test_each_stage_refuses_with_its_own_kind():
    """Synthetic clouds that each stage must refuse, east-bound from (0, 0); the kinds are the
    metrics' refusal columns."""
    current = Line((0, 0), (10, 0))
    x = np.linspace(1.0, 30.0, 60)
    along = lambda y: np.column_stack((x, np.full_like(x, y)))  # noqa: E731
    cases = {
        "no_edge": (along(2.0)[:5], None),
        "behind": (np.column_stack((-x, np.full_like(x, 2.0))), None),
        # the spill lies north of an east-bound edge: on the left, the planner wants it right
        "wrong_side": (along(2.0), (10.0, 40.0)),
        "too_far_to_start": (along(30.0), (10.0, 60.0)),
    }
    for kind, (points, inside) in cases.items():
        res = BoundaryPlanner(spill_side="right").update_from_points(
            points, current, 0.0, inside_point=inside
        )
        assert not res.updated and refusal_kind(res.reason) == kind, (kind, res.reason)
    # the same edge with the spill south of it (on the right) is accepted
    ok = BoundaryPlanner(spill_side="right").update_from_points(
        along(2.0), current, 0.0, inside_point=(10.0, -40.0)
    )
    assert ok.updated, ok.reason
    assert refusal_kind("kink: curvature 1.20 1/m > 1") == "kink"
    assert refusal_kind("boundary 3.2 m from the last plan: not the same region") == "off_path"
    assert refusal_kind("something new") == "other"


def test_refusals_count_frames_after_first_sight_only():
    from encircle.analysis.metrics import refused_by_kind

    replans = [
        {"updated": True, "kind": "approach", "refused": ""},  # before first sight
        {"updated": True, "kind": "boundary", "refused": ""},
        {"updated": False, "refused": "ordered chain too short (0 points)"},
        {"updated": True, "kind": "search", "refused": "too few boundary points (0)"},
    ]
    kinds = refused_by_kind(replans)
    assert kinds["wrong_side"] == 1 and kinds["no_edge"] == 1
    assert sum(kinds.values()) == 2
