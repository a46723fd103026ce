"""A small evaluation in CI (issue 12): three corpus shapes, one seed, calm weather, realistic
navigation, through the command line as a user runs it. The bounds are the measured figures
with the margin seeds need; the full acceptance run (40 shapes x 3 seeds, wind and current) is
in docs/results.md, not here."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest


def test_a_small_evaluation_completes_its_laps_within_bounds(tmp_path):
    proc = subprocess.run(
        [
            *(sys.executable, "-m", "encircle.entry", "evaluate"),
            *("--shapes", "3", "--seeds", "1", "--no-repository", "--calm"),
            *("--family", "blob", "--family", "elongated", "--family", "lobed"),
            *("--worst-figures", "0", "--workers", "2", "--out", str(tmp_path)),
        ],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=900,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["missions"] == 3 and summary["failed_to_run"] == 0
    assert summary["operating_area_excursions"] == 0
    by_family = {r["param.family"]: r for r in csv.DictReader((tmp_path / "evaluation.csv").open())}
    # the blob and the lobed spill complete their lap; the elongated 124 m slick (an S about
    # 6 m wide, narrower than the view's near edge is far) is a known failure (NOTES.md): with
    # the realistic camera its first plan came at 688 s of 797 (measured 2026-12-15)
    assert float(by_family["blob"]["encircling.laps"]) >= 1.0
    assert float(by_family["lobed"]["encircling.laps"]) >= 1.0
    assert summary["success_rate"] == pytest.approx(2 / 3)
    # measured: drone p95 0.55 / 0.61 / 0.72 m, vessel 1.07 / 0.80 / 1.26 m (blob, elongated,
    # lobed)
    assert summary["drone_boundary_distance_p95_m"]["median"] < 0.75
    assert summary["vessel_offset_error_p95_m"]["median"] < 1.4
    rows = list(csv.DictReader((tmp_path / "evaluation.csv").open()))
    assert [r["status"] for r in rows] == ["ok"] * 3
