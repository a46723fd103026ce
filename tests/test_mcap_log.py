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
