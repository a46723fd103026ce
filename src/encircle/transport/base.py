"""What a transport offers the team: topics that carry serialised messages, nothing more.

A transport moves bytes between named topics (``rt/<vehicle>/gamma``); it does not know the
project's messages (``ros_types`` serialises them) nor the simulated link model (``radio``
applies it at the receiver). Two implementations: :class:`LoopbackTransport`, in memory (for
tests and for a team in one process), and ``cyclone.CycloneTransport`` (DDS). A Zenoh session
or a UDP radio modem would be a third: the same four methods.
"""

from __future__ import annotations

from collections import deque
from typing import Protocol


class Subscription(Protocol):
    def take(self) -> list[bytes]:
        """Every payload received since the last take, in arrival order."""
        ...


class Transport(Protocol):
    def publish(self, topic: str, ros_type: str, payload: bytes, durable: bool = False) -> None:
        """Send ``payload`` (a serialised ``ros_type``) on ``topic``; ``durable``: a late
        subscriber still gets the last samples (TRANSIENT_LOCAL)."""
        ...

    def subscribe(self, topic: str, ros_type: str, durable: bool = False) -> Subscription: ...

    def advertise(self, topic: str, ros_type: str, durable: bool = False) -> None:
        """Open ``topic`` for publishing before the first sample (so that discovery is done
        by the time it matters)."""
        ...

    def matched(self, topic: str) -> tuple[int, int]:
        """(readers matched to our writer, writers matched to our reader) on ``topic``."""
        ...

    def wait(self, timeout_s: float) -> bool:
        """Block until a subscription has something to take, or ``timeout_s`` passes."""
        ...

    def flush(self) -> None:
        """Return once what was published has reached every matched subscriber (lock-step)."""
        ...

    def close(self) -> None: ...


class _Queue:
    def __init__(self, depth: int) -> None:
        self.items: deque[bytes] = deque(maxlen=depth)

    def take(self) -> list[bytes]:
        out = list(self.items)
        self.items.clear()
        return out


class LoopbackTransport:
    """Topics in memory: a publish reaches every subscription of its topic at once (each keeps
    the last ``depth`` payloads, as a KEEP_LAST reader does; a durable topic also keeps them for
    subscriptions made later)."""

    def __init__(self, depth: int = 10) -> None:
        self.depth = depth
        self._subs: dict[str, list[_Queue]] = {}
        self._kept: dict[str, deque[bytes]] = {}
        self._types: dict[str, str] = {}

    def _check_type(self, topic: str, ros_type: str) -> None:
        known = self._types.setdefault(topic, ros_type)
        if known != ros_type:
            raise ValueError(f"topic {topic} carries {known}, not {ros_type}")

    def publish(self, topic: str, ros_type: str, payload: bytes, durable: bool = False) -> None:
        self._check_type(topic, ros_type)
        if durable:
            self._kept.setdefault(topic, deque(maxlen=self.depth)).append(payload)
        for queue in self._subs.get(topic, []):
            queue.items.append(payload)

    def subscribe(self, topic: str, ros_type: str, durable: bool = False) -> Subscription:
        self._check_type(topic, ros_type)
        queue = _Queue(self.depth)
        if durable:
            queue.items.extend(self._kept.get(topic, ()))
        self._subs.setdefault(topic, []).append(queue)
        return queue

    def advertise(self, topic: str, ros_type: str, durable: bool = False) -> None:
        self._check_type(topic, ros_type)

    def matched(self, topic: str) -> tuple[int, int]:
        subs = len(self._subs.get(topic, []))
        return subs, int(topic in self._types)

    def wait(self, timeout_s: float) -> bool:
        return any(q.items for queues in self._subs.values() for q in queues)

    def flush(self) -> None:
        return None

    def close(self) -> None:
        self._subs.clear()
