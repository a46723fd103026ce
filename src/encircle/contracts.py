"""The contracts of what a user plugs in: vehicle models, guidance laws, detectors, spill
models and missions (and the recorders the engine feeds).

A plug-in is any class that satisfies its contract (structural typing: no base class to
inherit). The engine and the agents use only what is written here; ``registry.py`` maps a
scenario's names (``dynamic``, ``red_hsv_canny``, ``"my_pkg.detect:ThermalDetector"``) to
factories. ``tests/test_contracts.py`` runs every registered implementation through the same
checks.

Units: SI, world frame ENU (``geometry/frames.py``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from encircle.geometry.formation import SpeedProfile
    from encircle.geometry.paths import Path
    from encircle.perception.detection import Detection
    from encircle.records import RecordEvent
    from encircle.sim.context import TickContext
    from encircle.vehicles.asv import ASVState
    from encircle.vehicles.quadrotor import QuadrotorState


@runtime_checkable
class VesselModel(Protocol):
    """A surface vessel: takes surge-speed and yaw-rate references (what eq. 21 outputs).

    Built as ``factory(state=ASVState, limits=ASVLimits, physics_dt=float, **params)``; only
    the keywords its signature names are passed.
    """

    state: ASVState

    def set_reference(self, surge_mps: float, yaw_rate_rps: float) -> None:
        """The references the inner loops track from now on (clipped to the limits)."""

    def inner_loop(self, dt: float) -> None:
        """One step of the inner loops at their own rate [s] (may do nothing)."""

    def step(self, dt: float, current: tuple[float, float]) -> None:
        """Advance the state by ``dt`` [s] in the ocean current ``(east, north)`` [m/s]."""


@runtime_checkable
class AircraftModel(Protocol):
    """A multirotor: takes a desired acceleration and yaw (what eq. 37 outputs).

    Built as ``factory(state=QuadrotorState, params=QuadrotorParams, **params)``.
    """

    state: QuadrotorState
    disturbance: np.ndarray  # [m/s^2], the d of eq. 10 (wind); the world sets it

    def set_reference(self, accel_mps2: np.ndarray, yaw_rad: float) -> None:
        """The acceleration [m/s^2] (ENU) and yaw [rad] the inner loop tracks from now on."""

    def acceleration(self) -> np.ndarray:
        """The true acceleration now [m/s^2] (what an IMU measures, without gravity removed)."""

    def step(self, dt: float) -> None:
        """Advance the state by ``dt`` [s]."""


class GuidanceLaw(Protocol):
    """A path-following law with its virtual target ``gamma`` (eqs. 12, 22, 38)."""

    gamma: float
    gamma_dot: float
    e_gamma: float

    def set_path(self, path: Path, speed_profile: SpeedProfile | None = None) -> None:
        """Follow a new path with the same gamma scale."""


@runtime_checkable
class VesselGuidance(GuidanceLaw, Protocol):
    """Built as ``factory(path=, speed_profile=, gains=, gamma0=, **params)``."""

    def step(
        self,
        position: Any,
        psi: float,
        body_velocity: Any,
        current_estimate: Any,
        dt: float,
        v_coord: float = 0.0,
        v_coord_dot: float = 0.0,
    ) -> Any:
        """``u_d`` with ``surge_mps`` and ``yaw_rate_rps``; advances gamma by ``dt``."""


@runtime_checkable
class AircraftGuidance(GuidanceLaw, Protocol):
    """Built as ``factory(path=, speed_profile=, gains=, observer_gains=, gamma0=, **params)``."""

    disturbance_estimate: np.ndarray

    def step(
        self,
        position: Any,
        velocity: Any,
        dt: float,
        v_coord: float = 0.0,
        v_coord_dot: float = 0.0,
    ) -> Any:
        """``accel_mps2`` and ``yaw_rad``; advances gamma and the observer by ``dt``."""


@runtime_checkable
class Detector(Protocol):
    """Camera image (H, W, 3) BGR uint8 -> boundary pixels and the detected region.

    Built as ``factory(**params)``. Must never raise on a valid image and never return NaN.
    """

    def detect(self, image: np.ndarray) -> Detection: ...


@runtime_checkable
class SpillModel(Protocol):
    """The spill as the world knows it: a concentration field that drifts and spreads.

    Built as ``factory(outline=(N, 2) array, config=SpillSpec, current=..., wind=..., **params)``.
    The true boundary serves rendering, metrics and the stopping rule only: no vehicle reads it.
    """

    t: float

    def step(self, dt: float) -> None: ...

    def boundary(self) -> list[np.ndarray]:
        """The edge: closed rings at the detection threshold, largest first, world metres
        (what the camera renders and the metrics measure against)."""

    def concentration(self, points: Any) -> np.ndarray: ...


@runtime_checkable
class Mission(Protocol):
    """What the team is asked to do, and when it is done.

    Built as ``factory(scenario=, environment=, seed=)``, before the agents (they start on its
    reference), then attached to them. The default mission (``follow``) has a fixed reference
    and never ends early. ``camera_sensor`` is the simulated camera (a hook for faults), or None.
    """

    camera_sensor: Any

    def reference(self) -> Path:
        """The common reference curve the team starts on."""

    def attach(self, agents: list) -> None:
        """Give the agents the onboard parts the mission needs (message handlers, planners)."""

    def on_tick(self, ctx: TickContext) -> None:
        """The world's part of a tick (e.g. the spill evolves, a camera frame is taken)."""

    def on_record(self, t: float) -> Any:
        """A record tick: what the mission shows of the world (for logs), or None."""

    def done(self) -> bool:
        """True when the mission has reached its goal (the run stops)."""

    def events(self) -> dict[str, float]:
        """The mission's events so far and their times [s] (e.g. ``first_sight``), for faults
        timed from them."""

    def result(self) -> Any:
        """What the mission adds to the run's record (e.g. EncirclingRecord), or None."""


@runtime_checkable
class Recorder(Protocol):
    """Receives every record the engine emits (metrics series, MCAP log, live view)."""

    def on_record(self, event: RecordEvent) -> None: ...

    def close(self) -> None: ...
