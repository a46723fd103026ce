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


def _rows(values_drone, values_lost, outlines=None):
    outlines = outlines or [f"{i:03d}-blob" for i in range(len(values_drone))]
    return [
        {
            "status": "ok",
            "param.outline": o,
            "seed": 0.0,
            "vehicles.iris.kind": "quadrotor",
            "vehicles.medusa.kind": "asv",
            "vehicles.iris.boundary_distance_m.p95": d,
            "encircling.lost_boundary_s": lost,
        }
        for o, d, lost in zip(outlines, values_drone, values_lost, strict=True)
    ]


def test_a_shift_on_every_mission_is_the_change_with_no_spread():
    """B = A + 0.5 m on every mission: the median change and the p90's change are 0.5 m, and
    every paired resample says so (the interval is the point). A mission only B ran is not
    paired."""
    from encircle.evaluate import compare_evaluations

    x = np.random.default_rng(1).gamma(2.0, 1.0, 40)
    a = _rows(x, np.zeros(40))
    b = _rows(x + 0.5, np.zeros(40)) + _rows([9.0], [0.0], ["999-extra"])
    e = compare_evaluations(a, b)
    assert (e["missions"], e["only_a"], e["only_b"]) == (40, 0, 1)
    d = e["drone_boundary_distance_p95_m"]
    assert d["median_change"] == pytest.approx(0.5) and d["p90_change"] == pytest.approx(0.5)
    assert d["median_change_ci95"] == pytest.approx([0.5, 0.5])
    assert d["p90_change_ci95"] == pytest.approx([0.5, 0.5], abs=1e-12)
    assert e["lost_boundary_s"]["median_change_ci95"] == [0.0, 0.0]


def test_pairing_is_tighter_than_two_evaluations_intervals():
    """Missions of very different difficulty, B better by about 10 % each: the paired interval
    of the median change excludes 0 (measured [-0.23, -0.13] m), while the two evaluations'
    own median intervals overlap ([1.25, 2.29] and [1.14, 2.11] m)."""
    from encircle.evaluate import _stats, compare_evaluations

    rng = np.random.default_rng(2)
    x = rng.lognormal(0.5, 1.0, 60)
    y = x * rng.normal(0.9, 0.02, 60)
    e = compare_evaluations(_rows(x, np.zeros(60)), _rows(y, np.zeros(60)))
    lo, hi = e["drone_boundary_distance_p95_m"]["median_change_ci95"]
    assert lo < hi < 0.0
    a_ci, b_ci = _stats(list(x))["median_ci95"], _stats(list(y))["median_ci95"]
    assert b_ci[1] > a_ci[0]  # overlapping


def test_compare_tabulates_two_evaluations_and_refuses_a_mix(tmp_path):
    import csv as csv_module

    from typer.testing import CliRunner

    from encircle.cli import app

    x = np.linspace(1.0, 5.0, 10)
    for name, values in (("a", x), ("b", x + 1.0)):
        (tmp_path / name).mkdir()
        rows = _rows(values, np.zeros(10))
        with (tmp_path / name / "evaluation.csv").open("w", newline="") as fh:
            w = csv_module.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    runner = CliRunner()
    res = runner.invoke(app, ["compare", str(tmp_path / "a"), str(tmp_path / "b")])
    assert res.exit_code == 0, res.output
    assert "10 missions in common" in res.output
    assert res.output.count("[1.00,") == 2  # the drone's median and p90 change, both 1 m
    (tmp_path / "run").mkdir()
    res = runner.invoke(app, ["compare", str(tmp_path / "a"), str(tmp_path / "run")])
    assert res.exit_code == 2 and "two evaluation folders" in res.output


def test_the_wind_drift_is_drawn_within_its_ranges_and_leaves_the_earlier_draws_alone():
    """The slick's wind drift factor and deflection are drawn per mission (so the slick does not
    drift exactly as the planner's prior assumes), after the wind, current and shear, which
    stay those of the tables measured before: job 72 of the 40 x 3 corpus (seed 0) had the
    wind (1.9177, 5.2742) m/s in docs/evaluations/corpus40x3-constrain-rtk-9967f8b.csv.gz."""
    from encircle.evaluate import Conditions

    assert Conditions().draw(72)["world.wind"] == [1.9177, 5.2742]
    fixed = Conditions(wind_drift_factor=(0.03, 0.03), wind_drift_deflection_deg=(0.0, 0.0))
    factors, angles = [], []
    for seed in range(300):
        drawn, old = Conditions().draw(seed), fixed.draw(seed)
        for key in ("world.wind", "world.current", "world.current_gradient"):
            assert drawn[key] == old[key]
        assert old["spill.wind_drift_factor"] == 0.03
        factors.append(drawn["spill.wind_drift_factor"])
        angles.append(drawn["spill.wind_drift_deflection_deg"])
    assert 0.025 <= min(factors) < 0.0255 and 0.0445 < max(factors) <= 0.045
    assert 0.0 <= min(angles) < 0.5 and 19.5 < max(angles) <= 20.0
    assert abs(np.mean(factors) - 0.035) < 0.0012  # uniform: sd of the mean 0.00033


def test_a_users_wind_drift_wins_and_a_bad_range_is_refused(tmp_path):
    from typer.testing import CliRunner

    from encircle.cli import app
    from encircle.errors import SweepError
    from encircle.evaluate import Conditions, Evaluation, corpus_outlines, make_jobs

    ev = Evaluation(
        outlines=corpus_outlines(1), seeds=(0,), overrides=("spill.wind_drift_factor=0.05",)
    )
    sets = make_jobs(ev, tmp_path)[0].overrides
    drawn = [s for s in sets if s.startswith("spill.wind_drift_factor=")]
    assert len(drawn) == 2 and drawn[-1] == "spill.wind_drift_factor=0.05"
    from encircle.config.loading import load_scenario

    assert load_scenario("paper-encircle", list(sets)).spill.wind_drift_factor == 0.05
    with pytest.raises(SweepError, match="wind_drift_factor: expected 0 <= low <= high"):
        Conditions(wind_drift_factor=(0.05, 0.01))
    with pytest.raises(SweepError, match="wind_drift_deflection_deg"):
        Conditions(wind_drift_deflection_deg=(0.0, 90.0))
    res = CliRunner().invoke(app, ["evaluate", "--wind-drift-factor", "0.05", "0.01"])
    assert res.exit_code == 2
    assert "wind_drift_factor: expected 0 <= low <= high <= 0.2, got 0.05, 0.01" in res.output
