"""The schedule of a run: every rate is a whole number of physics ticks."""

from __future__ import annotations


def period(physics_hz: float, rate_hz: float) -> int:
    """Physics ticks between two runs of something at ``rate_hz`` (at least 1)."""
    return max(1, round(physics_hz / rate_hz))
