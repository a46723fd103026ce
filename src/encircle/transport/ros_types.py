"""The team's messages as ROS 2 types: definitions, CDR and type hashes from ``rosbags``.

The ``.msg`` files of the ``encircle_msgs`` package next to this module are the single source
of truth: ``rosbags`` parses them (with the standard ROS 2 types they use) into a type store
that serialises plain CDR (XCDR1, little-endian, the 4-byte encapsulation header ROS 2 uses),
computes each type's RIHS01 hash, and names its DDS type (``encircle_msgs::msg::dds_::
GammaBroadcast_``), so that a ROS 2 node built with the same package reads what the team sends.

:func:`to_cdr` and :func:`from_cdr` convert between the project's messages
(:mod:`encircle.coordination.messages`) and those bytes. Every received payload is length- and
schema-checked before use: its size is bounded, it must decode as the type it claims, re-encode
to its own length, and carry finite numbers within bounds; anything else raises
:class:`~encircle.errors.MessageError` (the receiver counts it and drops it). Nothing is ever
unpickled or evaluated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from encircle.coordination.messages import MAX_POINTS, ClosedPathUpdate, GammaBroadcast, PathUpdate
from encircle.errors import MessageError

PACKAGE = "encircle_msgs"
PACKAGE_DIR = Path(__file__).parent / PACKAGE
#: the project's message -> its ROS 2 type name (``pkg/msg/Name``) and topic suffix
ROS_TYPES: dict[type, tuple[str, str]] = {
    GammaBroadcast: (f"{PACKAGE}/msg/GammaBroadcast", "gamma"),
    PathUpdate: (f"{PACKAGE}/msg/PathUpdate", "path_update"),
    ClosedPathUpdate: (f"{PACKAGE}/msg/ClosedPathUpdate", "closed_path"),
}
FRAME_ID = "map"  # REP-105's world frame: the project's ENU world frame
MAX_RECIPIENTS = 1024
#: the largest payload accepted [bytes]: a closed path of MAX_POINTS points and a full list of
#: recipients, with room for the header
MAX_PAYLOAD = 16 * MAX_POINTS + 2 * MAX_RECIPIENTS + 256

Message = GammaBroadcast | PathUpdate | ClosedPathUpdate


@cache
def typestore() -> Any:
    """The ROS 2 (Humble) standard types and this package's, parsed from the ``.msg`` files."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for path in sorted((PACKAGE_DIR / "msg").glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{PACKAGE}/msg/{path.stem}"))
    store.register(types)
    return store


def dds_type_name(ros_type: str) -> str:
    """``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_`` (the DDS type name rmw_cyclonedds uses)."""
    pkg, kind, name = ros_type.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def topic_name(vehicle: str, suffix: str) -> str:
    """The DDS topic of a ROS 2 topic ``/<vehicle>/<suffix>`` (ROS 2 prefixes ``rt/``)."""
    return f"rt/{vehicle}/{suffix}"


def type_hash(ros_type: str) -> str:
    """The type's RIHS01 hash (what ROS 2 Iron and later match types by)."""
    return str(typestore().hash_rihs01(ros_type))


def header(store: Any, t: float) -> Any:
    """A std_msgs/Header stamped ``t`` [s] in the world frame."""
    sec = math.floor(t) if math.isfinite(t) else 0
    nanosec = min(round((t - sec) * 1e9), 999_999_999) if math.isfinite(t) else 0
    time_type = store.types["builtin_interfaces/msg/Time"]
    return store.types["std_msgs/msg/Header"](
        stamp=time_type(sec=int(sec), nanosec=int(nanosec)), frame_id=FRAME_ID
    )


def _pair(values: Sequence[float]) -> np.ndarray:
    return np.asarray(values, dtype=np.float32).reshape(2)


