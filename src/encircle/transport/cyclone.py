"""Cyclone DDS as the team's transport, visible to ROS 2 (``rmw_cyclonedds_cpp``).

Topics are named as ROS 2 names them (``rt/<vehicle>/gamma``), their types as rmw_cyclonedds
names them (``encircle_msgs::msg::dds_::GammaBroadcast_``), built here from the ``.msg``
definitions that ``rosbags`` parsed (``ros_types``), so the ``.msg`` files stay the only
definition. QoS is ROS 2's default (RELIABLE, VOLATILE, KEEP_LAST 10) and TRANSIENT_LOCAL for a
durable topic (the shared path: a vehicle that joins late gets the last updates).

Payloads pass as the bytes ``rosbags`` wrote: written with the C layer's raw write, taken with
its raw take (``cyclonedds._clayer``: the Python binding's own write and take go through its
IDL classes, which would make them a second definition of each message). Cyclone validates
every sample against the type on the way in (``dds_stream_normalize``): a payload that is not
valid CDR of the topic's type is refused at write and dropped at a reader before it reaches
the project's checks, which then bound sizes and values (``ros_types.from_cdr``).

Configuration: ``CYCLONEDDS_URI`` if set, else ``cyclonedds-localhost.xml`` next to this module
(loopback only, no multicast, unicast peers on 127.0.0.1).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from encircle.transport import require_dds
from encircle.transport.ros_types import dds_type_name, typestore

LOCALHOST_CONFIG = Path(__file__).parent / "cyclonedds-localhost.xml"
DEPTH = 10  # ROS 2's default KEEP_LAST depth


def _idl_base(name: str) -> Any:
    from cyclonedds.idl import types as t

    table: dict[str, Any] = {
        "bool": bool,
        "byte": t.uint8,
        "char": t.uint8,
        "int8": t.int8,
        "uint8": t.uint8,
        "int16": t.int16,
        "uint16": t.uint16,
        "int32": t.int32,
        "uint32": t.uint32,
        "int64": t.int64,
        "uint64": t.uint64,
        "float32": t.float32,
        "float64": t.float64,
        "string": str,
    }
    if name not in table:
        raise ValueError(f"no DDS type for the ROS base type {name!r}")
    return table[name]


_STRUCTS: dict[str, Any] = {}


def idl_struct(ros_type: str) -> Any:
    """The Cyclone IDL class of a ROS 2 message type, built from its parsed definition."""
    if ros_type in _STRUCTS:
        return _STRUCTS[ros_type]
    from cyclonedds.idl import make_idl_struct
    from cyclonedds.idl import types as t
    from rosbags.interfaces import Nodetype

    def field_type(desc: Any) -> Any:
        node, rest = desc
        if node == Nodetype.BASE:
            return _idl_base(rest[0])
        if node == Nodetype.NAME:
            return idl_struct(rest)
        inner, bound = rest
        array: Any = t.array  # subscripted at run time (cyclonedds's own idiom)
        sequence: Any = t.sequence
        if node == Nodetype.ARRAY:
            return array[field_type(inner), bound]
        return sequence[field_type(inner), bound] if bound else sequence[field_type(inner)]

    fields = {name: field_type(desc) for name, desc in typestore().get_msgdef(ros_type).fields}
    cls = make_idl_struct(ros_type.rsplit("/", 1)[-1] + "_", dds_type_name(ros_type), fields)
    _STRUCTS[ros_type] = cls
    return cls


class _RawReader:
    def __init__(self, reader: Any) -> None:
        from cyclonedds.core import InstanceState, SampleState, ViewState

        self.reader = reader
        self.mask = SampleState.Any | ViewState.Any | InstanceState.Any

    def take(self) -> list[bytes]:
        from cyclonedds._clayer import ddspy_take

        out = ddspy_take(self.reader._ref, self.mask, 256)
        if isinstance(out, int):
            return []
        return [bytes(data) for data, info in out if info.valid_data]


class CycloneTransport:
    """One DDS participant for the topics of one process (a vehicle, or a team in one)."""

    def __init__(self, domain_id: int = 0, config: str | None = None) -> None:
        require_dds()
        from cyclonedds.domain import Domain, DomainParticipant

        if config is None and not os.environ.get("CYCLONEDDS_URI"):
            config = LOCALHOST_CONFIG.as_uri()
        self.domain = Domain(domain_id, config) if config is not None else None
        self.participant: Any = DomainParticipant(domain_id)
        self._topics: dict[str, Any] = {}
        self._writers: dict[str, Any] = {}
        self._readers: list[Any] = []
        self._reader_of: dict[str, Any] = {}
        self._waitset: Any = None
        self._conditions: list[Any] = []

    @staticmethod
    def qos(durable: bool) -> Any:
        from cyclonedds.core import Policy, Qos

        return Qos(
            Policy.Reliability.Reliable(max_blocking_time=100_000_000),
            Policy.Durability.TransientLocal if durable else Policy.Durability.Volatile,
            Policy.History.KeepLast(DEPTH),
        )

    def _topic(self, name: str, ros_type: str, durable: bool) -> Any:
        from cyclonedds.topic import Topic

        if name not in self._topics:
            self._topics[name] = Topic(
                self.participant, name, idl_struct(ros_type), qos=self.qos(durable)
            )
        return self._topics[name]

    def advertise(self, topic: str, ros_type: str, durable: bool = False) -> Any:
        from cyclonedds.pub import DataWriter

        writer = self._writers.get(topic)
        if writer is None:
            writer = DataWriter(
                self.participant, self._topic(topic, ros_type, durable), qos=self.qos(durable)
            )
            self._writers[topic] = writer
        return writer

    def publish(self, topic: str, ros_type: str, payload: bytes, durable: bool = False) -> None:
        from cyclonedds._clayer import ddspy_write

        writer = self.advertise(topic, ros_type, durable)
        padded = payload.ljust((len(payload) + 3) & ~3, b"\0")
        ret = ddspy_write(writer._ref, padded)
        if ret < 0:
            raise ValueError(f"{topic}: DDS refused the sample (code {ret}): not valid {ros_type}")

    def subscribe(self, topic: str, ros_type: str, durable: bool = False) -> _RawReader:
        from cyclonedds.sub import DataReader

        reader = DataReader(
            self.participant, self._topic(topic, ros_type, durable), qos=self.qos(durable)
        )
        self._readers.append(reader)
        self._reader_of[topic] = reader
        if self._waitset is None:
            from cyclonedds.core import WaitSet

            self._waitset = WaitSet(self.participant)
        from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState

        mask = SampleState.Any | ViewState.Any | InstanceState.Any
        condition = ReadCondition(reader, mask)  # true while the reader holds a sample
        self._conditions.append(condition)
        self._waitset.attach(condition)
        return _RawReader(reader)

    def wait(self, timeout_s: float) -> bool:
        if self._waitset is None:
            time.sleep(timeout_s)
            return False
        return bool(self._waitset.wait(int(timeout_s * 1e9)) > 0)

    def flush(self, timeout_s: float = 5.0) -> None:
        for writer in self._writers.values():
            writer.wait_for_acks(int(timeout_s * 1e9))

    def matched(self, topic: str) -> tuple[int, int]:
        """(readers matched to our writer, writers matched to our reader) on ``topic``, local
        and remote."""
        writer, reader = self._writers.get(topic), self._reader_of.get(topic)
        readers = 0 if writer is None else len(writer.get_matched_subscriptions())
        writers = 0 if reader is None else len(reader.get_matched_publications())
        return readers, writers

    def wait_for_readers(self, topic: str, count: int, timeout_s: float = 10.0) -> bool:
        """Wait until ``count`` readers match our writer on ``topic`` (discovery is
        asynchronous: a sample written before a remote reader is matched does not reach it)."""
        deadline = time.monotonic() + timeout_s
        while self.matched(topic)[0] < count:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def close(self) -> None:
        self._waitset = None
        self._conditions.clear()
        self._writers.clear()
        self._readers.clear()
        self._reader_of.clear()
        self._topics.clear()
        self.participant = None
