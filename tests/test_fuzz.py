"""Bad input, fuzzed (hypothesis, 500 examples each): no exception escapes, no NaN comes out.

Planner, camera, detection, outline files and scenario files are fed NaN, inf, empty, huge
and degenerate inputs (all points equal, collinear, one pixel)."""

import math

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from encircle.config.builtins import paper_encircle
from encircle.config.loading import ScenarioError, validate_scenario
from encircle.geometry.paths import Line
from encircle.io.outline import OutlineError, read_outline
from encircle.perception.camera import Camera, CameraPose
from encircle.perception.detection import Detection, MaskDetector, RedThresholdCanny
from encircle.planning.planner import BoundaryPlanner

FUZZ = settings(
    max_examples=500,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
weird = st.floats(allow_nan=True, allow_infinity=True, width=64)
wide = st.floats(min_value=-1e9, max_value=1e9, allow_nan=False)


def _point_clouds():
    def degenerate(draw_kind, n, x, y):
        if draw_kind == "equal":
            return np.full((n, 2), (x, y))
        if draw_kind == "collinear":
            s = np.linspace(0, 50, n)
            return np.column_stack((x + s, y + 0 * s))
        return np.array([[x, y]])

    random_cloud = arrays(np.float64, st.tuples(st.integers(0, 300), st.just(2)), elements=weird)
    special = st.builds(
        degenerate, st.sampled_from(["equal", "collinear", "one"]), st.integers(1, 200), wide, wide
    )
    return st.one_of(random_cloud, special)


@given(
    points=_point_clouds(),
    gamma=weird,
    inside=st.one_of(st.none(), st.tuples(wide, wide)),
    twice=st.booleans(),
)
@FUZZ
def test_planner_never_raises_and_never_returns_nan(points, gamma, inside, twice):
    planner = BoundaryPlanner()
    current = Line((0.0, 0.0), (10.0, 0.0))
    for _ in range(2 if twice else 1):
        res = planner.update_from_points(points, current, gamma, inside_point=inside)
        assert isinstance(res.reason, str) and res.reason
        if res.updated:
            g = np.linspace(res.path.gamma_min, res.path.gamma_max, 50)
            assert np.all(np.isfinite(res.path.position(g)))
            assert np.all(np.isfinite(res.new_control_points))
            current = res.path


@given(
    pixels=arrays(np.float64, st.tuples(st.integers(0, 200), st.just(2)), elements=weird),
    pose=st.tuples(weird, weird, weird, weird, weird, weird),
)
@FUZZ
def test_camera_drops_what_does_not_meet_the_sea(pixels, pose):
    cam = Camera()
    p = CameraPose((pose[0], pose[1], pose[2]), pose[3], pose[4], pose[5])
    try:
        pts, keep = cam.pixel_to_plane(pixels, p)
    except (ValueError, FloatingPointError) as exc:  # a non-finite pose is refused, not used
        assert not all(math.isfinite(v) for v in pose), exc
        return
    assert pts.shape == (int(keep.sum()), 2)
    assert np.all(np.isfinite(pts))


@given(
    image=arrays(np.uint8, st.tuples(st.integers(1, 60), st.integers(1, 60), st.just(3))),
    mask=arrays(np.uint8, st.tuples(st.integers(1, 60), st.integers(1, 60))),
)
@FUZZ
def test_detectors_take_any_image(image, mask):
    for det in (RedThresholdCanny().detect(image), MaskDetector(min_area_px=1).detect(mask)):
        assert isinstance(det, Detection)
        assert det.pixels.ndim == 2 and det.pixels.shape[1] == 2
        assert np.all(np.isfinite(det.pixels))


cells = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(alphabet="0123456789.-eE,nainf x", max_size=8),
)


@given(rows=st.lists(st.lists(cells, min_size=0, max_size=3), max_size=40))
@FUZZ
def test_outline_csv_files_are_refused_or_valid(tmp_path_factory, rows):
    path = tmp_path_factory.mktemp("o") / "outline.csv"
    path.write_text("\n".join(",".join(r) for r in rows))
    try:
        outline, _ = read_outline(path)
    except OutlineError as exc:
        assert str(path) in str(exc)
        return
    assert len(outline) >= 3 and np.all(np.isfinite(outline))


BASE = paper_encircle().model_dump(mode="json")


def _mutations():
    leaf = st.one_of(
        st.none(),
        st.booleans(),
        weird,
        st.integers(),
        st.text(max_size=5),
        st.lists(weird, max_size=3),
    )

    def mutate(path_choice, value):
        data = yaml.safe_load(yaml.safe_dump(BASE))
        node, keys = data, []
        for _ in range(path_choice % 5 + 1):
            if isinstance(node, dict) and node:
                key = sorted(node)[path_choice % len(node)]
            elif isinstance(node, list) and node:
                key = path_choice % len(node)
            else:
                break
            keys.append(key)
            if isinstance(node[key], dict | list):
                node = node[key]
            else:
                break
        if keys:
            parent = data
            for k in keys[:-1]:
                parent = parent[k]
            parent[keys[-1]] = value
        return data

    return st.builds(mutate, st.integers(0, 10_000), leaf)


@given(data=_mutations())
@FUZZ
def test_scenario_files_are_refused_with_a_message_or_valid(data):
    try:
        scenario = validate_scenario(data, "fuzz.yaml")
    except ScenarioError as exc:
        assert str(exc).startswith("fuzz.yaml:") and "\n" not in str(exc)
        return
    assert scenario.duration_s > 0
