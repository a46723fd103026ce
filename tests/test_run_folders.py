"""Run folders under concurrency and signals (issue 15): never a mixed folder, never a broken log.

Each case starts real ``encircle`` processes, as a user or a batch system would."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import NonSeekingReader, SeekingReader

from encircle.analysis.report import run_ids

ENCIRCLE = [sys.executable, "-m", "encircle.entry"]


def _default_signals() -> None:
    """In the child: the handled signals at their default action, whatever this process
    inherited (a test suite started in the background ignores SIGINT, and so would the run)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def start(*args: str, cwd: Path | None = None, ignoring=()) -> subprocess.Popen:
    """``encircle`` as a user starts it from a terminal; ``ignoring``: signals it is started
    ignoring (as ``nohup`` or a shell's ``&`` start it)."""

    def setup() -> None:
        _default_signals()
        for sig in ignoring:
            signal.signal(sig, signal.SIG_IGN)

    return subprocess.Popen(
        [*ENCIRCLE, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
        cwd=cwd,
        preexec_fn=setup,
    )


def assert_one_complete_run(folder: Path, seed: int | None = None) -> None:
    """metrics, scenario and log name the same run (and the seed asked for)."""
    ids = run_ids(folder)
    assert set(ids) == {"metrics.json", "scenario.yaml", "run.mcap"}, ids
    assert len(set(ids.values())) == 1, ids
    metrics = json.loads((folder / "metrics.json").read_text())
    if seed is not None:
        assert metrics["seed"] == seed
        assert f"\nseed: {seed}\n" in (folder / "scenario.yaml").read_text()
    assert not list(folder.glob("*.tmp")) and not list(folder.glob("*.partial"))


def test_ten_runs_into_one_folder_give_one_run_and_nine_refusals(tmp_path):
    out = tmp_path / "shared"
    procs = [
        start("run", "paper-pf-asv", "--duration", "3", "--seed", str(i), "--out", str(out), "-q")
        for i in range(10)
    ]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    ok = [i for i, (code, _) in enumerate(results) if code == 0]
    assert len(ok) == 1, results
    for code, err in (r for i, r in enumerate(results) if i not in ok):
        assert code == 2 and "Traceback" not in err
        assert "another run is writing there" in err or "holds a previous run" in err, err
    assert_one_complete_run(out, seed=ok[0])


def test_ten_runs_started_together_land_in_ten_folders(tmp_path):
    procs = [
        start("run", "paper-pf-asv", "--duration", "3", "--seed", str(i), "-q", cwd=tmp_path)
        for i in range(10)
    ]
    assert [p.wait(timeout=300) for p in procs] == [0] * 10
    folders = sorted((tmp_path / "runs").iterdir())
    assert len(folders) == 10
    seeds = set()
    for folder in folders:
        assert_one_complete_run(folder)
        seeds.add(json.loads((folder / "metrics.json").read_text())["seed"])
    assert seeds == set(range(10))


def test_a_reused_folder_is_refused_and_force_leaves_only_the_new_run(tmp_path):
    out = tmp_path / "r"
    args = ["run", "paper-encircle", "--duration", "3", "--out", str(out), "-q"]
    assert start(*args, "--seed", "1").wait(timeout=300) == 0
    (out / "notes.txt").write_text("mine")  # not an output: --force leaves it alone
    first = run_ids(out)["metrics.json"]
    again = start(*args, "--seed", "2")
    assert again.wait(timeout=300) == 2
    assert "holds a previous run" in again.stderr.read()
    assert run_ids(out)["metrics.json"] == first  # nothing already written is lost
    # the second run writes no GIF: with --force the first run's GIF must go
    forced = start(*args, "--seed", "2", "--set", "outputs.animation=false", "--force")
    assert forced.wait(timeout=300) == 0, forced.stderr.read()
    assert_one_complete_run(out, seed=2)
    assert not (out / "mission.gif").exists()
    assert (out / "notes.txt").read_text() == "mine"


def test_report_refuses_a_folder_of_mixed_runs(tmp_path):
    from typer.testing import CliRunner

    from encircle.cli import app

    out = tmp_path / "r"
    assert start("run", "paper-pf-asv", "--duration", "2", "--out", str(out), "-q").wait() == 0
    text = (out / "scenario.yaml").read_text().split("\n", 1)[1]
    (out / "scenario.yaml").write_text(
        "# encircle run 20000101T000000000000Z-000000000000\n" + text
    )
    res = CliRunner().invoke(app, ["report", str(out)])
    assert res.exit_code == 2
    assert "belong to different runs" in res.output


SIGNALS = [signal.SIGTERM, signal.SIGHUP, signal.SIGINT]


@given(
    delay=st.floats(0.0, 5.0),
    more=st.lists(st.tuples(st.sampled_from(SIGNALS), st.floats(0.0, 0.5)), max_size=2),
    first=st.sampled_from(SIGNALS),
)
@settings(
    max_examples=4,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
def test_signals_at_random_times_leave_a_readable_log_and_no_half_metrics(
    tmp_path_factory, delay, more, first
):
    out = tmp_path_factory.mktemp("sig") / "r"
    proc = start("run", "paper-encircle", "--duration", "60", "--out", str(out), "-q")
    time.sleep(delay)
    proc.send_signal(first)
    for sig, gap in more:
        time.sleep(gap)
        proc.send_signal(sig)
    code = proc.wait(timeout=300)
    err = proc.stderr.read()
    assert "Traceback" not in err and "Exception ignored" not in err, err
    if code == -first:  # it came before the interpreter had started: nothing can be written
        assert not out.exists()
        return
    # signals that land within one bytecode interval are handled in signal-number order, not
    # in the order sent (CPython runs its pending handlers from signal 1 up): any of a burst
    # sent within a millisecond may be the one reported
    burst = {first}
    for sig, gap in more:
        if gap >= 1e-3:
            break
        burst.add(sig)
    codes = {128 + s for s in burst}
    assert code == 0 or code in codes, (code, err)
    log = out / "run.mcap"
    if log.exists():
        with log.open("rb") as fh:
            seeking = sum(1 for _ in SeekingReader(fh).iter_messages())
        with log.open("rb") as fh:
            streaming = sum(1 for _ in NonSeekingReader(fh).iter_messages())
        assert seeking == streaming  # both readers read it whole (it may hold no message yet)
    if (out / "metrics.json").exists():  # only a finished run has metrics, and whole ones
        assert_one_complete_run(out)
    else:
        assert code in codes
    assert not list(out.glob("*.tmp"))


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_mid_run_says_where_the_log_is(tmp_path, sig):
    out = tmp_path / "r"
    proc = start("run", "paper-encircle", "--duration", "600", "--out", str(out), "-q")
    deadline = time.monotonic() + 120
    while not (out / "run.mcap.partial").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(sig)
    assert proc.wait(timeout=120) == 128 + sig
    err = proc.stderr.read()
    assert f"interrupted ({signal.Signals(sig).name}): {out / 'run.mcap'} holds the run" in err
    assert not (out / "metrics.json").exists()
    with (out / "run.mcap").open("rb") as fh:
        assert sum(1 for _ in SeekingReader(fh).iter_messages()) > 0


def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(c) for c in path.read_text().split()] if path.exists() else []


def _alive(pid: int) -> bool:
    """Running, not a zombie left for init to reap."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, IndexError):
        return False


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=lambda s: s.name)
def test_a_signal_to_a_sweep_ends_its_workers_and_drops_the_queue(tmp_path, sig):
    """Six missions of a simulated day on two workers: a signal to the sweep ends it and both
    running missions within seconds (until session 18 leaving the pool's block waited for
    every queued mission, and a worker turned a SIGTERM into a failed row and took the next
    job)."""
    proc = start(
        "sweep", "paper-pf-asv", "--param", "vehicles[0].gains.k_gamma=0.3,0.5,0.7",
        "--seeds", "2", "--duration", "86400", "--workers", "2", "--out", str(tmp_path / "s"),
    )  # fmt: skip
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while len(workers) < 2 and time.monotonic() < deadline:
            workers = _children(proc.pid)
            time.sleep(0.05)
        assert len(workers) == 2, workers
        time.sleep(2.0)  # both are inside a mission
        proc.send_signal(sig)
        assert proc.wait(timeout=60) == 128 + sig
        deadline = time.monotonic() + 10
        while any(map(_alive, workers)) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not [w for w in workers if _alive(w)]
        assert not (tmp_path / "s" / "sweep.csv").exists()
    finally:
        proc.kill()
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)


def test_a_signal_while_the_animation_is_drawn_ends_it_and_leaves_no_half_file(tmp_path):
    """The animation is drawn in a child beside the figures (encircle/background.py): a
    SIGTERM once the figures are written ends the run and the child, and neither the GIF nor
    its temporary file is left (400 frames: the child is still drawing)."""
    out = tmp_path / "r"
    proc = start(
        "run", "paper-encircle", "--duration", "30", "--out", str(out), "-q",
        "--set", "outputs.animation_frames=400", "--set", "outputs.video=false",
    )  # fmt: skip
    deadline = time.monotonic() + 240
    while not (out / "point_clouds.png").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=120) == 128 + signal.SIGTERM
    time.sleep(2.0)  # a child left running would write the GIF by now
    assert not (out / "metrics.json").exists()
    assert not (out / "mission.gif").exists() and not list(out.glob("*.tmp"))


def test_a_run_started_under_nohup_is_not_stopped_by_a_hang_up(tmp_path):
    """Started ignoring SIGHUP (as ``nohup`` starts it), a hang-up mid-run leaves it running
    to its end; the signals it was not told to ignore still stop it (until session 11 every
    handled signal was routed, and the hang-up stopped the run)."""
    out = tmp_path / "r"
    proc = start(
        "run",
        "paper-encircle",
        "--duration",
        "30",
        "--out",
        str(out),
        "-q",
        "--no-figures",
        ignoring=(signal.SIGHUP,),
    )
    deadline = time.monotonic() + 120
    while not (out / "run.mcap.partial").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGHUP)
    assert proc.wait(timeout=300) == 0, proc.stderr.read()
    assert_one_complete_run(out)


def test_a_run_folder_replays_from_another_working_directory(tmp_path):
    """scenario.yaml holds the outline's copy and the origin used: the metrics come back."""
    repo = Path(__file__).resolve().parents[1]
    outline = repo / "src/encircle/data/outlines/lisbon_crescent.geojson"
    first, second = tmp_path / "first", tmp_path / "elsewhere"
    second.mkdir()
    args = ["--duration", "30", "-q", "--set", "outputs.animation=false"]
    run = start(
        "run",
        "paper-encircle",
        "--set",
        f"spill.outline={outline}",
        *args,
        "--out",
        str(first),
        cwd=repo,
    )
    assert run.wait(timeout=300) == 0, run.stderr.read()
    assert (first / "outline.geojson").read_bytes() == outline.read_bytes()
    kept = (first / "scenario.yaml").read_text()
    assert "outline: outline.geojson" in kept and "origin:" in kept
    replay = start("run", str(first / "scenario.yaml"), *args, "--out", "again", cwd=second)
    assert replay.wait(timeout=300) == 0, replay.stderr.read()

    def figures(folder: Path) -> dict:
        m = json.loads((folder / "metrics.json").read_text())
        for volatile in ("run_id", "wall_time_s", "real_time_factor", "timing_s"):
            m.pop(volatile)
        for key in ("latency_ms", "detection_ms", "render_ms", "offset_build_ms"):
            m["planner"].pop(key)
        return m

    assert figures(first) == figures(second / "again")