def to_cdr(
    message: Message, recipients: Sequence[int], transmit_time: float | None = None
) -> tuple[str, bytes]:
    """A project message addressed to ``recipients`` (agent ids), transmitted at
    ``transmit_time`` [s] (a relay's; default its send time) -> (ROS type, CDR bytes). The
    header's stamp is the transmit time."""
    store = typestore()
    ros_type, _ = ROS_TYPES[type(message)]
    sent = message.send_time if transmit_time is None else float(transmit_time)
    common = {
        "header": header(store, sent),
        "sender": int(message.sender),
        "recipients": np.asarray(recipients, dtype=np.uint16),
        "send_time": float(message.send_time),
    }
    cls = store.types[ros_type]
    if isinstance(message, GammaBroadcast):
        ros = cls(
            **common,
            gamma=float(message.gamma),
            epoch=int(message.epoch),
            current=_pair(message.current),
            position=_pair(message.position),
        )
    elif isinstance(message, PathUpdate):
        rebase = message.rebase
        ros = cls(
            **common,
            seq=int(message.seq),
            gamma_s=int(message.gamma_s),
            has_rebase=rebase is not None,
            rebase_old_gamma=float(rebase[0]) if rebase is not None else 0.0,
            rebase_scale=float(rebase[1]) if rebase is not None else 0.0,
            transmit_time=sent,
            drift=_pair(message.drift),
            control_points=np.asarray(message.control_points, dtype=np.float64).reshape(-1),
        )
    else:
        ros = cls(
            **common,
            transmit_time=sent,
            epoch=int(message.epoch),
            drift=_pair(message.drift),
            control_points=np.asarray(message.control_points, dtype=np.float64).reshape(-1),
        )
    return ros_type, bytes(store.serialize_cdr(ros, ros_type))


def _points(flat: np.ndarray, what: str, least: int) -> np.ndarray:
    if flat.size % 2 or not least <= flat.size // 2 <= MAX_POINTS:
        raise MessageError(f"{what}: {flat.size} coordinates is not {least}-{MAX_POINTS} points")
    points = np.array(flat, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(points)):
        raise MessageError(f"{what}: control points are not finite")
    return points


def _pair_out(values: np.ndarray) -> tuple[float, float]:
    return float(values[0]), float(values[1])


def checked_decode(ros_type: str, data: bytes, max_bytes: int) -> Any:
    """One message of ``ros_type`` from CDR bytes, or MessageError: the size bounded, the
    payload decoded and re-encoded to its own length (DDS pads a sample to 4 bytes, no more)."""
    if not 8 <= len(data) <= max_bytes:
        raise MessageError(f"{ros_type}: payload of {len(data)} bytes (8-{max_bytes} expected)")
    store = typestore()
    try:
        msg = store.deserialize_cdr(data, ros_type)
        size = len(store.serialize_cdr(msg, ros_type))
    except Exception as exc:  # a malformed payload: whatever the decoder raised
        raise MessageError(f"{ros_type}: not a valid CDR payload ({type(exc).__name__})") from exc
    if not size <= len(data) <= size + 3:
        raise MessageError(f"{ros_type}: {len(data)} bytes for a message of {size}")
    return msg


def from_cdr(ros_type: str, data: bytes) -> tuple[Message, tuple[int, ...], float]:
    """CDR bytes of ``ros_type`` -> (project message, recipients, transmit time [s]). Raises
    MessageError for anything that is not exactly one valid message of that type."""
    kinds = {name: cls for cls, (name, _) in ROS_TYPES.items()}
    if ros_type not in kinds:
        raise MessageError(f"unknown message type {ros_type!r}")
    ros = checked_decode(ros_type, data, MAX_PAYLOAD)
    recipients = tuple(int(r) for r in ros.recipients)
    if len(recipients) > MAX_RECIPIENTS:
        raise MessageError(f"{ros_type}: {len(recipients)} recipients")
    send_time = float(ros.send_time)
    sent = float(getattr(ros, "transmit_time", send_time))
    if not (math.isfinite(send_time) and math.isfinite(sent)):
        raise MessageError(f"{ros_type}: send or transmit time is not finite")
    sender = int(ros.sender)
    message: Message
    if ros_type == ROS_TYPES[GammaBroadcast][0]:
        if not math.isfinite(ros.gamma):
            raise MessageError(f"{ros_type}: gamma is not finite")
        message = GammaBroadcast(
            sender,
            send_time,
            float(ros.gamma),
            int(ros.epoch),
            _pair_out(ros.current),
            _pair_out(ros.position),
        )
    elif ros_type == ROS_TYPES[PathUpdate][0]:
        points = _points(ros.control_points, ros_type, 1)
        rebase = None
        if ros.has_rebase:
            rebase = (float(ros.rebase_old_gamma), float(ros.rebase_scale))
            if not all(math.isfinite(r) for r in rebase):
                raise MessageError(f"{ros_type}: rebase is not finite")
        message = PathUpdate(
            sender,
            send_time,
            int(ros.seq),
            int(ros.gamma_s),
            points,
            rebase,
            _pair_out(ros.drift),
        )
    else:
        points = _points(ros.control_points, ros_type, 4)
        message = ClosedPathUpdate(sender, send_time, int(ros.epoch), points, _pair_out(ros.drift))
    return message, recipients, sent
