"""A small evaluation in CI (issue 12): three corpus shapes, one seed, calm weather, realistic
navigation, through the command line as a user runs it. The bounds are the measured figures
with the margin seeds need; the full acceptance run (40 shapes x 3 seeds, wind and current) is
in docs/results.md, not here."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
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
    # all three complete their lap. The elongated 124 m slick (an S about 6 m wide, narrower
    # than the view's near edge is far) did not until session 7 (its first plan came at 688 s
    # of 797); since the first-sight redesign it is sighted at 57 s and completes the lap,
    # but loses the edge at its tips (drone p95 15.2 m, NOTES.md)
    for family in ("blob", "elongated", "lobed"):
        assert float(by_family[family]["encircling.laps"]) >= 1.0
    assert summary["success_rate"] == 1.0
    # measured: drone p95 0.55 / 15.2 / 0.53 m, vessel 0.97 / 14.8 / 1.15 m (blob, elongated,
    # lobed): the medians are the blob's and the lobed spill's
    assert summary["drone_boundary_distance_p95_m"]["median"] < 0.65
    assert summary["vessel_offset_error_p95_m"]["median"] < 1.3
    rows = list(csv.DictReader((tmp_path / "evaluation.csv").open()))
    assert [r["status"] for r in rows] == ["ok"] * 3


@pytest.mark.parametrize("seed", range(4))
def test_the_medians_bootstrap_interval_matches_the_distribution_free_one(seed):
    """Over 120 missions, the median's 95 % interval from order statistics: the k-th and
    (n - k + 1)-th smallest, k the binomial(120, 1/2) 2.5 % point (49). The percentile
    bootstrap lands within two ranks of each end (measured: 0-2 over six samples)."""
    from scipy.stats import binom

    from encircle.evaluate import _stats

    x = np.random.default_rng(seed).normal(0.0, 1.0, 120)
    s = _stats(list(x))
    xs, n = np.sort(x), len(x)
    k = int(binom.ppf(0.025, n, 0.5))
    low, high = (int(np.searchsorted(xs, v)) for v in s["median_ci95"])
    assert abs(low - k) <= 2 and abs(high - (n - k + 1)) <= 2
    lo90, hi90 = s["p90_ci95"]
    assert lo90 < s["p90"] < hi90 and s["median_ci95"][1] < lo90
