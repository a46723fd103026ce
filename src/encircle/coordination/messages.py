"""Typed messages between vehicles, serialised to compact bytes (``struct``, never pickle).

Every message starts with a header: type (u8), sender id (u16), send time [s] (f64).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

from encircle.errors import MessageError

_HEADER = struct.Struct("<BHd")
_GAMMA = struct.Struct("<dBffff")  # gamma, path epoch, current estimate, position (east, north)
_PATH = struct.Struct("<IiHBff")  # seq, gamma_s, points, has rebase, spill drift (east, north)
_REBASE = struct.Struct("<dd")  # old gamma, scale
_CLOSED = struct.Struct("<IHff")  # epoch, points, spill drift (east, north)

GAMMA_BROADCAST = 1
PATH_UPDATE = 2
CLOSED_PATH = 3
MAX_POINTS = 4096  # a closed spline of 16 km at 4 m per point: more is not a path


@dataclass(frozen=True)
class GammaBroadcast:
    """Eq. 47-48 broadcast: the sender's virtual-target parameter ``gamma``.

    ``epoch`` counts the path switches (rebases) the sender has made, so that a gamma of the
    search path still in flight is not taken for a gamma of the planned path. ``current`` is the
    sender's estimate of the ocean current (eq. 19; NaN if it has none): the drone's planner uses
    the team's estimate to predict how the spill drifts. ``position`` is where the sender's
    navigation puts it (NaN: unknown): the separation rule of the spread formation keeps
    vessels apart by it, not only by their gammas (a vessel still converging to its path can be
    metres from a neighbour that is far along the path)."""

    sender: int
    send_time: float
    gamma: float
    epoch: int = 0
    current: tuple[float, float] = (math.nan, math.nan)  # the sender's ocean-current estimate
    position: tuple[float, float] = (math.nan, math.nan)  # the sender's own position estimate

    def encode(self) -> bytes:
        head = _HEADER.pack(GAMMA_BROADCAST, self.sender, self.send_time)
        return head + _GAMMA.pack(self.gamma, self.epoch, *self.current, *self.position)


@dataclass(frozen=True)
class PathUpdate:
    """A re-planned path (Algorithm 4, eq. 66): the control points from index ``gamma_s`` on,
    the three held ones first, so a receiver that missed an update can still join the curve.

    ``seq`` orders updates; ``rebase = (old_gamma, scale)`` comes with the first path, which
    replaces the search path: a vehicle's new gamma is ``gamma_s + (gamma - old_gamma) * scale``.
    Coordinates are ``float64``: the planner's curve and every copy of it must be the same.
    """

    sender: int
    send_time: float
    seq: int
    gamma_s: int
    control_points: np.ndarray  # (n, 2)
    rebase: tuple[float, float] | None = None
    #: the drone's estimate of the spill's drift [m/s] (NaN: none): a vessel behind the drone
    #: reaches each stretch later, when the edge has moved on
    drift: tuple[float, float] = (math.nan, math.nan)

    def encode(self) -> bytes:
        pts = np.asarray(self.control_points, dtype="<f8").reshape(-1, 2)
        head = _HEADER.pack(PATH_UPDATE, self.sender, self.send_time)
        body = _PATH.pack(self.seq, self.gamma_s, len(pts), self.rebase is not None, *self.drift)
        if self.rebase is not None:
            body += _REBASE.pack(*self.rebase)
        return head + body + pts.tobytes()


@dataclass(frozen=True)
class ClosedPathUpdate:
    """The closed boundary (issue 17): every control point of the periodic spline, each
    time it is refitted (``epoch`` orders them). It is sent whole, so a vehicle that missed
    one takes the next; the gamma of the curve is the same from one epoch to the next."""

    sender: int
    send_time: float
    epoch: int
    control_points: np.ndarray  # (n, 2)
    drift: tuple[float, float] = (math.nan, math.nan)

    def encode(self) -> bytes:
        pts = np.asarray(self.control_points, dtype="<f8").reshape(-1, 2)
        head = _HEADER.pack(CLOSED_PATH, self.sender, self.send_time)
        return head + _CLOSED.pack(self.epoch, len(pts), *self.drift) + pts.tobytes()


def decode(data: bytes) -> GammaBroadcast | PathUpdate | ClosedPathUpdate:
    if len(data) < _HEADER.size:
        raise MessageError(f"message too short: {len(data)} bytes")
    kind, sender, send_time = _HEADER.unpack_from(data)
    body = data[_HEADER.size :]
    if kind == GAMMA_BROADCAST:
        if len(body) != _GAMMA.size:
            raise MessageError("gamma broadcast: wrong length")
        gamma, epoch, ce, cn, pe, pn = _GAMMA.unpack(body)
        return GammaBroadcast(sender, send_time, gamma, epoch, (ce, cn), (pe, pn))
    if kind == PATH_UPDATE:
        if len(body) < _PATH.size:
            raise MessageError("path update: wrong length")
        seq, gamma_s, n, has_rebase, drift_e, drift_n = _PATH.unpack_from(body)
        rest = body[_PATH.size :]
        rebase = None
        if has_rebase:
            if len(rest) < _REBASE.size:
                raise MessageError("path update: wrong length")
            rebase = _REBASE.unpack_from(rest)
            rest = rest[_REBASE.size :]
        if len(rest) != 16 * n:
            raise MessageError("path update: wrong number of control points")
        pts = np.frombuffer(rest, dtype="<f8").reshape(n, 2).astype(float)
        if not np.all(np.isfinite(pts)):
            raise MessageError("path update: control points are not finite")
        return PathUpdate(sender, send_time, seq, gamma_s, pts, rebase, (drift_e, drift_n))
    if kind == CLOSED_PATH:
        if len(body) < _CLOSED.size:
            raise MessageError("closed path: wrong length")
        epoch, n, drift_e, drift_n = _CLOSED.unpack_from(body)
        rest = body[_CLOSED.size :]
        if not 4 <= n <= MAX_POINTS or len(rest) != 16 * n:
            raise MessageError("closed path: wrong number of control points")
        pts = np.frombuffer(rest, dtype="<f8").reshape(n, 2).astype(float)
        if not np.all(np.isfinite(pts)):
            raise MessageError("closed path: control points are not finite")
        return ClosedPathUpdate(sender, send_time, epoch, pts, (drift_e, drift_n))
    raise MessageError(f"unknown message type {kind}")
