"""What the world and a vehicle's onboard stack exchange each tick, as ROS 2 messages.

The world publishes ``rt/<vehicle>/sensors`` (``encircle_msgs/msg/VehicleSensors``: the
readings of the sensors due this tick); the vehicle answers on ``rt/<vehicle>/step``
(``VehicleStep``: the law's command, and what the records need of its onboard state), and at
the end on ``rt/<vehicle>/report`` (``AgentReport``: its radio's links). Readings travel as
float64, so the onboard side computes with exactly the numbers it would get in one process.
Every payload is checked as the radio's are (``from_cdr``-style: it must decode as its type,
re-encode to its length, and have the sizes its vehicle kind needs); a bad one raises
:class:`~encircle.errors.MessageError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from encircle.errors import MessageError
from encircle.transport.ros_types import PACKAGE, checked_decode, header, typestore

SENSORS = f"{PACKAGE}/msg/VehicleSensors"
STEP = f"{PACKAGE}/msg/VehicleStep"
REPORT = f"{PACKAGE}/msg/AgentReport"
READY = 2**32 - 1  # the tick of a vehicle's "ready" step
MAX_BYTES = 1 << 20  # a step carries the path updates of its tick

#: reading name -> (size for a vessel, size for a drone); 0: never for that kind
_SIZES = {
    "fix": (2, 3),
    "velocity": (0, 3),
    "dvl": (2, 0),
    "heading": (1, 0),
    "accel": (0, 3),
    "baro": (0, 1),
}
_SCALARS = {"heading", "baro"}


def _decode(ros_type: str, data: bytes) -> Any:
    return checked_decode(ros_type, data, MAX_BYTES)


@dataclass
class Sensors:
    tick: int
    time: float
    readings: dict[str, Any]
    initial: bool = False
    available: bool = True
    finish: bool = False
    radio_expected: tuple[int, ...] = ()
    first_sight: float | None = None  # the drone's first sight of the spill [s]
    frames: int = 0  # camera frames sent to this vehicle so far


def encode_sensors(s: Sensors) -> bytes:
    store = typestore()
    r = s.readings
    fix = r.get("fix", ())
    fields: dict[str, Any] = {
        "header": header(store, s.time),
        "tick": int(s.tick),
        "time": float(s.time),
        "initial": s.initial,
        "available": s.available,
        "finish": s.finish,
        "fix_withheld": "fix" in r and fix is None,
        "radio_expected": np.asarray(s.radio_expected, dtype=np.uint32),
        "first_sight": math.nan if s.first_sight is None else float(s.first_sight),
        "frames": int(s.frames),
    }
    for name in _SIZES:
        value = r.get(name)
        if value is None:
            fields[name] = np.zeros(0)
        else:
            fields[name] = np.atleast_1d(np.asarray(value, dtype=np.float64)).copy()
    return bytes(store.serialize_cdr(store.types[SENSORS](**fields), SENSORS))


def decode_sensors(data: bytes, kind: str) -> Sensors:
    """``kind``: the receiving vehicle's (``asv`` or ``quadrotor``), whose sizes are checked."""
    msg = _decode(SENSORS, data)
    column = 0 if kind == "asv" else 1
    readings: dict[str, Any] = {}
    for name, sizes in _SIZES.items():
        value = np.asarray(getattr(msg, name), dtype=float)
        if value.size == 0:
            continue
        if value.size != sizes[column]:
            raise MessageError(f"{SENSORS}: {name} has {value.size} values, not {sizes[column]}")
        readings[name] = float(value[0]) if name in _SCALARS else value.copy()
    if msg.fix_withheld:
        readings["fix"] = None
    if not math.isfinite(msg.time):
        raise MessageError(f"{SENSORS}: time is not finite")
    expected = tuple(int(n) for n in msg.radio_expected)
    first_sight = None if math.isnan(msg.first_sight) else float(msg.first_sight)
    if first_sight is not None and not math.isfinite(first_sight):
        raise MessageError(f"{SENSORS}: first_sight is not finite")
    return Sensors(
        int(msg.tick),
        float(msg.time),
        readings,
        msg.initial,
        msg.available,
        msg.finish,
        expected,
        first_sight,
        int(msg.frames),
    )


