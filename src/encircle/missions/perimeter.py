"""A team spread round the whole perimeter (issue 17, beyond the paper).

Once the drone has gone round the spill (``planning/closed.py`` decides it onboard from its
own planned path), its boundary estimate becomes a closed spline that it keeps refitting
from new frames and shares whole (:class:`~encircle.coordination.messages.ClosedPathUpdate`).
Every vessel that receives it switches to it: its gamma is taken from the projection of its
own position estimate onto its own path (the closed curve offset ``offset_m`` outside), and
the vessels' coordination becomes the perimeter formation of
``coordination/event_triggered.py`` (even slots of ``P / N``, the one behind yields). The
drone leaves the vessels' consensus and keeps following the boundary with its planner at
its own speed (what it sees is better than any map), its frames refitting the closed spline.

Before the switch the vessels either follow the drone in the paper's formation (``deploy:
follow``: in a line behind it, ``follow_spacing_m`` apart along the path, through the same
line formation on the open path) or hold their stations on small loiter circles
(``deploy: stations``: boats spread round the reported spill while the drone maps it, so
that the spread costs no lap).

Onboard parts only: what a vehicle uses is its own estimate and what its radio brought.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import Field

from encircle.coordination.event_triggered import Perimeter
from encircle.coordination.messages import ClosedPathUpdate
from encircle.coordination.network import Network
from encircle.geometry.paths import Circle
from encircle.geometry.periodic import PeriodicBSplinePath
from encircle.planning.closed import (
    ClosedBoundary,
    ClosedBoundaryConfig,
    gamma_shift,
    periodic_offset,
)
from encircle.schema import Settings

if TYPE_CHECKING:
    from encircle.sim.agents import VehicleAgent

log = logging.getLogger(__name__)

STATION_STEP_S = 10.0  # a station moves with the current in steps this long [s]


class TeamConfig(Settings):
    """``mission.team``: the perimeter formation (off by default: the paper's formation)."""

    spread: bool = Field(
        False,
        description="close the boundary after the first lap and spread the vessels evenly "
        "round it (issue 17); false: the paper's formation throughout",
    )
    deploy: Literal["follow", "stations"] = Field(
        "follow",
        description="before the boundary is closed: follow (the paper's formation behind the "
        "drone) or stations (each vessel loiters where it starts while the drone maps alone)",
    )
    follow_spacing_m: float = Field(
        15.0,
        gt=0,
        le=500,
        description="follow: the drone and the vessels behind it on their (shared) path, this "
        "far apart along it; each vessel's mu puts its path beside the drone's [m]",
    )
    vessel_speed_mps: float | None = Field(
        None, gt=0, le=5, description="the vessels' speed on the closed path [m/s]; null: V"
    )
    offset_m: float = Field(
        3.0,
        ge=0,
        le=50,
        description="the vessels' distance outside the closed boundary [m]: with the map's and "
        "the tracking's errors (2-3 m) it must stay inside half the spray swath (7 m); at the "
        "paper's 5 m, convex corners were missed and waited for the next vessel",
    )
    min_separation_m: float = Field(
        3.0,
        ge=0,
        le=100,
        description="no two vessels closer than this [m]: the one behind slows from "
        "separation_margin_m plus twice this, to a stop at the margin plus this",
    )
    separation_margin_m: float = Field(
        2.0,
        ge=0,
        le=100,
        description="allowance for what the vessels do not know [m]: their position errors "
        "(GNSS biases of 0.5-1 m each in the realistic profile, so about 1.4 m between two) and "
        "the distance a Medusa needs to stop (0.5 m/s x its 1.5 s surge response)",
    )
    close_m: float = Field(
        12.0,
        gt=0,
        le=100,
        description="the lap closes when the drone's path is back this near a part it planned "
        "at least min_lap_m before, having turned by at least 1.5 pi since [m]",
    )
    min_lap_m: float = Field(
        60.0, gt=0, description="the lap closes only after this much boundary [m]"
    )
    loiter_radius_m: float = Field(
        8.0, gt=1, le=200, description="stations: radius of a vessel's loiter circle [m]"
    )
    stations_drift: bool = Field(
        True,
        description="stations: each loiter circle moves with the vessel's own estimate of the "
        "current (eq. 19), so that a station keeps its place by the drifting spill",
    )
    stop_at_coverage: bool = Field(
        True,
        description="with the dispersant model on, end the mission at the first full coverage "
        "(after the laps)",
    )


class PerimeterTeam:
    """The closed boundary and the switch to it, for the drone and every vehicle."""

    def __init__(
        self,
        config: TeamConfig,
        agents: list[VehicleAgent],
        drone: VehicleAgent,
        spill_side: str,
        planner_rho_m: float,
        speed_mps: float,
    ) -> None:
        self.config = config
        self.agents = agents
        self.drone = drone
        self.side = 1.0 if spill_side == "right" else -1.0  # vessels on the left: outside
        self.vessels = [a for a in agents if a.kind == "asv"]
        self.order = tuple(a.name for a in sorted(self.vessels, key=lambda a: a.agent_id))
        self.vessel_speed = config.vessel_speed_mps or speed_mps
        self.boundary = ClosedBoundary(
            ClosedBoundaryConfig(
                rho_m=planner_rho_m, close_m=config.close_m, min_lap_m=config.min_lap_m
            )
        )
        self.switched: dict[str, float] = {}  # vehicle -> time it switched to the closed path
        self.closed_at_s: float | None = None
        self.epochs_seen = {a.name: 0 for a in agents}
        self.messages_sent = 0
        #: closed-path updates a vessel refused (its offset would enter its keep-out zone)
        self.refused_updates: dict[str, int] = {}
        self._built: dict[str, tuple[Any, Any]] = {}  # vessel -> (reference, its offset)
        self.bytes_sent = 0
        self.refits = 0
        self._last_t: float | None = None
        #: the drone's estimate of the spill's drift, sent with the closed path [m/s]
        self.drift: tuple[float, float] = (math.nan, math.nan)
        self.stations: dict[str, tuple[np.ndarray, float]] = {}  # loiter centre, start angle
        self._stations_t: float | None = None
        for agent in agents:
            agent.handlers[ClosedPathUpdate] = self._handler(agent)
        if config.deploy == "follow":
            # a line behind the drone (with the vessels' equal mu, on one offset path): the
            # one behind yields, so they reach the closed path at distinct gammas
            line = Perimeter(
                (drone.name, *self.order),
                math.inf,
                config.min_separation_m,
                config.follow_spacing_m,
                config.separation_margin_m,
            )
            for agent in agents:
                if agent.coordinator is not None:
                    agent.coordinator.set_perimeter(agent.name, line)
        if config.deploy == "stations":
            for vessel in self.vessels:
                self._hold_station(vessel)
            for agent in agents:
                if agent.coordinator is not None:
                    agent.coordinator.set_neighbours({})  # nobody waits for anybody
                if agent is not drone and agent.path_sharing is not None:
                    agent.path_sharing.follow = False  # pass the growing path on, not follow it

    def _handler(self, agent: VehicleAgent) -> Callable[[Any, str, Any], None]:
        def handle(msg: Any, sender: str, ctx: Any) -> None:
            self._received(agent, msg, sender, ctx.network, ctx.t)

        return handle

    # -- before the switch -----------------------------------------------------------------
    def _hold_station(self, vessel: VehicleAgent) -> None:
        """A loiter circle through the vessel's start, turning right of its heading (a
        station's heading points along the spill with the spill on the left: the circle
        stays outside)."""
        s = vessel.state
        r = self.config.loiter_radius_m
        psi = float(s.psi)
        centre = (s.x + r * math.sin(psi), s.y - r * math.cos(psi))
        start = math.atan2(s.y - centre[1], s.x - centre[0])
        vessel.path_maker = lambda ref: ref
        loiter = Circle(centre, r, start, clockwise=True)
        vessel.set_reference(loiter, (vessel.law.gamma, 0.0, 1.0))
        self.stations[vessel.name] = (np.array(centre), start)

    def keep_stations(self, t: float) -> None:
        """Stations that move with the water: every ``STATION_STEP_S`` each vessel still on
        station moves its loiter circle by its own current estimate times the time since
        (the same gamma: the target point moves by the shift, a few decimetres)."""
        if not self.config.stations_drift or self.config.deploy != "stations":
            return
        if self._stations_t is None:
            self._stations_t = t
        dt = t - self._stations_t
        if dt < STATION_STEP_S:
            return
        self._stations_t = t
        for vessel in self.vessels:
            if vessel.name in self.switched or vessel.name not in self.stations:
                continue
            current = np.asarray(vessel.current_estimate(), dtype=float)
            if not np.all(np.isfinite(current)):
                continue
            centre, start = self.stations[vessel.name]
            centre = centre + current * dt
            self.stations[vessel.name] = (centre, start)
            loiter = Circle(tuple(centre), self.config.loiter_radius_m, start, clockwise=True)
            g = float(vessel.law.gamma)
            vessel.set_reference(loiter, (g, g, 1.0))

    def advect(self, drift: np.ndarray, t: float) -> None:
        """The drone's estimate of the spill's drift over the step since the last frame."""
        if self._last_t is not None:
            self.boundary.carry(drift, t - self._last_t)
        self._last_t = t

    def trace(self, t: float, network: Network) -> None:
        """After an accepted boundary plan: the drone's target point joins the lap; when the
        lap closes, the closed boundary is shared and the drone switches to it."""
        drone = self.drone
        point = drone.reference.position(drone.gamma_at(t))
        if self.boundary.trace(point, t):
            self.closed_at_s = t
            log.info("t=%.0f s: boundary closed (%d control points)", t, self._n())
            self._publish(t, network)

    def _n(self) -> int:
        assert self.boundary.path is not None
        return self.boundary.path.n_control

    # -- after the switch --------------------------------------------------------------------
    @property
    def closed(self) -> bool:
        return self.boundary.closed

    def refine(self, points: np.ndarray, t: float, network: Network, viewpoint: Any = None) -> bool:
        """A frame's boundary points after closing (and where the camera saw them from):
        refit, share."""
        if not self.boundary.update(points, t, viewpoint):
            return False
        self.refits += 1
        self._publish(t, network)
        return True

    def _publish(self, t: float, network: Network) -> None:
        path = self.boundary.path
        assert path is not None
        msg = ClosedPathUpdate(
            self.drone.agent_id, t, self.boundary.epoch, path.closed_points, self.drift
        )
        self._adopt(self.drone, msg, t)
        self._forward(self.drone, msg, network, t, exclude=None)

    def _received(
        self, agent: VehicleAgent, msg: ClosedPathUpdate, sender: str, network: Network, t: float
    ) -> None:
        if msg.epoch <= self.epochs_seen[agent.name]:
            return
        self._adopt(agent, msg, t)
        self._forward(agent, msg, network, t, exclude=sender)

    def _forward(
        self,
        agent: VehicleAgent,
        msg: ClosedPathUpdate,
        network: Network,
        t: float,
        exclude: str | None,
    ) -> None:
        data = msg.encode()
        dsts = [dst for dst in network.neighbours(agent.name) if dst != exclude]
        self.messages_sent += len(dsts)
        self.bytes_sent += len(data) * len(dsts)
        if dsts:
            network.multicast(agent.name, dsts, data, t)

    def _adopt(self, agent: VehicleAgent, msg: ClosedPathUpdate, t: float) -> None:
        """One vehicle takes the closed path (the first time: switch and re-rank)."""
        self.epochs_seen[agent.name] = msg.epoch
        reference = PeriodicBSplinePath(msg.control_points)
        first = agent.name not in self.switched
        if agent.kind == "asv" and first:
            agent.path_maker = self._path_maker(agent, self.side * self.config.offset_m)
        if agent is self.drone:
            # the drone keeps following the boundary with its own planner (what it sees is
            # better than any map of it) and leaves the vessels' consensus
            if first:
                self.switched[agent.name] = t
                if agent.coordinator is not None:
                    agent.coordinator.set_neighbours({})
                    agent.coordinator.set_perimeter(agent.name, None)
            return
        if not first:
            if self._enters_keep_out(agent, reference):
                return
            old = agent.reference
            agent.set_reference(reference)
            if isinstance(old, PeriodicBSplinePath) and old.period == reference.period:
                # the drone may have re-parameterised the curve by arc length: keep the
                # vehicle (and its estimates of the others) where they were on it
                mapped = gamma_shift(old, reference)
                agent.law.gamma = mapped(float(agent.law.gamma))
                if agent.coordinator is not None:
                    agent.coordinator.remap(mapped)
            return
        own = agent.path_maker(reference) if agent.path_maker is not None else reference
        planar = own if isinstance(own, PeriodicBSplinePath) else reference
        g_new, _ = planar.nearest_gamma(np.asarray(agent.estimated_xy())[None, :])
        g_old = float(agent.law.gamma)
        old_norm = agent.tangent_norm(g_old)
        d1 = reference.first_derivative(float(g_new[0]))
        scale = old_norm / max(float(math.hypot(d1[0], d1[1])), 1e-9)
        speed = self.vessel_speed if agent.kind == "asv" else None
        agent.set_reference(reference, (g_old, float(g_new[0]), scale), speed_mps=speed)
        self.switched[agent.name] = t
        coordinator = agent.coordinator
        if coordinator is None:
            return
        vessels = set(self.order)
        coordinator.set_neighbours(
            {j: w for j, w in self._graph_weights(agent).items() if j in vessels}
        )
        coordinator.set_perimeter(
            agent.name,
            Perimeter(
                self.order,
                reference.period,
                self.config.min_separation_m,
                margin_m=self.config.separation_margin_m,
            ),
        )
        coordinator.broadcast_now()  # the others learn our new gamma at once

    def _graph_weights(self, agent: VehicleAgent) -> dict[str, float]:
        coordinator = agent.coordinator
        assert coordinator is not None
        return dict(coordinator.graph_weights)

    def samples(self, per_point: int = 10) -> np.ndarray | None:
        path = self.boundary.path
        if path is None:
            return None
        return path.position(np.linspace(0.0, path.period, per_point * path.n_control + 1))

    def _enters_keep_out(self, agent: VehicleAgent, reference: PeriodicBSplinePath) -> bool:
        """Whether the vessel's offset of a new closed path would still run closer to the
        obstacles than its keep-out zone and half its margin after the refit (a map that
        folds near a quay turns the offset's normals: encircle-harbour seed 15, 3 m margin,
        a path 9 m onto the quay) and closer than the path it follows: then it keeps that one
        (as the planner refuses a plan) and takes the next epoch; counted in the summary.
        Refusing only what entered the keep-out zone itself kept a path 3.6 m from the quay
        (3 m zone), which the vessel, 0.3-0.85 m off its path, came within 2.88 m of."""
        keep_out, maker = agent.keep_out, agent.path_maker
        if keep_out is None or maker is None or agent.kind != "asv":
            return False
        own = maker(reference)
        self._built[agent.name] = (reference, own)  # set_reference takes it from here
        current = agent.path
        if not (isinstance(own, PeriodicBSplinePath) and isinstance(current, PeriodicBSplinePath)):
            return False
        # clear: the keep-out zone and half the margin (the refit's target is the whole
        # margin); a path short of that is taken only if it is no worse than the one followed
        limit = keep_out.keep_out_m + 0.5 * keep_out.margin_m
        clearance = _least_clearance(keep_out, own)
        if clearance >= limit or clearance >= _least_clearance(keep_out, current):
            return False
        self.refused_updates[agent.name] = self.refused_updates.get(agent.name, 0) + 1
        log.debug("%s: closed path refused, its offset enters the keep-out zone", agent.name)
        return True

    def _path_maker(self, agent: VehicleAgent, offset: float) -> Callable[[Any], Any]:
        """The vessel's own path of a reference: its offset, kept clear of the charted
        obstacles (the one ``_enters_keep_out`` built already, when it is for that one)."""
        keep_out = agent.keep_out

        def make(ref: Any) -> Any:
            if not isinstance(ref, PeriodicBSplinePath):
                return ref
            built = self._built.pop(agent.name, None)
            if built is not None and built[0] is ref:
                return built[1]
            return periodic_offset(ref, offset, keep_out=keep_out)

        return make

    def summary(self) -> dict[str, Any]:
        return {
            "closed_at_s": self.closed_at_s,
            "switched_at_s": dict(self.switched),
            "refits": self.refits,
            "control_points": self._n() if self.closed else 0,
            "fit_rms_m": self.boundary.rms_m if self.closed else None,
            "messages": self.messages_sent,
            "bytes": self.bytes_sent,
            "updates_refused_for_keep_out": dict(self.refused_updates),
        }


def _least_clearance(keep_out: Any, path: PeriodicBSplinePath) -> float:
    """The path's least distance from the charted obstacles, sampled 24 times a segment."""
    g = np.arange(0.0, path.n_control, 1.0 / 24)
    return float(keep_out.clearance(path.position(g)[:, :2]).min())
