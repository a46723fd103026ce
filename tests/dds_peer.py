"""Two DDS peers for the transport tests, run inside a network namespace (tests/test_dds.py).

``receive``: a vessel's radio receive path (``TransportNetwork`` over Cyclone DDS, the vessel
local, the drone remote); it starts ``send`` as a second process, takes what arrives until the
sender is done, and prints what it delivered and rejected as JSON.
``send``: the drone's topics, written with hostile payloads: random bytes, every kind of
truncation of a valid message, valid CDR with bad values, and a few good messages; prints how
many DDS refused at write and how many it sent.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from encircle.coordination.messages import GammaBroadcast, PathUpdate
from encircle.coordination.network import LinkConfig
from encircle.transport.cyclone import CycloneTransport
from encircle.transport.radio import TransportNetwork
from encircle.transport.ros_types import to_cdr, topic_name

IDS = {"drone": 0, "medusa": 1}
GOOD = 5


def _payloads(rng: np.random.Generator) -> list[tuple[str, str, bytes, str]]:
    """(topic, ROS type, payload, kind) to send; kind: random, truncated, bad, good."""
    out = []
    gamma_topic, path_topic = topic_name("drone", "gamma"), topic_name("drone", "path_update")
    g_type, g_raw = to_cdr(GammaBroadcast(0, 1.0, 2.0), [1])
    path = PathUpdate(0, 1.0, 1, 0, rng.normal(size=(6, 2)), (0.0, 1.0))
    p_type, p_raw = to_cdr(path, [1])
    for _ in range(60):
        n = int(rng.integers(1, 120)) * 4
        out.append((gamma_topic, g_type, b"\x00\x01\x00\x00" + rng.bytes(n), "random"))
        out.append((path_topic, p_type, rng.bytes(n), "random"))
    for raw, topic, ros_type in ((g_raw, gamma_topic, g_type), (p_raw, path_topic, p_type)):
        for n in range(4, len(raw), 4):
            out.append((topic, ros_type, raw[:n], "truncated"))
    bad = [
        GammaBroadcast(0, 1.0, float("nan")),
        GammaBroadcast(1, 1.0, 2.0),  # claims to be the vessel, on the drone's topic
        PathUpdate(0, 1.0, 2, 0, np.full((4, 2), np.inf)),
        PathUpdate(0, 1.0, 3, 0, np.zeros((5000, 2))),  # more points than a path has
    ]
    for message in bad:
        ros_type, raw = to_cdr(message, [1])
        topic = gamma_topic if isinstance(message, GammaBroadcast) else path_topic
        out.extend((topic, ros_type, raw, "bad") for _ in range(5))
    for k in range(GOOD):
        ros_type, raw = to_cdr(GammaBroadcast(0, 2.0 + k, float(k)), [1])
        out.append((gamma_topic, ros_type, raw, "good"))
    return out


def send() -> None:
    bus = CycloneTransport()
    rng = np.random.default_rng(7)
    payloads = _payloads(rng)
    g_type, g_raw = to_cdr(GammaBroadcast(0, 0.0, 0.0), [])
    p_type, p_raw = to_cdr(PathUpdate(0, 0.0, 0, 0, np.zeros((4, 2))), [])
    # a message addressed to nobody opens each topic; then wait for the vessel to match
    bus.publish(topic_name("drone", "gamma"), g_type, g_raw)
    bus.publish(topic_name("drone", "path_update"), p_type, p_raw, durable=True)
    for topic in (topic_name("drone", "gamma"), topic_name("drone", "path_update")):
        if not bus.wait_for_readers(topic, 1, timeout_s=20.0):
            raise SystemExit(f"no reader matched {topic}")
    counts: dict[str, dict[str, int]] = {}
    for topic, ros_type, payload, kind in payloads:
        entry = counts.setdefault(kind, {"sent": 0, "refused": 0})
        try:
            bus.publish(topic, ros_type, payload, durable=topic.endswith("path_update"))
            entry["sent"] += 1
        except ValueError:
            entry["refused"] += 1
        time.sleep(0.002)  # within the readers' KEEP_LAST 10 between takes
    bus.flush()
    print(json.dumps(counts), flush=True)
    time.sleep(1.0)
    bus.close()


def receive() -> None:
    bus = CycloneTransport()
    net = TransportNetwork(np.random.default_rng(0), bus, IDS, local=["medusa"])
    net.connect("drone", "medusa", LinkConfig(latency_s=0.0))
    sender = subprocess.Popen([sys.executable, __file__, "send"], stdout=subprocess.PIPE, text=True)
    delivered = 0
    t0 = time.monotonic()
    done_at = None
    while time.monotonic() - t0 < 60.0:
        delivered += len(net.deliver(1e9))
        if done_at is None and sender.poll() is not None:
            done_at = time.monotonic()
        if done_at is not None and time.monotonic() - done_at > 0.5:
            break
        time.sleep(0.001)
    out = sender.stdout.read() if sender.stdout else ""
    sent = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
    print(
        json.dumps(
            {
                "sender": sent,
                "sender_rc": sender.returncode,
                "delivered": delivered,
                "taken": net.taken,
                "rejected": net.rejected,
            }
        )
    )
    bus.close()


def _pids_of(needle: str) -> list[int]:
    """The processes whose command line holds ``needle`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if needle in cmdline:
                out.append(int(entry.name))
    return out


def kill_one() -> None:
    """``encircle launch`` of a scenario, and one vessel's onboard process killed (SIGKILL)
    once the run is under way; prints the launch's exit code, what it said and the metrics."""
    out, scenario, duration, victim = Path(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
    cmd = [sys.executable, "-m", "encircle.cli", "launch", scenario, "--duration", duration]
    cmd += ["--out", str(out), "--force", "-q", "--agent-timeout", "2"]
    launch = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    while not (out / "run.mcap.partial").exists() and time.monotonic() < deadline:
        time.sleep(0.05)  # the world opens its log when every vehicle is ready
    time.sleep(1.0)
    killed = _pids_of(f"--vehicle {victim}")
    for pid in killed:
        os.kill(pid, signal.SIGKILL)
    _, err = launch.communicate(timeout=300)
    metrics = json.loads((out / "metrics.json").read_text()) if launch.returncode == 0 else {}
    print(
        json.dumps({"rc": launch.returncode, "killed": killed, "stderr": err, "metrics": metrics})
    )


def listen() -> None:
    """A ROS 2 user's view of a launched team: the standard topics each process publishes,
    decoded with rosbags as the types they claim, until the run's metrics appear."""
    from encircle.distributed import telemetry
    from encircle.transport.ros_types import typestore

    out, vehicles = Path(sys.argv[2]), sys.argv[3:]
    bus = CycloneTransport()
    kinds = {
        "odom": (telemetry.ODOMETRY, False),
        "path": (telemetry.PATH, True),
        "truth/pose": (telemetry.POSE, False),
        "gamma": ("encircle_msgs/msg/GammaBroadcast", False),
    }
    subs = {
        (v, k): (ros_type, bus.subscribe(topic_name(v, k), ros_type, durable))
        for v in vehicles
        for k, (ros_type, durable) in kinds.items()
    }
    store = typestore()
    counts = {f"{v}/{k}": 0 for v, k in subs}
    last: dict[str, object] = {}
    deadline = time.monotonic() + 300.0
    done_at = None
    while time.monotonic() < deadline:
        bus.wait(0.05)
        for (v, k), (ros_type, sub) in subs.items():
            for payload in sub.take():
                msg = store.deserialize_cdr(payload, ros_type)
                counts[f"{v}/{k}"] += 1
                last[f"{v}/{k}"] = msg
        if done_at is None and (out / "metrics.json").exists():
            done_at = time.monotonic()
        if done_at is not None and time.monotonic() - done_at > 0.5:
            break
    summary = {"counts": counts}
    for v in vehicles:
        odom, truth, path = (
            last.get(f"{v}/odom"),
            last.get(f"{v}/truth/pose"),
            last.get(f"{v}/path"),
        )
        if odom is not None and truth is not None:
            a, b = odom.pose.pose.position, truth.pose.position  # type: ignore[attr-defined]
            summary[f"{v}/estimate_error_m"] = math.hypot(a.x - b.x, a.y - b.y)
            summary[f"{v}/child_frame_id"] = odom.child_frame_id  # type: ignore[attr-defined]
        if path is not None:
            summary[f"{v}/path_poses"] = len(path.poses)  # type: ignore[attr-defined]
            summary[f"{v}/frame_id"] = path.header.frame_id  # type: ignore[attr-defined]
    print(json.dumps(summary), flush=True)
    bus.close()


if __name__ == "__main__":
    roles = {"send": send, "receive": receive, "kill": kill_one, "listen": listen}
    roles[sys.argv[1]]()
