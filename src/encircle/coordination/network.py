"""An in-process message bus between vehicle agents (the radio of the simulation).

Per directed link: latency and jitter, independent loss, bursty loss (Gilbert-Elliott: a good and
a bad state with their own loss probabilities), a maximum message rate, and counters of messages
and bytes sent, delivered and dropped. Delivery is in arrival order; all randomness comes from the
generator passed in, so a seeded run is reproducible. A vehicle learns about another only through
the bytes this bus delivers.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class LinkConfig:
    latency_s: float = 0.05
    jitter_s: float = 0.0  # uniform extra delay in [0, jitter_s]
    loss: float = 0.0  # independent loss probability
    burst_enter: float = 0.0  # Gilbert-Elliott: P(good -> bad) per message
    burst_exit: float = 0.3  # P(bad -> good) per message
    burst_loss: float = 1.0  # loss probability in the bad state
    max_rate_hz: float | None = None  # messages per second; faster ones are dropped

    def __post_init__(self) -> None:
        for name in ("latency_s", "jitter_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"link.{name}: must be >= 0, got {getattr(self, name)}")
        for name in ("loss", "burst_enter", "burst_exit", "burst_loss"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"link.{name}: must be in [0, 1], got {getattr(self, name)}")
        if self.max_rate_hz is not None and not self.max_rate_hz > 0:
            raise ValueError(f"link.max_rate_hz: must be > 0, got {self.max_rate_hz}")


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
    stats: LinkStats = field(default_factory=LinkStats)
    bad: bool = False
    last_sent: float = -np.inf
    up: bool = True  # False while partitioned


class Network:
    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.links: dict[tuple[str, str], _LinkState] = {}
        self._queue: list[tuple[float, int, str, str, bytes]] = []
        self._seq = 0

    def connect(self, a: str, b: str, config: LinkConfig | None = None) -> None:
        """A bidirectional link: two directed links with the same configuration."""
        for src, dst in ((a, b), (b, a)):
            self.links[(src, dst)] = _LinkState(config or LinkConfig())

    def set_link_up(self, a: str, b: str, up: bool) -> None:
        for key in ((a, b), (b, a)):
            if key in self.links:
                self.links[key].up = up

    def neighbours(self, name: str) -> list[str]:
        return [dst for (src, dst) in self.links if src == name]

    def send(self, src: str, dst: str, data: bytes, t: float) -> bool:
        """Queue ``data`` on the link ``src -> dst`` at time ``t``; False if it was dropped."""
        link = self.links.get((src, dst))
        if link is None:
            raise KeyError(f"no link {src} -> {dst}")
        cfg, st = link.config, link.stats
        st.sent += 1
        st.bytes_sent += len(data)
        if cfg.max_rate_hz is not None and t - link.last_sent < 1.0 / cfg.max_rate_hz - 1e-9:
            st.dropped_rate += 1
            return False
        link.last_sent = t
        # Gilbert-Elliott state change, then the loss draw of the current state
        if link.bad:
            link.bad = self.rng.random() >= cfg.burst_exit
        else:
            link.bad = cfg.burst_enter > 0 and self.rng.random() < cfg.burst_enter
        p_loss = cfg.burst_loss if link.bad else cfg.loss
        if not link.up or (p_loss > 0 and self.rng.random() < p_loss):
            st.dropped_loss += 1
            return False
        delay = cfg.latency_s + (self.rng.uniform(0.0, cfg.jitter_s) if cfg.jitter_s else 0.0)
        heapq.heappush(self._queue, (t + delay, self._seq, src, dst, data))
        self._seq += 1
        return True

    def broadcast(self, src: str, data: bytes, t: float) -> int:
        """Send to every out-neighbour; returns how many copies were queued."""
        return sum(self.send(src, dst, data, t) for dst in self.neighbours(src))

    def deliver(self, t: float) -> list[tuple[str, str, bytes]]:
        """Messages that have arrived by time ``t``: ``(src, dst, data)`` in arrival order."""
        out = []
        while self._queue and self._queue[0][0] <= t + 1e-12:
            _, _, src, dst, data = heapq.heappop(self._queue)
            st = self.links[(src, dst)].stats
            st.delivered += 1
            st.bytes_delivered += len(data)
            out.append((src, dst, data))
        return out

    def stats(self) -> dict[str, LinkStats]:
        return {f"{a}->{b}": link.stats for (a, b), link in self.links.items()}
