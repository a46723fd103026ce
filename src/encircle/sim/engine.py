"""Fixed-step, multi-rate simulation engine.

Time advances in integer physics ticks (``dt = 1 / physics_hz``); every sensor, controller, the
trigger check and the recorder run on ticks that are whole multiples of it, so the schedule has
no floating-point drift and a seeded run is identical bit for bit. Per tick: record (if due);
deliver the messages that have arrived; the trigger checks of Algorithm 1 (if due) and their
broadcasts; each agent's sensors and controllers (if due); the physics of every vehicle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from encircle.coordination.event_triggered import EventTriggeredCoordinator
from encircle.coordination.messages import GammaBroadcast, PathUpdate, decode
from encircle.coordination.network import LinkConfig, Network
from encircle.geometry.formation import SpeedProfile
from encircle.sim.agents import RECORD_FIELDS, ASVAgent, QuadrotorAgent
from encircle.sim.scenario import ASVSpec, Scenario


@dataclass
class CoordinationRecord:
    """What the team did together: pair separations, broadcast times, link counters."""

    edges: list[tuple[str, str]]
    separation_m: dict[str, np.ndarray]  # "a-b" -> along-path separation error [m] over time
    broadcast_times: dict[str, list[float]]
    link_stats: dict[str, dict]


@dataclass
class SimulationResult:
    """Recorded time series: ``series[vehicle][field]`` is a 1-D array over record times."""

    scenario: Scenario
    series: dict[str, dict[str, np.ndarray]]
    sim_time_s: float
    reference_samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    coordination: CoordinationRecord | None = None
    encircling: object | None = None  # sim.encircling.EncirclingRecord
    faults: dict | None = None  # what was injected and what it did


class Simulation:
    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        sim = scenario.simulation
        self.physics_hz = sim.physics_hz
        self.dt = 1.0 / sim.physics_hz
        self.mission = None
        if scenario.mission.kind == "encircle" and scenario.mission.search.auto:
            from encircle.sim.encircling import auto_search, spill_outline

            self.reference = auto_search(spill_outline(scenario)[0], scenario.mission.search)
        else:
            self.reference = scenario.mission.path.build()
        self.profile = SpeedProfile(self.reference, scenario.mission.speed_mps)
        self.current = tuple(float(c) for c in scenario.world.current)
        self.current_gradient = np.asarray(scenario.world.current_gradient, dtype=float)
        self.uniform_current = not np.any(self.current_gradient)
        seeds = np.random.SeedSequence(scenario.seed).spawn(len(scenario.vehicles) + 1)
        self.agents = []
        for spec, seed in zip(scenario.vehicles, seeds, strict=False):
            cls = ASVAgent if isinstance(spec, ASVSpec) else QuadrotorAgent
            self.agents.append(
                cls(
                    spec,
                    self.reference,
                    self.profile,
                    self.physics_hz,
                    np.random.default_rng(seed),
                    sim.sensor_noise,
                )
            )
        self.by_name = {a.name: a for a in self.agents}
        self.ids = {a.name: i for i, a in enumerate(self.agents)}
        self.record_period = max(1, round(sim.physics_hz / sim.record_hz))
        self.network: Network | None = None
        self.edges: list[tuple[str, str]] = []
        coord = scenario.coordination
        if coord is not None:
            graph = scenario.graph()
            self.network = Network(np.random.default_rng(seeds[-1]))
            for a, b, _ in graph.edges:
                link = scenario.link_config(a, b)
                self.network.connect(a, b, LinkConfig(**link.model_dump(exclude={"between"})))
                self.edges.append((a, b))
            for agent in self.agents:
                agent.coordinator = EventTriggeredCoordinator(
                    graph.neighbours(agent.name),
                    lambda g, a=agent: a.profile(g),  # the agent's current reference
                    lambda g, a=agent: a.tangent_norm(g),
                    coord.gains,
                    gamma0=agent.spec.initial.gamma,
                    continuous=coord.mode == "continuous",
                )
            self.coord_period = max(1, round(sim.physics_hz / coord.trigger_rate_hz))
        self._t = 0.0
        self.faults = None
        if scenario.faults:
            from encircle.sim.faults import FaultInjector

            self.faults = FaultInjector(scenario.faults, self)
            for agent in self.agents:
                agent.faults = self.faults
        if scenario.mission.kind == "encircle":
            from encircle.sim.encircling import EncirclingMission

            self.mission = EncirclingMission(self)

    def current_at(self, agent) -> tuple[float, float]:
        """The ocean current where ``agent`` is (uniform unless world.current_gradient is set)."""
        if self.uniform_current:
            return self.current
        u, v = self.current + self.current_gradient @ np.asarray(agent.position_xy, dtype=float)
        return float(u), float(v)

    def current_field(self, x, y, t):
        """The current over arrays of positions (for the spill field)."""
        g = self.current_gradient
        return (
            self.current[0] + g[0, 0] * x + g[0, 1] * y,
            self.current[1] + g[1, 0] * x + g[1, 1] * y,
        )

    def _separations(self) -> list[float]:
        out = []
        for a, b in self.edges:
            ga = self.by_name[a].gamma_at(self._t)
            gb = self.by_name[b].gamma_at(self._t)
            out.append((ga - gb) * self.by_name[a].tangent_norm(0.5 * (ga + gb)))
        return out

    def run(
        self,
        duration_s: float | None = None,
        progress: Callable[[float], None] | None = None,
        on_record: Callable[[float, dict], None] | None = None,
    ) -> SimulationResult:
        """Simulate; ``on_record(t, rows)`` is called at every record tick (e.g. a log)."""
        duration = self.scenario.duration_s if duration_s is None else duration_s
        n_steps = round(duration * self.physics_hz)
        rows: dict[str, list[tuple[float, ...]]] = {a.name: [] for a in self.agents}
        separations: list[list[float]] = []
        broadcasts: dict[str, list[float]] = {a.name: [] for a in self.agents}
        self.broadcast_times = broadcasts
        progress_every = max(1, n_steps // 200)
        net, mission = self.network, self.mission
        last = n_steps
        for k in range(n_steps + 1):
            t = self._t = k * self.dt
            if k % self.record_period == 0:
                for agent in self.agents:
                    rows[agent.name].append(agent.record(t, self.current_at(agent)))
                if on_record is not None:
                    on_record(t, {name: r[-1] for name, r in rows.items()})
                if self.edges:
                    separations.append(self._separations())
                if mission is not None:
                    mission.on_record(t)
                    if mission.done():
                        last = k
                        break
            if k == n_steps:
                break
            if self.faults is not None:
                self.faults.apply_network(t)
            if net is not None:
                for src, dst, data in net.deliver(t):
                    msg = decode(data)
                    receiver = self.by_name[dst]
                    if isinstance(msg, PathUpdate):
                        if mission is not None:
                            mission.on_path_update(receiver, msg, src, t)
                    else:
                        receiver.receive_gamma(src, msg.gamma, msg.epoch, msg.send_time, t)
                        receiver.report_current(src, msg.current)
            if mission is not None:
                mission.tick(k, t)
            dropped = set()
            if self.faults is not None:
                dropped = {a.name for a in self.agents if self.faults.dropped(a.name, t)}
                for name in dropped:
                    self.by_name[name].stop()
            if net is not None and k % self.coord_period == 0:
                for agent in self.agents:
                    if agent.name in dropped:
                        continue
                    out = agent.coordinate(t)
                    if out.broadcast:
                        msg = GammaBroadcast(
                            self.ids[agent.name],
                            t,
                            out.gamma,
                            agent.epoch,
                            agent.current_estimate(),
                        )
                        net.broadcast(agent.name, msg.encode(), t)
                        broadcasts[agent.name].append(t)
            for agent in self.agents:
                if agent.name not in dropped:
                    agent.on_tick(k, t)
            for agent in self.agents:
                agent.physics(self.dt, self.current_at(agent))
            if progress is not None and k % progress_every == 0:
                progress(t)
        series = {
            name: dict(zip(RECORD_FIELDS, np.array(r, dtype=float).T, strict=True))
            for name, r in rows.items()
        }
        n_steps = last
        g = np.linspace(self.reference.gamma_min, self.reference.gamma_max, 2000)
        coordination = None
        if net is not None:
            sep = np.array(separations, dtype=float).reshape(-1, len(self.edges))
            coordination = CoordinationRecord(
                self.edges,
                {f"{a}-{b}": sep[:, i] for i, (a, b) in enumerate(self.edges)},
                broadcasts,
                {name: vars(st).copy() for name, st in net.stats().items()},
            )
        encircling = None
        if mission is not None:
            encircling = mission.record
            if self.mission.planner.spline is not None:
                path = self.mission.planner.spline.path()
                gg = np.linspace(
                    path.gamma_min, path.gamma_max, 40 * int(path.gamma_max - path.gamma_min + 1)
                )
                encircling.final_path = path.position(gg)
        return SimulationResult(
            self.scenario,
            series,
            n_steps * self.dt,
            self.reference.position(g)[:, :2],
            coordination,
            encircling,
            self.faults.report() if self.faults is not None else None,
        )
