"""Sharing the planned path through the team (Algorithm 4's output over the radio).

The drone publishes every re-plan as a :class:`PathUpdate`: the control points from
``gamma_s`` on (the three held ones first), so that a vehicle that missed one update can still
join the curve at the next one that starts inside its copy. The first update carries the rebase
from the search path. Every vehicle keeps its own copy of the growing spline, follows it, and
passes each update on once (flooding by sequence number), so updates cross multi-hop graphs.

One :class:`PathSharing` per vehicle (onboard: it needs only its vehicle and its radio).
"""

from __future__ import annotations

import logging
from typing import Protocol

from encircle.coordination.messages import PathUpdate
from encircle.coordination.network import Network
from encircle.geometry.paths import Path
from encircle.planning.growing import GrowingSpline

log = logging.getLogger(__name__)

KEEP_BEHIND_SEGMENTS = 4  # spline segments kept behind the vehicle (and the slowest one)


class Follower(Protocol):
    """What path sharing needs of its vehicle."""

    name: str

    def set_reference(self, reference: Path, rebase=None) -> None: ...

    def observe_drift(self, drift: tuple[float, float]) -> None: ...

    def gamma_at(self, t: float) -> float: ...


class PathSharing:
    """One vehicle's copy of the shared path and its part in passing updates on."""

    def __init__(self, vehicle: Follower, keep_behind: int = KEEP_BEHIND_SEGMENTS) -> None:
        self.vehicle = vehicle
        self.keep_behind = keep_behind
        self.copy: GrowingSpline | None = None
        self.seen_seq = 0
        self.messages_sent = 0
        self.bytes_sent = 0
        self.gaps = 0  # updates that could not be joined (missed the first, or a gap)
        self.follow = True  # False: pass updates on without following them (a vessel on station)

    def publish(self, msg: PathUpdate, network: Network, t: float) -> None:
        """Send this vehicle's own re-plan to its neighbours."""
        self.seen_seq = msg.seq
        self._send(msg, network, t, exclude=None)

    def on_update(self, msg: PathUpdate, sender: str, network: Network, t: float) -> None:
        """An update from a neighbour: grow the copy, follow it, pass it on once."""
        if msg.seq <= self.seen_seq:
            return
        vehicle = self.vehicle
        if not self.follow:
            self.seen_seq = msg.seq
            self._send(msg, network, t, exclude=sender)
            return
        vehicle.observe_drift(msg.drift)
        if self.copy is None:
            if msg.rebase is None:
                self.gaps += 1
                log.debug("%s: path update %d before the first: cannot join", vehicle.name, msg.seq)
                return
            self.copy = GrowingSpline(msg.control_points, msg.gamma_s)
            old, scale = msg.rebase
            vehicle.set_reference(self.copy.path(), (old, float(msg.gamma_s), scale))
        else:
            copy = self.copy
            i = msg.gamma_s - copy.gamma_offset
            if not 0 <= i <= len(copy.control_points) - 3 or len(msg.control_points) < 4:
                self.gaps += 1
                log.debug("%s: path update %d starts outside our copy", vehicle.name, msg.seq)
                return
            copy.replace_from(i, msg.control_points)
            vehicle.set_reference(copy.path())
            copy.drop_passed(vehicle.gamma_at(t), self.keep_behind)
        self.seen_seq = msg.seq
        self._send(msg, network, t, exclude=sender)

    def _send(self, msg: PathUpdate, network: Network, t: float, exclude: str | None) -> None:
        neighbours = network.neighbours(self.vehicle.name)
        if not neighbours:
            return
        data = msg.encode()
        dsts = [dst for dst in neighbours if dst != exclude]
        self.messages_sent += len(dsts)
        self.bytes_sent += len(data) * len(dsts)
        if dsts:
            network.multicast(self.vehicle.name, dsts, data, t)