@dataclass
class Step:
    """A vehicle's answer for one tick (see VehicleStep.msg)."""

    tick: int
    command: tuple[float, ...] | None
    gamma: float = 0.0
    gamma_dot: float = 0.0
    gamma_time: float = 0.0
    e_gamma: float = 0.0
    v_coord: float = 0.0
    v_coord_dot: float = 0.0
    command_summary: tuple[float, float] = (0.0, 0.0)
    estimate: tuple[float, ...] = ()
    broadcasts: tuple[float, ...] = ()
    dropped_messages: int = 0
    radio_published: tuple[int, int, int] = (0, 0, 0)
    #: the path updates delivered this tick that were new to the vehicle: (sender, bytes)
    path_updates: tuple[tuple[str, bytes], ...] = ()


_STEP_FLOATS = ("gamma", "gamma_dot", "gamma_time", "e_gamma", "v_coord", "v_coord_dot")


def encode_step(s: Step) -> bytes:
    store = typestore()
    fields: dict[str, Any] = {
        "header": header(store, s.gamma_time),
        "tick": int(s.tick),
        "command": np.asarray(s.command if s.command is not None else (), dtype=np.float64),
        "command_summary": np.asarray(s.command_summary, dtype=np.float64),
        "estimate": np.asarray(s.estimate, dtype=np.float64),
        "broadcasts": np.asarray(s.broadcasts, dtype=np.float64),
        "dropped_messages": int(s.dropped_messages),
        "radio_published": np.asarray(s.radio_published, dtype=np.uint32),
        "path_updates": np.frombuffer(b"".join(d for _, d in s.path_updates), dtype=np.uint8),
        "path_update_sizes": np.array([len(d) for _, d in s.path_updates], dtype=np.uint32),
        "path_update_senders": [src for src, _ in s.path_updates],
    }
    fields.update({name: float(getattr(s, name)) for name in _STEP_FLOATS})
    return bytes(store.serialize_cdr(store.types[STEP](**fields), STEP))


def decode_step(data: bytes, kind: str) -> Step:
    msg = _decode(STEP, data)
    command = tuple(float(c) for c in msg.command)
    sizes = {"asv": (2, 2), "quadrotor": (4, 3)}[kind]  # command, estimate
    if command and len(command) != sizes[0]:
        raise MessageError(f"{STEP}: a {kind}'s command has {sizes[0]} values")
    if len(msg.estimate) != sizes[1]:
        raise MessageError(f"{STEP}: a {kind}'s estimate has {sizes[1]} values")
    values = {name: float(getattr(msg, name)) for name in _STEP_FLOATS}
    if not all(math.isfinite(v) for v in values.values()) or not np.all(np.isfinite(command)):
        raise MessageError(f"{STEP}: numbers that are not finite")
    summary = (float(msg.command_summary[0]), float(msg.command_summary[1]))
    sizes_ = [int(n) for n in msg.path_update_sizes]
    data = bytes(msg.path_updates)
    if len(sizes_) != len(msg.path_update_senders) or sum(sizes_) != len(data):
        raise MessageError(f"{STEP}: path updates that do not add up to their sizes")
    ends = np.cumsum([0, *sizes_])
    updates = tuple(
        (src, data[a:b])
        for src, a, b in zip(msg.path_update_senders, ends[:-1], ends[1:], strict=True)
    )
    return Step(
        int(msg.tick),
        command or None,
        command_summary=summary,
        estimate=tuple(float(e) for e in msg.estimate),
        broadcasts=tuple(float(b) for b in msg.broadcasts),
        dropped_messages=int(msg.dropped_messages),
        radio_published=tuple(int(n) for n in msg.radio_published),  # type: ignore[arg-type]
        path_updates=updates,
        **values,
    )


