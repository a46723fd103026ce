"""Outline files: GeoJSON lon/lat to local ENU, CSV, and clear refusals of invalid outlines."""

import json
import math

import numpy as np
import pytest
import shapely
from typer.testing import CliRunner

from encircle.cli import app
from encircle.config.loading import ScenarioError, load_scenario
from encircle.io.outline import OutlineError, lonlat_to_enu, read_outline

LAT, LON = 38.765824, -9.092815


def _geojson(tmp_path, ring, kind="Polygon", name="s.geojson"):
    path = tmp_path / name
    geom = {"type": kind, "coordinates": [ring] if kind == "Polygon" else ring}
    path.write_text(json.dumps({"type": "Feature", "geometry": geom, "properties": {}}))
    return path


def test_geojson_square_is_converted_to_metres(tmp_path):
    # a 100 m square: 100 m of latitude and of longitude at the origin's latitude
    dlat = 100.0 / 111_012.0  # metres per degree of latitude near 38.8 deg (WGS84)
    dlon = 100.0 / 86_800.0  # metres per degree of longitude there
    ring = [[LON, LAT], [LON + dlon, LAT], [LON + dlon, LAT + dlat], [LON, LAT + dlat], [LON, LAT]]
    outline, origin = read_outline(_geojson(tmp_path, ring), (LAT, LON))
    sides = np.hypot(*np.diff(np.vstack((outline, outline[:1])), axis=0).T)
    np.testing.assert_allclose(sides, 100.0, rtol=2e-3)
    assert shapely.LinearRing(outline).is_ccw
    # default origin: the centroid
    centred, origin = read_outline(_geojson(tmp_path, ring))
    np.testing.assert_allclose(centred.mean(axis=0), 0.0, atol=0.5)
    assert origin == pytest.approx((LAT + dlat / 2, LON + dlon / 2))


def test_lonlat_to_enu_against_the_haversine_distance():
    pts = lonlat_to_enu([LON + 0.01], [LAT + 0.01], LAT, LON)
    a = (
        math.sin(math.radians(0.01) / 2) ** 2
        + math.cos(math.radians(LAT))
        * math.cos(math.radians(LAT + 0.01))
        * math.sin(math.radians(0.01) / 2) ** 2
    )
    haversine = 2 * 6_371_000 * math.asin(math.sqrt(a))
    assert float(np.hypot(*pts[0])) == pytest.approx(haversine, rel=3e-3)


def test_csv_outline_with_header_and_clockwise_order(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("x,y\n0,0\n0,10\n10,10\n10,0\n")
    outline, origin = read_outline(path)
    assert origin is None and len(outline) == 4
    assert shapely.LinearRing(outline).is_ccw  # re-oriented counter-clockwise


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("x,y\n0,0\n1,1\n", "at least 3 distinct points"),
        ("0,0\n10,10\n10,0\n0,10\n", "intersects itself"),
        ("0,0\n10,0\nnan,5\n", "NaN"),
        ("0,0\n10,0\nabc,5\n", "line 3: expected two numbers"),
    ],
)
def test_invalid_csv_outlines(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(OutlineError, match=message):
        read_outline(path)


def test_invalid_geojson_outlines(tmp_path):
    point = tmp_path / "p.geojson"
    point.write_text(json.dumps({"type": "Point", "coordinates": [LON, LAT]}))
    with pytest.raises(OutlineError, match="'Point' is not a Polygon"):
        read_outline(point)
    two = tmp_path / "two.geojson"
    sq = [[LON, LAT], [LON + 1e-3, LAT], [LON + 1e-3, LAT + 1e-3], [LON, LAT]]
    feats = [{"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [sq]}}] * 2
    two.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    with pytest.raises(OutlineError, match="exactly one Polygon"):
        read_outline(two)
    broken = tmp_path / "b.geojson"
    broken.write_text("{not json")
    with pytest.raises(OutlineError, match="not valid JSON"):
        read_outline(broken)
    text = tmp_path / "x.txt"
    text.write_text("0,0\n1,0\n0,1\n")
    with pytest.raises(OutlineError, match="unknown outline format"):
        read_outline(text)


def test_scenario_refuses_a_bad_outline_with_exit_code_2(tmp_path):
    bad = tmp_path / "bowtie.csv"
    bad.write_text("0,0\n10,10\n10,0\n0,10\n")
    with pytest.raises(ScenarioError, match=r"spill\.outline: .*intersects itself"):
        load_scenario("paper-encircle", [f"spill.outline={bad}"])
    res = CliRunner().invoke(
        app,
        ["run", "paper-encircle", "--set", f"spill.outline={bad}", "--out", str(tmp_path / "o")],
    )
    assert res.exit_code == 2
    assert not (tmp_path / "o").exists()
    missing = CliRunner().invoke(
        app, ["validate", "paper-encircle", "--set", "spill.outline=/nope.geojson"]
    )
    assert missing.exit_code == 2
