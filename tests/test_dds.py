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
        and not k.startswith("timing_s.")
        and not k.endswith(("_ms.median", "_ms.p95"))
    }


@pytest.mark.parametrize(
    ("scenario", "duration", "faults"),
    [
        ("paper-lawnmower-quad-2asv", "90", "lossy-30-bursty"),
        ("encircle-team", "150", "slow-radio"),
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
    assert a["coordination.messages_delivered"] > 100  # the radio carried the traffic
