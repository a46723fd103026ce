"""A small evaluation in CI (issue 12): three corpus shapes, one seed, calm weather, realistic
navigation, through the command line as a user runs it. The bounds are the measured figures
with the margin seeds need; the full acceptance run (40 shapes x 3 seeds, wind and current) is
in docs/results.md, not here."""

from __future__ import annotations

import csv
import json
import subprocess
import sys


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
    assert summary["success_rate"] == 1.0
    assert summary["operating_area_excursions"] == 0
    # measured (2026-12-15): drone p95 0.44 / 19.9 / 0.47 m, vessel 1.01 / 18.9 / 1.29 m; the
    # elongated 124 m slick is a known failure (NOTES.md): the medians are the bounds' subject
    assert summary["drone_boundary_distance_p95_m"]["median"] < 0.7
    assert summary["vessel_offset_error_p95_m"]["median"] < 1.8
    rows = list(csv.DictReader((tmp_path / "evaluation.csv").open()))
    assert [r["status"] for r in rows] == ["ok"] * 3
