"""The team's radio over a real transport, with the simulated links applied at each receiver.

:class:`TransportNetwork` is a :class:`~encircle.coordination.network.Network` whose messages
travel over a :class:`~encircle.transport.base.Transport` (Cyclone DDS, or in memory) as ROS 2
messages: a vehicle publishes on its own topics (``rt/<vehicle>/gamma``, ``.../path_update``,
``.../closed_path``), each copy naming the agents it is addressed to, and every vehicle of this
process subscribes to its radio neighbours' topics. What a receiver takes is checked
(``ros_types.from_cdr``: size, type, values; a gamma's sender must be the topic's vehicle)
and only then handed to the simulated link from its sender (latency, jitter, loss, bursts, rate,
partitions: the faults still act), so that a lost message is lost at the receiver, as on a
radio. The links draw from per-link generators and order arrivals by a key every receiver can
rebuild, so a team in one process over DDS and the same team in memory give the same run.

``local``: the vehicles of this process (an agent process has one); messages to the others are
published, not received here. Whatever fails the checks is dropped and counted in ``rejected``
(by topic), never raised.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable

import numpy as np

from encircle.coordination.messages import ClosedPathUpdate, GammaBroadcast, PathUpdate, decode
from encircle.coordination.network import LinkConfig, Network
from encircle.errors import MessageError
from encircle.transport.base import Subscription, Transport
from encircle.transport.ros_types import ROS_TYPES, from_cdr, to_cdr, topic_name

log = logging.getLogger(__name__)

_DURABLE = (PathUpdate, ClosedPathUpdate)  # the shared path: TRANSIENT_LOCAL
#: how long closing waits for messages still in flight [s] (local delivery takes milliseconds)
FLUSH_S = 1.0


class TransportNetwork(Network):
    def __init__(
        self,
        rng: np.random.Generator,
        transport: Transport,
        ids: dict[str, int],
        local: Iterable[str] | None = None,
    ) -> None:
        super().__init__(rng)
        self.transport = transport
        self.ids = dict(ids)
        self.local = set(ids) if local is None else set(local)
        #: topic -> (its vehicle, the ROS type, the subscription)
        self._subs: dict[str, tuple[str, str, Subscription]] = {}
        self.rejected: dict[str, int] = {}  # topic -> payloads that failed the checks
        self.taken = 0  # payloads taken from the transport
        self.taken_on: dict[str, int] = {}  # topic -> payloads taken from it
        self.published: dict[str, int] = {}  # topic -> samples this process published on it

    def connect(self, a: str, b: str, config: LinkConfig | None = None) -> None:
        super().connect(a, b, config)
        for src, dst in ((a, b), (b, a)):
            if dst in self.local:
                self._listen(src)

    def _listen(self, src: str) -> None:
        for cls, (ros_type, suffix) in ROS_TYPES.items():
            topic = topic_name(src, suffix)
            if topic not in self._subs:
                durable = issubclass(cls, _DURABLE)
                sub = self.transport.subscribe(topic, ros_type, durable)
                self._subs[topic] = (src, ros_type, sub)

    def send(self, src: str, dst: str, data: bytes, t: float) -> bool:
        return self.multicast(src, [dst], data, t) > 0

    def multicast(self, src: str, dsts: list[str], data: bytes, t: float) -> int:
        """Publish one copy of the message for ``dsts`` on the sender's topic."""
        for dst in dsts:
            if (src, dst) not in self.links:
                raise KeyError(f"no link {src} -> {dst}")
        message = decode(data)
        ros_type, payload = to_cdr(message, [self.ids[d] for d in dsts], t)
        _, suffix = ROS_TYPES[type(message)]
        topic = topic_name(src, suffix)
        self.transport.publish(topic, ros_type, payload, isinstance(message, _DURABLE))
        self.published[topic] = self.published.get(topic, 0) + 1
        return len(dsts)

    def _reject(self, topic: str, why: str) -> None:
        self.rejected[topic] = self.rejected.get(topic, 0) + 1
        log.debug("%s: payload dropped (%s)", topic, why)

    def pump(self) -> None:
        """Take what the transport received and put each valid copy for a vehicle of this
        process on its simulated link."""
        names = {i: n for n, i in self.ids.items()}
        for topic, (src, ros_type, sub) in self._subs.items():
            for payload in sub.take():
                self.taken += 1
                self.taken_on[topic] = self.taken_on.get(topic, 0) + 1
                try:
                    message, recipients, sent = from_cdr(ros_type, payload)
                except MessageError as exc:
                    self._reject(topic, str(exc))
                    continue
                # a gamma is its sender's own; a path update names its planner, whoever
                # relays it
                if isinstance(message, GammaBroadcast) and names.get(message.sender) != src:
                    self._reject(topic, f"sender {message.sender} is not {src}")
                    continue
                data = message.encode()
                for r in recipients:
                    dst = names.get(r)
                    if dst in self.local and (src, dst) in self.links:
                        super().send(src, dst, data, sent)

    def topics_of(self, vehicle: str) -> list[str]:
        """A vehicle's radio topics, in the order of ``ROS_TYPES``."""
        return [topic_name(vehicle, suffix) for _, suffix in ROS_TYPES.values()]

    def deliver(self, t: float) -> list[tuple[str, str, bytes]]:
        self.pump()
        return super().deliver(t)

    def close(self) -> None:
        """Take what is still in flight, then close the transport. A link counts a message
        as sent when this process takes it (the links act at the receiver), so a broadcast of
        the run's last ticks not yet taken went uncounted: encircle-team under constrain sent
        one message a sender fewer than the same run in memory (3638 against 3644), with
        every delivery and trajectory equal. The wait ends once every topic this process
        both publishes and listens to has been taken as often as it was published, or after
        ``FLUSH_S``."""
        deadline = time.monotonic() + FLUSH_S
        while True:
            self.pump()
            behind = any(
                topic in self._subs and self.taken_on.get(topic, 0) < n
                for topic, n in self.published.items()
            )
            if not behind or time.monotonic() >= deadline:
                break
            time.sleep(0.002)
        self.transport.close()
