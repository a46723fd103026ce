"""The drone's onboard part of the encircling mission: frame in, new path out and shared.

At the planner's rate the drone gets a camera frame. It detects the boundary, re-plans with
the pose its navigation gives (never the truth), and, when the planner accepts the new path,
follows it and publishes it to the team. The first accepted plan replaces the search path:
every vehicle's gamma is rebased onto the spline
(``new = gamma_s + (gamma - gamma_drone) |C'_search| / |C'_spline|``), so the formation
carries over. Control points every vehicle has passed (by the drone's estimates of the team's
gammas) are dropped.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from encircle.contracts import Detector
from encircle.coordination.messages import PathUpdate
from encircle.coordination.network import Network
from encircle.coordination.path_sharing import KEEP_BEHIND_SEGMENTS, PathSharing
from encircle.perception.camera import CameraPose
from encircle.perception.detection import Detection
from encircle.planning.planner import BoundaryPlanner, PlanResult

if TYPE_CHECKING:
    from encircle.sim.agents import QuadrotorAgent


@dataclass
class PlanOutcome:
    """One frame's processing: the detection, the planner's answer and what it cost."""

    detection: Detection
    result: PlanResult
    first: bool  # this was the first accepted plan (the switch from the search path)
    detection_ms: float
    planner_ms: float


class BoundaryFollower:
    """Detector + planner + path publishing on the drone (its agent gives navigation)."""

    def __init__(
        self,
        drone: QuadrotorAgent,
        detector: Detector,
        planner: BoundaryPlanner,
        sharing: PathSharing,
    ) -> None:
        self.drone = drone
        self.detector = detector
        self.planner = planner
        self.sharing = sharing
        self.seq = 0

    def on_frame(self, image: np.ndarray, t: float, network: Network) -> PlanOutcome:
        """A camera image: detect the boundary in it, then :meth:`on_detection`."""
        t1 = time.perf_counter()
        detection = self.detector.detect(image)
        return self.on_detection(detection, t, network, 1e3 * (time.perf_counter() - t1))

    def on_detection(
        self, detection: Detection, t: float, network: Network, detection_ms: float = 0.0
    ) -> PlanOutcome:
        """A detection (from the image, or computed from geometry): re-plan, follow, share."""
        drone = self.drone
        t2 = time.perf_counter()
        position, attitude = drone.estimated_pose()
        pose = CameraPose((position[0], position[1], position[2]), *attitude)
        gamma_d = drone.gamma_at(t)
        first = self.planner.spline is None
        drift = drone.current_estimate()
        result = self.planner.update(
            detection, pose, drone.reference, gamma_d, t=t, drift_mps=drift
        )
        t3 = time.perf_counter()
        outcome = PlanOutcome(detection, result, first, detection_ms, 1e3 * (t3 - t2))
        if result.updated:
            self._follow_and_share(result, gamma_d, first, t, network)
        return outcome

    def _follow_and_share(
        self, result: PlanResult, gamma_d: float, first: bool, t: float, network: Network
    ) -> None:
        drone, spline = self.drone, self.planner.spline
        assert spline is not None and result.path is not None and result.gamma_s is not None
        if first:
            tangent = result.path.first_derivative(float(result.gamma_s))
            scale = drone.tangent_norm(gamma_d) / max(float(np.hypot(*tangent)), 1e-9)
            drone.set_reference(result.path, (gamma_d, float(result.gamma_s), scale))
            rebase: tuple[float, float] | None = (gamma_d, scale)
            points = spline.control_points.copy()
        else:
            drone.set_reference(result.path)
            rebase = None
            points = spline.control_points[result.gamma_s - spline.gamma_offset :].copy()
        self.seq += 1
        msg = PathUpdate(drone.agent_id, t, self.seq, int(result.gamma_s), points, rebase)
        self.sharing.publish(msg, network, t)
        self._drop_passed(t)

    def _drop_passed(self, t: float) -> None:
        """Drop the control points behind the slowest vehicle the drone knows of."""
        slowest = self.drone.gamma_at(t)
        coordinator = self.drone.coordinator
        if coordinator is not None:
            for name in coordinator.others:
                slowest = min(slowest, coordinator.estimate(name))
        assert self.planner.spline is not None
        self.planner.spline.drop_passed(slowest, KEEP_BEHIND_SEGMENTS)

    @property
    def detected(self) -> bool:
        return self.planner.spline is not None

    def path_samples(self, per_point: int) -> np.ndarray | None:
        """The planned path sampled ``per_point`` times per control point (for logs)."""
        spline = self.planner.spline
        if spline is None:
            return None
        path = spline.path()
        g = np.linspace(path.gamma_min, path.gamma_max, per_point * len(spline.control_points))
        return path.position(g)
