"""The MCAP log reads back with the expected channels and counts, also after an interruption."""

import pytest
from mcap.reader import make_reader

from encircle.config.loading import load_scenario
from encircle.runner import run_scenario


def _summary(path):
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        counts = {
            ch.topic: summary.statistics.channel_message_counts.get(i, 0)
            for i, ch in summary.channels.items()
        }
        schemas = {
            ch.topic: summary.schemas[ch.schema_id].name
            for ch in summary.channels.values()
            if ch.schema_id
        }
        first = next(iter(reader.iter_messages(topics=["/tf"])))
    return counts, schemas, first


def test_encircling_log_has_every_channel(tmp_path):
    sc = load_scenario("paper-encircle", ["outputs.animation=false"], duration_s=120.0)
    result, metrics = run_scenario(sc, tmp_path)
    counts, schemas, first = _summary(tmp_path / "run.mcap")
    records = len(result.series["iris"]["t"])
    for name in ("iris", "medusa"):
        assert counts[f"/{name}/pose"] == records and counts[f"/{name}/state"] == records
    assert counts["/tf"] == records
    assert schemas["/tf"] == "foxglove.FrameTransforms"
    assert schemas["/camera/image"] == "foxglove.CompressedImage"
    assert schemas["/spill/boundary"] == "foxglove.SceneUpdate"
    assert counts["/camera/image"] >= 120 // 5 - 1 and counts["/planner/path"] > 0
    assert counts["/coordination/broadcasts"] == sum(metrics["coordination"]["broadcasts"].values())
    assert first[2].log_time == 0


def test_an_interrupted_run_leaves_a_readable_log_and_no_metrics(tmp_path):
    sc = load_scenario("paper-lawnmower-2asv", duration_s=60.0)

    def interrupt(t):
        if t > 10.0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_scenario(sc, tmp_path, progress=interrupt)
    counts, _, _ = _summary(tmp_path / "run.mcap")
    assert 90 <= counts["/tf"] <= 120  # about ten seconds at 10 Hz
    assert not (tmp_path / "metrics.json").exists()
    assert not list(tmp_path.glob("*.tmp"))


def test_a_run_that_fails_mid_way_still_closes_its_log(tmp_path):
    sc = load_scenario("paper-pf-asv", duration_s=30.0)

    def fail(t):
        if t > 5.0:
            raise RuntimeError("a failure mid-way")

    with pytest.raises(RuntimeError, match="mid-way"):
        run_scenario(sc, tmp_path, progress=fail)
    counts, _, _ = _summary(tmp_path / "run.mcap")
    assert counts["/tf"] >= 50
    assert not (tmp_path / "metrics.json").exists()


class JsonDecoderFactory:
    """mcap's decoder-factory protocol for JSON channels."""

    def decoder_for(self, message_encoding, schema):
        import json

        return json.loads if message_encoding == "json" else None


