"""The live view: a real WebSocket client (the ``websockets`` package) connects to a running
``encircle run --live`` on 127.0.0.1, subscribes to channels and decodes their messages."""

from __future__ import annotations

import asyncio
import json
import re
import struct
import subprocess
import sys
import time

import pytest

websockets = pytest.importorskip("websockets")
from websockets.asyncio.client import connect  # noqa: E402

SUBPROTOCOL = "foxglove.sdk.v1"  # the Foxglove WebSocket protocol, as foxglove-sdk names it


def _start_live_run(tmp_path) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen(
        [
            *(sys.executable, "-m", "encircle.entry"),
            *("run", "paper-lawnmower-quad-2asv", "--duration", "60", "-q"),
            *("--out", str(tmp_path / "r"), "--live", "--port", "0", "--speed", "20"),
        ],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stdin=subprocess.DEVNULL,
        text=True,
    )
    deadline = time.monotonic() + 120
    assert proc.stderr is not None
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        found = re.search(r"live view on (ws://127\.0\.0\.1:\d+)", line)
        if found:
            return proc, found.group(1)
        if not line and proc.poll() is not None:
            break
    proc.kill()
    raise AssertionError("the live view never said where it listens")


async def _watch(url: str, topics: set[str], wanted: int) -> tuple[dict, dict[str, list]]:
    async with connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        channels: dict[int, dict] = {}
        info: dict = {}
        received: dict[str, list] = {t: [] for t in topics}
        subscribed: dict[int, str] = {}
        async with asyncio.timeout(60):
            while min(len(v) for v in received.values()) < wanted:
                frame = await ws.recv()
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] == "serverInfo":
                        info = msg
                    elif msg["op"] == "advertise":
                        new = []
                        for ch in msg["channels"]:
                            channels[ch["id"]] = ch
                            if ch["topic"] in topics and ch["id"] not in subscribed.values():
                                sub = len(subscribed) + 1
                                subscribed[sub] = ch["topic"]
                                new.append({"id": sub, "channelId": ch["id"]})
                        if new:
                            await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                    continue
                if frame[0] != 1:  # 1: message data
                    continue
                sub, log_time = struct.unpack_from("<IQ", frame, 1)
                received[subscribed[sub]].append((log_time, frame[13:]))
        return info, {"channels": channels, **received}


def test_a_websocket_client_subscribes_and_decodes_a_live_run(tmp_path):
    proc, url = _start_live_run(tmp_path)
    try:
        info, got = asyncio.run(_watch(url, {"/medusa1/state", "/tf"}, wanted=5))
    finally:
        proc.terminate()
        proc.wait(timeout=60)
    assert info["name"]
    by_topic = {ch["topic"]: ch for ch in got["channels"].values()}
    state = by_topic["/medusa1/state"]
    assert state["encoding"] == "json" and state["schemaName"] == "encircle.VehicleState"
    assert "[m]" in json.loads(state["schema"])["properties"]["cross_track"]["description"]
    rows = [json.loads(payload) for _, payload in got["/medusa1/state"]]
    times = [r["t"] for r in rows]
    assert times == sorted(times)
    # the live messages are the log's: the same rows at the same log times in run.mcap
    from mcap.reader import make_reader

    with (tmp_path / "r" / "run.mcap").open("rb") as fh:
        logged = {
            m.log_time: json.loads(m.data)
            for _, _, m in make_reader(fh).iter_messages(topics=["/medusa1/state"])
        }
    for log_time, payload in got["/medusa1/state"]:
        assert logged[log_time] == json.loads(payload)
    # /tf is protobuf (foxglove.FrameTransforms): decode it with the advertised schema
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    tf = by_topic["/tf"]
    assert tf["encoding"] == "protobuf" and tf["schemaName"] == "foxglove.FrameTransforms"
    import base64

    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(tf["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("foxglove.FrameTransforms"))
    frames = cls.FromString(got["/tf"][0][1])
    assert {t.child_frame_id for t in frames.transforms} >= {"medusa1", "medusa2"}