LINK_FIELDS = ("sent", "delivered", "dropped_loss", "dropped_rate", "bytes_sent", "bytes_delivered")


@dataclass
class Report:
    vehicle: str
    links: dict[str, dict[str, int]]  # "src->dst" -> the LinkStats fields
    rejected: int = 0
    path_messages: int = 0
    path_bytes: int = 0
    path_gaps: int = 0


def encode_report(r: Report, t: float) -> bytes:
    store = typestore()
    names = list(r.links)
    fields: dict[str, Any] = {
        "header": header(store, t),
        "vehicle": r.vehicle,
        "links": names,
        "rejected": int(r.rejected),
        "path_messages": int(r.path_messages),
        "path_bytes": int(r.path_bytes),
        "path_gaps": int(r.path_gaps),
    }
    for f in LINK_FIELDS:
        fields[f] = np.array([r.links[n][f] for n in names], dtype=np.uint64)
    return bytes(store.serialize_cdr(store.types[REPORT](**fields), REPORT))


def decode_report(data: bytes, vehicle: str, expected: Sequence[str]) -> Report:
    """A report from ``vehicle`` on exactly the links ``expected`` into it."""
    msg = _decode(REPORT, data)
    if msg.vehicle != vehicle or sorted(msg.links) != sorted(expected):
        raise MessageError(f"{REPORT}: not {vehicle}'s report on its links")
    columns = [np.asarray(getattr(msg, f), dtype=np.int64) for f in LINK_FIELDS]
    if any(len(c) != len(msg.links) for c in columns):
        raise MessageError(f"{REPORT}: one value per link expected")
    links = {
        name: {f: int(c[i]) for f, c in zip(LINK_FIELDS, columns, strict=True)}
        for i, name in enumerate(msg.links)
    }
    return Report(
        vehicle,
        links,
        int(msg.rejected),
        int(msg.path_messages),
        int(msg.path_bytes),
        int(msg.path_gaps),
    )


# -- a vehicle's onboard state for the records: read onboard, written into the world's copy --
def _estimate(agent: Any) -> np.ndarray:
    observer = getattr(agent, "observer", None)  # a vessel's eq. 19 observer
    return observer.current if observer is not None else agent.law.observer.estimate


def step_of(
    agent: Any,
    tick: int,
    command: tuple[Any, ...] | None,
    broadcasts: Sequence[float],
    published: tuple[int, int, int] = (0, 0, 0),
) -> Step:
    """What the world needs of an onboard stack after a tick."""
    law = agent.law
    flat = None
    if command is not None:
        flat = tuple(float(v) for v in np.concatenate([np.ravel(c) for c in command]))
    return Step(
        tick,
        flat,
        float(law.gamma),
        float(law.gamma_dot),
        float(agent._gamma_time),
        float(law.e_gamma),
        float(agent.v_coord),
        float(agent.v_coord_dot),
        (float(agent.command[0]), float(agent.command[1])),
        tuple(float(v) for v in _estimate(agent)),
        tuple(broadcasts),
        int(agent.dropped_messages),
        published,
    )


def apply_step(agent: Any, step: Step) -> tuple[Any, ...] | None:
    """Write a vehicle's reported state into the world's copy of it (for the records);
    returns the command in the form its inner loop takes."""
    law = agent.law
    law.gamma, law.gamma_dot, law.e_gamma = step.gamma, step.gamma_dot, step.e_gamma
    agent._gamma_time = step.gamma_time
    agent.v_coord, agent.v_coord_dot = step.v_coord, step.v_coord_dot
    agent.command = step.command_summary
    _estimate(agent)[:] = step.estimate
    agent.broadcast_times.extend(step.broadcasts)
    agent.dropped_messages = step.dropped_messages
    c = step.command
    if c is None:
        return None
    if agent.kind == "quadrotor":
        return (np.array(c[:3]), c[3])
    return c
