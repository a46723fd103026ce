"""An in-process message bus between vehicle agents (the radio of the simulation).

Per directed link: latency and jitter, independent loss, bursty loss (Gilbert-Elliott: a good and
a bad state with their own loss probabilities), a maximum message rate, and counters of messages
and bytes sent, delivered and dropped. Delivery is in arrival order. Each directed link draws
from its own generator, seeded from the one passed in and the link's two names, so a seeded run
is reproducible and a link's losses do not depend on what the other links carried, or in which
order: the same link model can run at the receiver of a real transport (``transport.radio``),
one process per vehicle. A vehicle learns about another only through the bytes this bus
delivers.
"""

from __future__ import annotations

import heapq
import logging
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydantic import Field

from encircle.schema import Settings


class LinkConfig(Settings):
    """One radio link's behaviour (both directions): the scenario's ``network`` links."""

    latency_s: float = Field(0.05, ge=0, description="transport delay [s]")
    jitter_s: float = Field(0.0, ge=0, description="extra uniform delay in [0, jitter_s] [s]")
    loss: float = Field(0.0, ge=0, le=1, description="independent loss probability")
    burst_enter: float = Field(
        0.0, ge=0, le=1, description="bursty loss (Gilbert-Elliott): P(good -> bad) per message"
    )
    burst_exit: float = Field(0.3, ge=0, le=1, description="P(bad -> good) per message")
    burst_loss: float = Field(1.0, ge=0, le=1, description="loss probability in the bad state")
    max_rate_hz: float | None = Field(
        None,
        gt=0,
        description="most messages per second; faster ones are dropped (null: none)",
    )


log = logging.getLogger(__name__)

#: ``policy(src, dst, t, config) -> (config, up)``: what a link is at time ``t`` (faults).
LinkPolicy = Callable[[str, str, float, LinkConfig], tuple[LinkConfig, bool]]


@dataclass
class LinkStats:
    sent: int = 0
    delivered: int = 0
    dropped_loss: int = 0
    dropped_rate: int = 0
    bytes_sent: int = 0
    bytes_delivered: int = 0


@dataclass
class _LinkState:
    config: LinkConfig
    rng: np.random.Generator
    stats: LinkStats = field(default_factory=LinkStats)
    bad: bool = False
    last_sent: float = -np.inf


def link_rng(base: int, src: str, dst: str) -> np.random.Generator:
    """The generator of the directed link ``src -> dst`` (names hashed by CRC-32: stable across
    processes, unlike ``hash``)."""
    return np.random.default_rng([base, zlib.crc32(src.encode()), zlib.crc32(dst.encode())])


class Network:
    def __init__(self, rng: np.random.Generator) -> None:
        #: the seed every link's generator is derived from (one draw of ``rng``)
        self.seed = int(rng.integers(2**63))
        self.links: dict[tuple[str, str], _LinkState] = {}
        self._queue: list[tuple[float, float, int, str, int, str, bytes]] = []
        self._seq = 0
        self.policy: LinkPolicy | None = None  # a hook: faults change links through it

    def set_policy(self, policy: LinkPolicy | None) -> None:
        """Decide each link's settings and whether it is up at every send (fault injection)."""
        self.policy = policy

    def connect(self, a: str, b: str, config: LinkConfig | None = None) -> None:
        """A bidirectional link: two directed links with the same configuration."""
        for src, dst in ((a, b), (b, a)):
            rng = link_rng(self.seed, src, dst)
            self.links[(src, dst)] = _LinkState(config or LinkConfig(), rng)

    def neighbours(self, name: str) -> list[str]:
        return [dst for (src, dst) in self.links if src == name]

    def link_config(self, src: str, dst: str) -> LinkConfig:
        return self.links[(src, dst)].config

    def send(self, src: str, dst: str, data: bytes, t: float) -> bool:
        """Queue ``data`` on the link ``src -> dst`` at time ``t``; False if it was dropped."""
        link = self.links.get((src, dst))
        if link is None:
            raise KeyError(f"no link {src} -> {dst}")
        cfg, st, up = link.config, link.stats, True
        if self.policy is not None:
            cfg, up = self.policy(src, dst, t, cfg)
        st.sent += 1
        st.bytes_sent += len(data)
        if cfg.max_rate_hz is not None and t - link.last_sent < 1.0 / cfg.max_rate_hz - 1e-9:
            st.dropped_rate += 1
            log.debug("t=%.2f s %s -> %s: dropped, over the link's rate", t, src, dst)
            return False
        link.last_sent = t
        rng = link.rng
        # Gilbert-Elliott state change, then the loss draw of the current state
        if link.bad:
            link.bad = rng.random() >= cfg.burst_exit
        else:
            link.bad = cfg.burst_enter > 0 and rng.random() < cfg.burst_enter
        p_loss = cfg.burst_loss if link.bad else cfg.loss
        if not up or (p_loss > 0 and rng.random() < p_loss):
            st.dropped_loss += 1
            log.debug(
                "t=%.2f s %s -> %s: lost (%s)", t, src, dst, "link down" if not up else "loss"
            )
            return False
        delay = cfg.latency_s + (rng.uniform(0.0, cfg.jitter_s) if cfg.jitter_s else 0.0)
        # arrival order; at the same arrival, by send time, then path updates before gamma
        # broadcasts (a gamma may belong to the path the update brings), then by sender: an
        # order a receiver can rebuild from what it received, whatever order it took it in
        rank = 1 if data[:1] == b"\x01" else 0  # the message type byte: 1 = gamma broadcast
        heapq.heappush(self._queue, (t + delay, t, rank, src, self._seq, dst, data))
        self._seq += 1
        return True

    def broadcast(self, src: str, data: bytes, t: float) -> int:
        """Send to every out-neighbour; returns how many copies were queued."""
        return self.multicast(src, self.neighbours(src), data, t)

    def multicast(self, src: str, dsts: list[str], data: bytes, t: float) -> int:
        """Send the same bytes to each of ``dsts`` (one radio transmission, one copy per link);
        returns how many copies were queued."""
        return sum(self.send(src, dst, data, t) for dst in dsts)

    def deliver(self, t: float) -> list[tuple[str, str, bytes]]:
        """Messages that have arrived by time ``t``: ``(src, dst, data)`` in arrival order."""
        out = []
        while self._queue and self._queue[0][0] <= t + 1e-12:
            _, _, _, src, _, dst, data = heapq.heappop(self._queue)
            st = self.links[(src, dst)].stats
            st.delivered += 1
            st.bytes_delivered += len(data)
            out.append((src, dst, data))
        return out

    def stats(self) -> dict[str, LinkStats]:
        return {f"{a}->{b}": link.stats for (a, b), link in self.links.items()}

    def close(self) -> None:
        """Release what the radio holds (nothing in memory; a transport's sockets)."""
        return None
