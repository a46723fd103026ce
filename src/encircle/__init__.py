"""encircle: a quadrotor and a team of ASVs find the boundary of a chemical spill and encircle it.

Implements the system of "Chemical Spill Encircling Using a Quadrotor and Autonomous Surface
Vehicles: A Distributed Cooperative Approach" (vehicle models, Lyapunov path following,
event-triggered cooperative path following and online B-spline path planning).

World frame: ENU (x east, y north, z up), metres, radians, REP-103. Body frames: x forward,
y left, z up. See :mod:`encircle.geometry.frames` for the one place that converts.
"""

__version__ = "0.1.0"
