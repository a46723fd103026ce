"""The team's radio over Cyclone DDS, each test in its own network namespace.

Cyclone binds its receive sockets on 0.0.0.0 even when told to use the loopback interface, so
every test here runs its processes under ``unshare -rn`` (a namespace with only ``lo``, brought
up first): no packet can leave the machine. Skipped when cyclonedds is absent or the machine
refuses namespaces.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cyclonedds")
pytest.importorskip("rosbags")

HERE = Path(__file__).parent


def _namespaced(command: list[str], timeout: float) -> subprocess.CompletedProcess:
    script = "ip link set lo up && exec " + " ".join(f"'{c}'" for c in command)
    return subprocess.run(
        ["unshare", "-rn", "sh", "-c", script],
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
        # the project's localhost configuration, whatever the caller's environment says
        env={k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"},
    )


@pytest.fixture(scope="module", autouse=True)
def _namespace_available():
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.skip("unshare or ip not found")
    probe = _namespaced(["true"], timeout=20)
    if probe.returncode != 0:
        pytest.skip(f"network namespaces refused here: {probe.stderr.strip()}")


def test_hostile_payloads_on_an_agents_topics_are_dropped_and_counted():
    """A second process writes random bytes, truncations of valid messages, valid CDR with bad
    values and a few good messages on the drone's topics: Cyclone refuses at write whatever
    is not CDR of the topic's type; the vessel's receive path rejects and counts each of the
    rest, delivers the good ones, and does not crash."""
    run = _namespaced([sys.executable, str(HERE / "dds_peer.py"), "receive"], timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    sender = out["sender"]
    assert out["sender_rc"] == 0
    hostile = sender["random"]["sent"] + sender["truncated"]["sent"] + sender["bad"]["sent"]
    assert sender["random"]["sent"] + sender["random"]["refused"] == 120
    assert sender["bad"] == {"sent": 20, "refused": 0}  # valid CDR: DDS carries it
    assert sum(out["rejected"].values()) == hostile  # every one that arrived was counted
    assert out["rejected"] == {"rt/drone/gamma": 10, "rt/drone/path_update": 10}
    assert out["delivered"] == sender["good"]["sent"] == 5


def _metrics(folder: Path) -> dict:
    def flat(d: dict, prefix: str = "") -> dict:
        out = {}
        for k, v in d.items():
            if isinstance(v, dict):
                out.update(flat(v, f"{prefix}{k}."))
            else:
                out[prefix + k] = v
        return out

    data = flat(json.loads((folder / "metrics.json").read_text()))
    # wall-clock figures differ from run to run, whatever carries the messages
    return {
        k: v
        for k, v in data.items()
        if k not in {"run_id", "real_time_factor", "wall_time_s"}
        and not k.startswith(("timing_s.", "planner.offset_build_ms."))
        and not k.endswith(("_ms.median", "_ms.p95"))
    }


@pytest.mark.parametrize(
    ("scenario", "duration", "faults"),
    [
        ("paper-lawnmower-quad-2asv", "60", "lossy-30-bursty"),
        ("encircle-team", "100", "slow-radio"),
    ],
)
def test_a_run_over_dds_equals_the_run_in_memory(tmp_path, scenario, duration, faults):
    """The same scenario and seed, the radio in memory and over DDS (topics, CDR, checks, the
    links applied at the receiver): the same metrics, losses and relays included."""
    common = ["run", scenario, "--duration", duration, "--faults", faults, "-q", "--no-figures"]
    encircle = [sys.executable, "-m", "encircle.cli"]
    memory = subprocess.run(
        [*encircle, *common, "--out", str(tmp_path / "memory")],
        capture_output=True,
        text=True,
        timeout=300,
        stdin=subprocess.DEVNULL,
    )
    assert memory.returncode == 0, memory.stderr[-2000:]
    dds = _namespaced(
        [
            *encircle,
            *common,
            "--out",
            str(tmp_path / "dds"),
            "--set",
            "network.transport=cyclonedds",
            "--set",
            "network.dds_domain=7",
        ],
        timeout=300,
    )
    assert dds.returncode == 0, dds.stderr[-2000:]
    a, b = _metrics(tmp_path / "memory"), _metrics(tmp_path / "dds")
    assert len(a) > 100
    assert {k: (a[k], b.get(k)) for k in a if a[k] != b.get(k)} == {}
    assert a["coordination.messages_delivered"] > 80  # the radio carried the traffic (91)


def _run(tmp_path: Path, name: str, *args: str) -> Path:
    out = tmp_path / name
    done = subprocess.run(
        [sys.executable, "-m", "encircle.cli", "run", *args, "--out", str(out), "-q"],
        capture_output=True,
        text=True,
        timeout=300,
        stdin=subprocess.DEVNULL,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return out


def test_launch_in_lock_step_equals_the_run_in_one_process(tmp_path):
    """The world and one onboard process per vehicle over DDS (sensor readings, commands and
    the radio as ROS 2 messages): the metrics of `encircle run`, losses included; and what a
    ROS 2 user sees meanwhile, in standard messages."""
    args = ["paper-lawnmower-quad-2asv", "--duration", "30", "--faults", "lossy-30-bursty"]
    memory = _run(tmp_path, "memory", *args, "--no-figures")
    out = tmp_path / "l"
    vehicles = ["iris", "medusa1", "medusa2"]
    listen = " ".join([sys.executable, str(HERE / "dds_peer.py"), "listen", str(out), *vehicles])
    launch = " ".join([sys.executable, "-m", "encircle.cli", "launch", *args, "--out", str(out)])
    launched = _namespaced(["sh", "-c", f"{listen} > {tmp_path}/seen.json & {launch}; wait"], 400)
    assert launched.returncode == 0, launched.stderr[-2000:]
    assert "started the world and 3 onboard processes" in launched.stderr
    seen = json.loads((tmp_path / "seen.json").read_text())
    counts = seen["counts"]
    for v in vehicles:  # at the record rate, 10 Hz for 30 s; the path once (durable)
        assert counts[f"{v}/odom"] == counts[f"{v}/truth/pose"] == 300
        assert counts[f"{v}/path"] == 1 and seen[f"{v}/path_poses"] == 71  # 7 units of gamma
        assert seen[f"{v}/child_frame_id"] == f"{v}/base_link" and seen[f"{v}/frame_id"] == "map"
        assert seen[f"{v}/estimate_error_m"] < 1.5  # the navigation's error (0.06-0.42 m seen)
    a, b = _metrics(memory), _metrics(out)
    distributed = {k: v for k, v in b.items() if k.startswith("distributed.")}
    assert distributed == {
        "distributed.clock": "lockstep",
        "distributed.processes": 4,
        "distributed.rejected_answers": 0,
    }
    assert {k: (a[k], b.get(k)) for k in a if a[k] != b.get(k)} == {}
    assert (out / "run.mcap").exists() and (out / "xy.png").exists()
    for v in vehicles:  # every gamma broadcast went out on the vehicle's topic
        assert counts[f"{v}/gamma"] == b[f"coordination.broadcasts.{v}"] > 0


_TIMINGS = ("wall_time_s", "real_time_factor", "run_id", "timing_s.", "planner.latency_ms.")
_TIMINGS += ("planner.detection_ms.", "planner.render_ms.", "planner.offset_build_ms.")


def test_the_encircling_mission_launched_equals_its_run(tmp_path):
    """paper-encircle as processes: the world sends each camera image (sensor_msgs/Image in
    a CameraFrame) to the drone's process, which detects, plans and shares the path over its
    radio; its plan reports keep the world's records. The metrics of `encircle run` but for
    wall-clock timings."""
    args = ["paper-encircle", "--duration", "45", "--set", "outputs.figures=false"]
    args += ["--set", "outputs.animation=false"]  # (the figures: the lawn-mower's launch)
    memory = _run(tmp_path, "memory", *args)
    out = tmp_path / "l"
    launch = [sys.executable, "-m", "encircle.cli", "launch", *args, "--out", str(out), "-q"]
    launched = _namespaced(launch, 400)
    assert launched.returncode == 0, launched.stderr[-2000:]
    a, b = _metrics(memory), _metrics(out)
    differ = {k: (a[k], b.get(k)) for k in a if a[k] != b.get(k) and not k.startswith(_TIMINGS)}
    assert differ == {}
    assert 20.0 < b["encircling.boundary_detected_at_s"] < 30.0  # 26.1 s
    assert b["planner.replans"] >= 15 and b["encircling.path_messages"] > 15
    assert b["distributed.processes"] == 3 and b["distributed.rejected_answers"] == 0
    assert (out / "run.mcap").exists()


def test_a_killed_vessel_process_is_held_still_and_the_others_go_on(tmp_path):
    """SIGKILL to one vessel's onboard process once the run is under way: the launcher says
    so, the world holds that vessel still from then on, and the drone and the other vessel
    finish the mission, following as closely as without the loss."""
    whole = _metrics(_run(tmp_path, "whole", "paper-lawnmower-quad-2asv", "--duration", "30"))
    run = _namespaced(
        [
            sys.executable,
            str(HERE / "dds_peer.py"),
            "kill",
            str(tmp_path / "k"),
            "paper-lawnmower-quad-2asv",
            "30",
            "medusa2",
        ],
        timeout=400,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["rc"] == 0 and len(out["killed"]) == 1
    assert "medusa2's onboard process ended with code -9" in out["stderr"]
    m = out["metrics"]
    lost = m["distributed"]["lost_vehicles"]
    assert list(lost) == ["medusa2"] and 0 < lost["medusa2"] < 30
    v = m["vehicles"]

    # its thrusters off from the loss on, wherever the kill landed in the run (under load the
    # 1 s of wall time before it is more of the 30 s simulated: medusa2, which starts ahead,
    # once ended ahead of medusa1): it coasts to a stop while medusa1 goes on (measured, lost
    # at 5.1 s: 3.3 m against 15.7 m, speed 0.42 -> 0.017 m/s)
    def after_loss(name: str) -> np.ndarray:
        track = np.genfromtxt(tmp_path / "k" / f"timeseries_{name}.csv", delimiter=",", names=True)
        return track[track["t"] >= lost["medusa2"]]

    def travelled(a: np.ndarray) -> float:
        return float(np.sum(np.hypot(np.diff(a["x"]), np.diff(a["y"]))))

    stopped, going = after_loss("medusa2"), after_loss("medusa1")
    # coasting down however fast it was when lost, as its drag allows: the Medusa's surge
    # drag is all quadratic (Xu = 0, Xuu = -27.5 N s^2/m^2, m - X_udot = 50 kg), so from u0 a
    # coast of T seconds ends at u0 / (1 + 0.55 u0 T), and from a slow start it hardly slows
    # (measured, the end over that: lost at 5.1 s, 0.42 -> 0.017 m/s, 0.27; at 3.7 s, 0.30
    # -> 0.066, 1.18; at 1.2 s, 0.027 -> 0.024, 1.27; at 2.3 s, 0.114 -> 0.061, 1.46: the
    # sway and yaw it still has feed the surge); under thrust it would keep its 0.5 m/s
    end, at_loss = stopped["speed"][-1], stopped["speed"][0]
    coast = at_loss / (1.0 + 0.55 * at_loss * (stopped["t"][-1] - stopped["t"][0]))
    assert len(stopped) > 10 and end < 1.7 * coast
    assert travelled(stopped) < 0.4 * travelled(going)
    assert np.ptp(stopped["gamma"][stopped["t"] > lost["medusa2"] + 1.0]) == 0.0  # held
    assert v["medusa2"]["final_gamma"] < whole["vehicles.medusa2.final_gamma"] - 0.02
    assert v["iris"]["final_gamma"] >= whole["vehicles.iris.final_gamma"] - 0.01
    p95 = v["medusa1"]["path_following_error_m"]["p95"]
    assert abs(p95 - whole["vehicles.medusa1.path_following_error_m.p95"]) < 0.1
