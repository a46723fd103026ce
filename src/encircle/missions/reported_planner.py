"""The drone's planner as the other processes of a distributed run know it (issue 18).

In one process every part of the encircling mission reads the drone's ``BoundaryFollower``.
Split into processes, the world keeps its records from the drone's plan reports, and a
vessel's process needs the drone's first sight (faults are timed from it): this class stands
where the follower stands, with the state the drone last reported.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from encircle.missions.boundary_follower import spline_samples
from encircle.planning.growing import GrowingSpline


class _Spline:
    """The planner's spline as last reported (what the records read of ``planner.spline``)."""

    def __init__(self) -> None:
        self.spline: GrowingSpline | None = None


class ReportedPlanner:
    """Stands for the drone's ``BoundaryFollower`` in a process that does not run it (the
    world, for its records; a vessel's process, for faults timed from first sight): the state
    the drone last reported."""

    def __init__(self) -> None:
        self.planner = _Spline()
        self.first_sight_t: float | None = None
        self.lost_since: float | None = None
        self.lost_episodes: list[tuple[float, float]] = []
        self.continuations = 0

    def take(self, plan: Any) -> None:
        """A plan report (``distributed.camera.Plan``)."""
        self.planner.spline = plan.spline
        self.first_sight_t = plan.first_sight
        self.lost_since = plan.lost_since
        self.lost_episodes = list(plan.lost_episodes)
        self.continuations = plan.continuations

    def finish(self, t: float) -> None:
        """As ``BoundaryFollower.finish``: an open lost-boundary episode ends with the run."""
        if self.lost_since is not None:
            self.lost_episodes.append((self.lost_since, t))
            self.lost_since = None

    def path_samples(self, per_point: int) -> np.ndarray | None:
        return spline_samples(self.planner.spline, per_point)
