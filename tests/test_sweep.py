"""Sweeps: a grid times seeds on the local pool (20 missions), a failure is a row; Dask."""

import csv

import pytest
from typer.testing import CliRunner

from encircle.cli import app
from encircle.sweep import SweepError, make_jobs, parse_param, run_job, run_sweep

runner = CliRunner()


def test_parse_param_keeps_lists_and_types():
    assert parse_param("vehicles[0].gains.k_gamma=0.3,0.5") == (
        "vehicles[0].gains.k_gamma",
        [0.3, 0.5],
    )
    assert parse_param("world.current=[0.1,0],[0.2,0.1]") == (
        "world.current",
        [[0.1, 0], [0.2, 0.1]],
    )
    with pytest.raises(SweepError):
        parse_param("nothing")


def test_twenty_missions_on_the_local_pool(tmp_path):
    out = tmp_path / "sweep"
    res = runner.invoke(
        app,
        [
            "sweep",
            "paper-pf-asv",
            "--param",
            "vehicles[0].gains.k_gamma=0.3,0.5,0.7,0.9,1.1",
            "--seeds",
            "4",
            "--duration",
            "4",
            "--workers",
            "2",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert len(rows) == 20 and all(r["status"] == "ok" for r in rows)
    assert {r["param.vehicles[0].gains.k_gamma"] for r in rows} == {
        "0.3",
        "0.5",
        "0.7",
        "0.9",
        "1.1",
    }
    assert {r["seed"] for r in rows} == {"0", "1", "2", "3"}
    assert float(rows[0]["sim_time_s"]) == pytest.approx(4.0)
    assert list(out.glob("sweep_*.png"))


def test_a_failed_mission_is_recorded_not_fatal():
    jobs = make_jobs("paper-pf-asv", ["vehicles[0].medusa.thruster_max_n=36,-1"], 1, duration_s=2.0)
    rows = run_sweep(jobs, workers=2)
    assert [r["status"] for r in rows] == ["ok", "failed"]
    assert "thruster_max_n" in rows[1]["error"]


def test_bad_sweep_input_exits_2(tmp_path):
    res = runner.invoke(
        app, ["sweep", "paper-pf-asv", "--param", "world.nope=1,2", "--out", str(tmp_path / "o")]
    )
    assert res.exit_code == 2


def test_dask_backend_on_a_local_cluster():
    pytest.importorskip("dask.distributed")
    jobs = make_jobs("paper-pf-asv", ["vehicles[0].gains.k_gamma=0.4,0.6"], 1, duration_s=2.0)
    rows = run_sweep(jobs, backend="dask")
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert rows == sorted(rows, key=lambda r: r["job"])
    key = "vehicles.medusa.cross_track_error_m.p95"
    assert run_job(jobs[0])[key] == rows[0][key]  # the same mission, the same figures anywhere
