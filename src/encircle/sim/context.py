"""What a component gets each tick, and the world's fields every vehicle moves in."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from encircle.coordination.network import LinkConfig, Network
from encircle.world.wind import GustConfig, Gusts, wind_at_height


class NullNetwork(Network):
    """A team without a radio: nobody to send to, nothing delivered."""

    def __init__(self) -> None:
        super().__init__(np.random.default_rng(0))

    def connect(self, a: str, b: str, config: LinkConfig | None = None) -> None:
        raise ValueError("a team without coordination has no radio links")


@dataclass(frozen=True)
class TickContext:
    """One physics tick: its index, time [s] and step [s], and the team's radio."""

    k: int
    t: float
    dt: float
    network: Network


class Environment:
    """Ocean current (uniform plus an optional linear gradient) and wind, in the world frame.

    ``current_at`` is what moves a vessel; ``current_field`` is the same field over arrays of
    positions (for the spill); ``wind`` is the mean wind at 10 m [m/s] (what drives the slick);
    :meth:`air_velocity` is the wind a drone meets at its height, gusts included.
    """

    def __init__(
        self,
        current: Sequence[float],
        current_gradient: ArrayLike,
        wind: Sequence[float],
        gusts: GustConfig | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.current = (float(current[0]), float(current[1]))
        self.gradient = np.asarray(current_gradient, dtype=float).reshape(2, 2)
        self.uniform = not np.any(self.gradient)
        self.wind = (float(wind[0]), float(wind[1]))
        speed = float(np.hypot(*self.wind))
        config = gusts if gusts is not None else GustConfig(intensity=0.0, min_std_mps=0.0)
        self.gusts = Gusts(config, speed, rng if rng is not None else np.random.default_rng(0))
        self.gust = self.gusts.value

    def advance(self, dt: float) -> None:
        """The gusts move on by ``dt`` [s]."""
        self.gust = self.gusts.step(dt)

    def air_velocity(self, height_m: float) -> np.ndarray:
        """The wind at ``height_m`` [m/s], mean (log profile) plus gusts, east and north."""
        return wind_at_height(self.wind, height_m) + self.gust

    def current_at(self, xy: ArrayLike) -> tuple[float, float]:
        if self.uniform:
            return self.current
        u, v = self.current + self.gradient @ np.asarray(xy, dtype=float)
        return float(u), float(v)

    def current_field(
        self, x: np.ndarray, y: np.ndarray, t: float
    ) -> tuple[np.ndarray, np.ndarray]:
        g = self.gradient
        return (
            self.current[0] + g[0, 0] * x + g[0, 1] * y,
            self.current[1] + g[1, 0] * x + g[1, 1] * y,
        )

    def spill_current(self) -> tuple[float, float] | Callable:
        """What the spill drifts with: the uniform current, or the field when it varies."""
        return self.current if self.uniform else self.current_field
