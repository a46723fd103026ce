"""Hostile input (issue 15): each class of bad input exits 2 with one line naming the cause and
no traceback, or runs with a warning; non-finite numbers never get in or out."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from encircle.analysis.metrics import finite
from encircle.config.builtins import BUILTINS
from encircle.config.feasibility import check_feasibility
from encircle.config.loading import ScenarioError, load_scenario, validate_scenario
from encircle.errors import OutlineError
from encircle.io.outline import read_outline

ENCIRCLE = [sys.executable, "-m", "encircle.entry"]


def cli(*args: str, cwd: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*ENCIRCLE, *args],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        cwd=cwd,
        timeout=timeout,
        check=False,
    )


def refused(proc: subprocess.CompletedProcess, *needles: str) -> None:
    """Exit 2, one line on stderr holding every needle, no traceback."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.strip().splitlines() if not ln.startswith("warning:")]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


# -- class 3: non-finite numbers ----------------------------------------------------------------


def _numeric_leaves(node, path=()):
    if isinstance(node, bool):
        return
    if isinstance(node, int | float):
        yield path
    elif isinstance(node, dict):
        for k, v in node.items():
            yield from _numeric_leaves(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _numeric_leaves(v, (*path, i))


BASE = BUILTINS["paper-encircle"]().model_dump(mode="json")
LEAVES = list(_numeric_leaves(BASE))


@given(st.sampled_from(LEAVES), st.sampled_from([math.nan, math.inf, -math.inf, 1e400]))
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_a_non_finite_number_anywhere_is_refused_naming_its_field(leaf, value):
    data = json.loads(json.dumps(BASE))
    node = data
    for key in leaf[:-1]:
        node = node[key]
    node[leaf[-1]] = value
    with pytest.raises(ScenarioError) as exc:
        validate_scenario(data, "hostile.yaml")
    message = str(exc.value)
    assert message.startswith("hostile.yaml: ") and "\n" not in message
    where = "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in leaf).lstrip(".")
    assert where in message or where.rsplit("[", 1)[0] in message, message


def test_non_finite_on_the_command_line_exits_2():
    refused(cli("run", "paper-pf-asv", "--duration", "inf"), "duration_s", "finite")
    refused(cli("validate", "paper-pf-asv", "--set", "world.current=[.nan,0]"), "world.current")
    refused(cli("validate", "paper-pf-asv", "--set", "mission.speed_mps=1e400"), "speed_mps")


def test_metrics_never_hold_a_non_finite_number():
    nulled: list[str] = []
    out = finite({"a": {"b": math.nan, "c": [1.0, math.inf]}, "d": np.float64(-np.inf)}, "", nulled)
    assert out == {"a": {"b": None, "c": [1.0, None]}, "d": None}
    assert nulled == ["a.b", "a.c[1]", "d"]
    json.dumps(out, allow_nan=False)


def test_a_sweep_row_with_non_finite_input_is_failed_and_the_table_finite(tmp_path):
    proc = cli(
        "sweep",
        "paper-pf-asv",
        "--param",
        "mission.speed_mps=.nan,0.5,.inf",
        "--duration",
        "2",
        "--workers",
        "1",
        "--out",
        str(tmp_path),
    )
    assert proc.returncode == 0, proc.stderr
    with (tmp_path / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    status = [r["status"] for r in rows]
    assert status == ["failed", "ok", "failed"]
    assert "finite" in rows[0]["error"] and "finite" in rows[2]["error"]
    for row in rows:
        for cell in row.values():
            try:
                assert math.isfinite(float(cell)), cell
            except ValueError:
                pass  # text (or an empty cell)


# -- class 4: unbounded work -------------------------------------------------------------------


def test_work_that_cannot_finish_or_fit_is_refused_with_the_estimate():
    refused(cli("validate", "paper-pf-asv", "--set", "duration_s=1e12"), "would take about")
    refused(
        cli("validate", "paper-encircle", "--set", "spill.resolution_m=0.001"),
        "spill.resolution_m 0.001",
        "days",
    )
    refused(
        cli(
            "validate",
            "paper-encircle",
            "--set",
            "spill.model=advection_diffusion",
            "--set",
            "spill.resolution_m=0.005",
        ),
        "spill.resolution_m",
        "GiB",
    )
    refused(cli("validate", "paper-pf-asv", "--set", "simulation.physics_hz=1000000"), "<= 10000")


# -- class 5: geography ------------------------------------------------------------------------


def _geojson(tmp_path: Path, rings, name="o.geojson") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps({"type": "Polygon", "coordinates": rings}))
    return path


def test_an_outline_across_the_antimeridian_is_its_true_size(tmp_path):
    ring = [[179.999, 0.0], [-179.999, 0.0], [-179.999, 0.002], [179.999, 0.002]]
    enu, origin = read_outline(_geojson(tmp_path, [ring]))
    # by hand: 0.002 deg of longitude on the equator = 0.002 * pi / 180 * 6378137 m
    assert np.ptp(enu[:, 0]) == pytest.approx(0.002 * math.pi / 180 * 6378137.0, rel=1e-6)
    assert abs(origin[1]) == pytest.approx(180.0, abs=1e-6)


def test_an_origin_far_from_the_outline_is_refused(tmp_path):
    ring = [[-9.10, 38.70], [-9.09, 38.70], [-9.09, 38.71]]
    path = _geojson(tmp_path, [ring])
    with pytest.raises(OutlineError, match=r"km from world\.origin"):
        read_outline(path, (-9.10, 38.70))  # lat and lon swapped: 5,000 km away


def test_lon_lat_in_a_metres_csv_is_refused_with_a_hint(tmp_path):
    path = tmp_path / "o.csv"
    path.write_text("x,y\n-9.10,38.70\n-9.09,38.70\n-9.09,38.71\n")
    with pytest.raises(OutlineError, match="look like lon/lat"):
        read_outline(path)


def test_holes_are_warned_about(tmp_path):
    th = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    outer = [[-9.1 + 0.001 * math.cos(a), 38.7 + 0.0008 * math.sin(a)] for a in th]
    inner = [[-9.1 + 0.0003 * math.cos(a), 38.7 + 0.0002 * math.sin(a)] for a in th]
    path = _geojson(tmp_path, [outer, inner])
    sc = load_scenario("paper-encircle", [f"spill.outline={path}"])
    assert any("interior ring" in w for w in check_feasibility(sc))


# -- class 6: malformed files ------------------------------------------------------------------


@pytest.mark.parametrize(
    "content, needle",
    [
        ({"type": "FeatureCollection", "features": 5}, "'features' must be a list"),
        ({"type": "Feature", "geometry": "Polygon"}, "'geometry' must be a GeoJSON object"),
        ({"type": "Polygon", "coordinates": [[]]}, "the outer ring has 0 position"),
        ({"type": "Polygon", "coordinates": [5]}, "must be a list of [lon, lat]"),
        ({"type": "MultiPolygon", "coordinates": 3}, "exactly one polygon"),
        ([1, 2], "the file must be a GeoJSON object, got list"),
    ],
)
def test_malformed_geojson_is_refused(tmp_path, content, needle):
    path = tmp_path / "o.geojson"
    path.write_text(json.dumps(content))
    with pytest.raises(OutlineError) as exc:
        read_outline(path)
    assert needle in str(exc.value)


@given(st.binary(max_size=400), st.sampled_from([".csv", ".geojson"]))
@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
def test_random_bytes_as_an_outline_are_refused_or_valid(tmp_path, blob, suffix):
    path = tmp_path / f"blob{suffix}"
    path.write_bytes(blob)
    try:
        outline, _ = read_outline(path)
    except OutlineError as exc:
        assert str(exc).startswith(str(path)) and "\n" not in str(exc)
        return
    assert np.isfinite(outline).all() and len(outline) >= 3


def test_malformed_files_and_folders_exit_2(tmp_path):
    (tmp_path / "empty.yaml").write_text("")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    (tmp_path / "binary.csv").write_bytes(b"\x00\xff\xfe\x01")
    (tmp_path / "afile").write_text("x")
    run_dir = tmp_path / "listrun"
    run_dir.mkdir()
    (run_dir / "metrics.json").write_text("[1, 2]")
    refused(cli("run", str(tmp_path / "empty.yaml"), "--duration", "60"), "the file is empty")
    refused(cli("run", str(tmp_path / "list.yaml"), "--duration", "60"), "the file is a list")
    refused(
        cli("validate", "paper-encircle", "--set", f"spill.outline={tmp_path / 'binary.csv'}"),
        "not a text CSV",
    )
    refused(cli("run", "paper-pf-asv", "--faults", str(tmp_path)), "is a folder")
    refused(cli("run", "paper-pf-asv", "--faults", ""), "--faults: empty name")
    refused(
        cli("run", "paper-pf-asv", "--duration", "2", "--out", str(tmp_path / "afile" / "sub")),
        "cannot create the folder",
    )
    refused(cli("report", str(run_dir)), "expected the metrics of one run")
    refused(cli("compare", str(run_dir), str(run_dir)), "expected the metrics of one run")
    refused(cli("compare", str(run_dir), str(run_dir), "--csv", str(tmp_path)), "--csv")


# -- class 7: markup ---------------------------------------------------------------------------


def test_brackets_in_messages_survive():
    proc = cli("validate", "paper-encircle", "--set", "spill.outline=/tmp/[/no-such[m].csv")
    refused(proc, "/tmp/[/no-such[m].csv: no such outline file")
    proc = cli("validate", "paper-encircle", "--set", "world.current=[1,2,3]")
    refused(proc, "world.current")


# -- class 8: input that can never work --------------------------------------------------------


@pytest.mark.parametrize(
    "override, needles",
    [
        ("vehicles.iris.params.thrust_max_n=10", ["thrust_max_n", "cannot lift", "14.7 N"]),
        ("world.current=[1.2,0]", ["world.current", "cannot make headway"]),
        ("vehicles.iris.altitude_m=2000", ["altitude_m", "beyond planner.max_range_m"]),
        ("vehicles.medusa.mu=[-5,-40,0]", ["vehicles[1].mu", "wider than the spill"]),
        ("spill.length_m=3", ["acquisition_min_area_m2"]),
        ("spill.resolution_m=12", ["spill.resolution_m", "too coarse"]),
        ("vehicles.iris.camera.mount.pitch_deg=80", ["camera sees no sea surface"]),
    ],
)
def test_infeasible_scenarios_are_refused_at_load(override, needles):
    overrides = [override] if "length_m" not in override else [override, "spill.width_m=2"]
    with pytest.raises(ScenarioError) as exc:
        load_scenario("paper-encircle", overrides)
    for needle in needles:
        assert needle in str(exc.value)


def test_unwise_input_runs_with_a_warning_in_stderr_and_metrics(tmp_path):
    proc = cli(
        "run",
        "paper-encircle",
        "--duration",
        "5",
        "--set",
        "vehicles.iris.params.thrust_max_n=17",
        "--set",
        "spill.margin_m=3",
        "--out",
        str(tmp_path / "r"),
        "-q",
    )
    assert proc.returncode == 0, proc.stderr
    assert "warning: vehicles[0] (iris): thrust_max_n 17 N" in proc.stderr
    warnings = json.loads((tmp_path / "r" / "metrics.json").read_text())["warnings"]
    assert any("thrust_max_n" in w for w in warnings)
    assert any("spill.margin_m is ignored" in w for w in warnings)
    # 5 s is too short to reach the spill (first seen after about 19 s): flagged
    assert any("never detected" in w for w in warnings)


def test_a_scenario_file_with_warnings_still_validates(tmp_path):
    data = BUILTINS["paper-encircle"]().model_dump(mode="json")
    data["world"]["current"] = [0.65, 0.0]
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    proc = cli("validate", str(path))
    assert proc.returncode == 0
    assert "warning: world.current 0.65 m/s is over 60 %" in proc.stderr


@pytest.mark.parametrize("gamma", [1e308, -1e308])
def test_a_huge_gamma_before_the_first_plan_is_refused_without_an_overflow(gamma):
    """The search path evaluated there overflows: refused as not finite, and quietly (the
    planner fuzz once printed numpy's overflow warning from ``Line.evaluate``)."""
    import warnings

    from encircle.geometry.paths import Line
    from encircle.planning.planner import BoundaryPlanner

    pts = np.column_stack((np.linspace(0.0, 50.0, 100), np.full(100, 3.0)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = BoundaryPlanner().update_from_points(pts, Line((0.0, 0.0), (10.0, 0.0)), gamma)
    assert not res.updated and res.reason == "the re-planning point is not finite"
