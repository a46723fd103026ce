"""Typed messages between vehicles, serialised to compact bytes (``struct``, never pickle).

Every message starts with a header: type (u8), sender id (u16), send time [s] (f64).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

_HEADER = struct.Struct("<BHd")
_GAMMA = struct.Struct("<d")
_PATH = struct.Struct("<iH")

GAMMA_BROADCAST = 1
PATH_UPDATE = 2


class MessageError(ValueError):
    pass


@dataclass(frozen=True)
class GammaBroadcast:
    """Eq. 47-48 broadcast: the sender's virtual-target parameter ``gamma``."""

    sender: int
    send_time: float
    gamma: float

    def encode(self) -> bytes:
        return _HEADER.pack(GAMMA_BROADCAST, self.sender, self.send_time) + _GAMMA.pack(self.gamma)


@dataclass(frozen=True)
class PathUpdate:
    """A re-planned path: replace the curve from ``gamma_s`` with these appended control points
    (Algorithm 4, eq. 66). ``float32`` coordinates: millimetre precision over 10 km."""

    sender: int
    send_time: float
    gamma_s: int
    control_points: np.ndarray  # (n, 2)

    def encode(self) -> bytes:
        pts = np.asarray(self.control_points, dtype="<f4").reshape(-1, 2)
        head = _HEADER.pack(PATH_UPDATE, self.sender, self.send_time)
        return head + _PATH.pack(self.gamma_s, len(pts)) + pts.tobytes()


def decode(data: bytes) -> GammaBroadcast | PathUpdate:
    if len(data) < _HEADER.size:
        raise MessageError(f"message too short: {len(data)} bytes")
    kind, sender, send_time = _HEADER.unpack_from(data)
    body = data[_HEADER.size :]
    if kind == GAMMA_BROADCAST:
        if len(body) != _GAMMA.size:
            raise MessageError("gamma broadcast: wrong length")
        return GammaBroadcast(sender, send_time, _GAMMA.unpack(body)[0])
    if kind == PATH_UPDATE:
        if len(body) < _PATH.size:
            raise MessageError("path update: wrong length")
        gamma_s, n = _PATH.unpack_from(body)
        pts = np.frombuffer(body[_PATH.size :], dtype="<f4")
        if pts.size != 2 * n:
            raise MessageError("path update: wrong number of control points")
        return PathUpdate(sender, send_time, gamma_s, pts.reshape(n, 2).astype(float))
    raise MessageError(f"unknown message type {kind}")
