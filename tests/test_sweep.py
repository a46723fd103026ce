"""Sweeps: a grid times seeds on the local pool (20 missions), a failure is a row; Dask."""

import csv

import pytest
from typer.testing import CliRunner

from encircle.cli import app
from encircle.sweep import (
    Job,
    SweepError,
    longest_first,
    make_jobs,
    parse_param,
    run_job,
    run_sweep,
)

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


def test_jobs_start_longest_first_and_rows_come_back_in_job_order():
    """LPT order: by time limit, longest first, a job without a limit before all, ties by
    index; the table keeps the jobs' own order."""
    limits = [30.0, None, 90.0, 30.0, 60.0]
    jobs = [Job(i, "paper-pf-asv", (), (), 0, d) for i, d in enumerate(limits)]
    assert [j.index for j in longest_first(jobs)] == [1, 2, 4, 0, 3]
    short = [Job(i, "paper-pf-asv", (), (), i, d) for i, d in enumerate((1.0, 3.0, 2.0))]
    rows = run_sweep(short, workers=2)
    assert [r["job"] for r in rows] == [0, 1, 2]
    assert [r["sim_time_s"] for r in rows] == pytest.approx([1.0, 3.0, 2.0], abs=0.02)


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


def _listening(pids: set[int]) -> list[str]:
    """The addresses of the listening TCP sockets of ``pids`` (from /proc)."""
    import os
    import socket
    import struct

    inodes: set[str] = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            continue
    found = []
    for table, family in (("/proc/net/tcp", socket.AF_INET), ("/proc/net/tcp6", socket.AF_INET6)):
        for line in open(table).read().splitlines()[1:]:
            f = line.split()
            if f[3] != "0A" or f[9] not in inodes:  # 0A: LISTEN
                continue
            raw = bytes.fromhex(f[1].split(":")[0])
            words = struct.unpack(f"<{len(raw) // 4}I", raw)
            host = socket.inet_ntop(family, struct.pack(f">{len(words)}I", *words))
            found.append(host)
    return found


def _descendants() -> set[int]:
    import os

    kids: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                ppid = int(open(f"/proc/{entry}/stat").read().rsplit(")", 1)[1].split()[1])
            except OSError:
                continue
            kids.setdefault(ppid, []).append(int(entry))
    out, todo = set(), [os.getpid()]
    while todo:
        pid = todo.pop()
        out.add(pid)
        todo += kids.get(pid, [])
    return out


def test_ray_backend_on_a_local_instance_bound_to_loopback():
    import importlib.util

    if importlib.util.find_spec("ray") is None:  # not imported here: the sweep sets it up first
        pytest.skip("ray is not installed (pip install 'encircle[ray]')")
    jobs = make_jobs("paper-pf-asv", ["vehicles[0].gains.k_gamma=0.4,0.6"], 1, duration_s=2.0)
    seen: list[list[str]] = []  # after each row, while the instance runs: what do its servers bind?
    rows = run_sweep(
        jobs, backend="ray", workers=2, done=lambda: seen.append(_listening(_descendants()))
    )
    assert [r["status"] for r in rows] == ["ok", "ok"]
    key = "vehicles.medusa.cross_track_error_m.p95"
    assert run_job(jobs[0])[key] == rows[0][key]  # the same mission, the same figures anywhere
    loopback = {"127.0.0.1", "::1", "::ffff:127.0.0.1"}
    assert len(seen) == 2 and all(seen), "no listening socket of the Ray instance was found"
    assert set(seen[0]) <= loopback, f"Ray listened beyond loopback: {seen[0]}"
    import ray

    assert not ray.is_initialized()  # the instance the sweep started is gone