def test_a_geographic_run_logs_calibration_camera_frame_locations_geojson_and_metadata(tmp_path):
    import json

    from mcap_protobuf.decoder import DecoderFactory

    from encircle.io.outline import read_outline

    outline = "src/encircle/data/outlines/lisbon_crescent.geojson"
    sc = load_scenario(
        "paper-encircle",
        [f"spill.outline={outline}", "outputs.animation=false", "outputs.log_image_every_s=5"],
        duration_s=40.0,
    )
    run_scenario(sc, tmp_path, run_id="test-run")
    topics: dict[str, list] = {}
    schemas: dict[str, object] = {}
    with open(tmp_path / "run.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory(), JsonDecoderFactory()])
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        for schema, channel, _message, decoded in reader.iter_decoded_messages():
            topics.setdefault(channel.topic, []).append(decoded)
            schemas[channel.topic] = schema
    # every JSON channel has a named schema whose fields match the messages
    for topic in ("/iris/state", "/medusa/state"):
        schema = schemas[topic]
        assert schema.name == "encircle.VehicleState" and schema.encoding == "jsonschema"
        props = json.loads(schema.data)["properties"]
        assert "[m]" in props["cross_track"]["description"]
        assert set(topics[topic][0]) == set(props)
    # /tf: iris -> camera from the mount (pitch -45 deg: the optical axis 45 deg below forward)
    camera_tf = [t for msg in topics["/tf"] for t in msg.transforms if t.child_frame_id == "camera"]
    assert camera_tf and camera_tf[0].parent_frame_id == "iris"
    q = camera_tf[0].rotation
    from scipy.spatial.transform import Rotation

    z_axis = Rotation.from_quat([q.x, q.y, q.z, q.w]).apply([0.0, 0.0, 1.0])
    assert z_axis == pytest.approx([0.5**0.5, 0.0, -(0.5**0.5)], abs=1e-9)
    # calibration, stamped like the images (eq. 49: K of the paper's camera)
    calib, images = topics["/camera/calibration"], topics["/camera/image"]
    assert len(calib) == len(images) > 0
    assert [c.timestamp.ToNanoseconds() for c in calib] == [
        i.timestamp.ToNanoseconds() for i in images
    ]
    k = sc.vehicles[0].camera.intrinsics
    assert list(calib[0].K) == [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0]
    assert calib[0].frame_id == "camera" and calib[0].width == k.width_px
    from encircle.vehicles.sensors import REALISTIC  # the profile's lens, as calibrated

    assert list(calib[0].D) == pytest.approx([*REALISTIC.lens_distortion, 0.0], abs=1e-12)
    # LocationFix near the outline's centroid (38.7 N, 9.1 W), GeoJSON of the true boundary
    _, origin = read_outline(outline)
    fix = topics["/iris/location"][0]
    assert abs(fix.latitude - origin[0]) < 0.01 and abs(fix.longitude - origin[1]) < 0.01
    geo = json.loads(topics["/spill/geojson"][0].geojson)
    ring = geo["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) > 10
    assert all(abs(lat - origin[0]) < 0.01 for _, lat in ring)
    # each vehicle's reference path, and the run's metadata
    assert topics["/iris/reference"] and topics["/medusa/reference"]
    assert metadata["run"]["run_id"] == "test-run" and metadata["run"]["seed"] == "0"
    assert "name: paper-encircle" in metadata["run"]["scenario_yaml"]


def test_stamps_come_from_integer_nanoseconds():
    from encircle.io.mcap_log import _stamp

    s = _stamp(2.9999999999999996)  # rounding the fraction alone gave (2, 0)
    assert (s.sec, s.nsec) == (3, 0)
    s = _stamp(1.5, offset_ns=2_600_000_000)
    assert (s.sec, s.nsec) == (4, 100_000_000)


def test_the_wall_time_base(tmp_path):
    import time

    sc = load_scenario("paper-pf-asv", ["outputs.time_base=wall"], duration_s=2.0)
    before = time.time_ns()
    run_scenario(sc, tmp_path)
    _, _, first = _summary(tmp_path / "run.mcap")
    assert before - 5e9 < first[2].log_time < time.time_ns()  # the run's wall-clock start


def test_logged_lines_lose_points_but_not_shape():
    """A raster contour (0.25 m steps, many collinear points) is logged with a fraction of its
    points, none of the originals farther than the tolerance from the logged line."""
    import numpy as np
    import shapely

    from encircle.io.mcap_log import LINE_TOLERANCE_M, _thinned

    a = np.linspace(0.0, 2 * np.pi, 2000)
    ring = np.column_stack((30 * np.cos(a), 20 * np.sin(a) + 2 * np.sin(7 * a)))
    contour = np.round(ring / 0.25) * 0.25  # stairs, as an iso-contour on the raster
    thin = _thinned(contour)
    assert len(thin) < 0.5 * len(contour)
    line = shapely.LineString(thin)
    far = max(line.distance(shapely.Point(p)) for p in contour)
    assert far <= LINE_TOLERANCE_M + 1e-12
    assert np.array_equal(thin[0], contour[0]) and np.array_equal(thin[-1], contour[-1])
