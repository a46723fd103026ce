"""Fixed-step, multi-rate simulation engine.

Time advances in integer physics ticks (``dt = 1 / physics_hz``); every sensor, controller, the
trigger check and the recorders run on ticks that are whole multiples of it, so the schedule has
no floating-point drift and a seeded run is identical bit for bit. One tick::

    record (if due: every recorder gets the event; a mission that is done ends the run)
    deliver the messages that have arrived, each to its receiver's handler for its type
    the mission's world part (the spill evolves, a camera frame is taken)
    vehicles that dropped out stop
    the trigger checks of Algorithm 1 (if due) and their broadcasts
    each vehicle's sensors and controllers (if due)
    the physics of every vehicle

Components get the tick's context as an argument; none holds a reference to the simulation.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from encircle import registry
from encircle.analysis.series import SeriesRecorder
from encircle.config.scenario import Scenario
from encircle.contracts import Recorder
from encircle.coordination.event_triggered import EventTriggeredCoordinator
from encircle.coordination.messages import decode
from encircle.coordination.network import Network
from encircle.errors import MessageError
from encircle.geometry.formation import SpeedProfile
from encircle.records import CoordinationRecord, RecordEvent, SimulationResult
from encircle.registry import PluginSpec
from encircle.sim.agents import AGENTS, VehicleAgent
from encircle.sim.clock import period
from encircle.sim.context import Environment, NullNetwork, TickContext
from encircle.sim.faults import FaultInjector
from encircle.vehicles.sensors import GNSSReceiver, SharedGaussMarkov

log = logging.getLogger(__name__)

#: what the wall time of a run is spent on (``SimulationResult.timing_s``): the metrics
#: (vehicle samples, the mission's world sample, the series), the other recorders (MCAP log,
#: live view), message delivery, the mission's world part, the trigger checks and broadcasts,
#: the vehicles' sensors and laws, and the physics. A mission that keeps its own account
#: (``mission.spent_s``, e.g. spill, camera, planner) has it split out of "mission". "build":
#: constructing the simulation (the vessels' first offset paths, a curvature QP on a long
#: search pattern: seconds), before the first tick.
PHASES = ("metrics", "logging", "network", "mission", "coordination", "control", "physics")


def moving_base(spec: object) -> str | None:
    """The vehicle whose receiver is ``spec``'s RTK moving base (None: standalone)."""
    return getattr(getattr(getattr(spec, "sensors", None), "gnss", None), "moving_base", None)


class Simulation:
    def __init__(self, scenario: Scenario, only: str | None = None) -> None:
        """``only``: build that vehicle alone (a vehicle's own process in a distributed run:
        its objects, seeds and coordinator as in the whole team's simulation, nobody else's)."""
        started = time.perf_counter()
        self.scenario = scenario
        sim = scenario.simulation
        self.physics_hz = sim.physics_hz
        self.dt = 1.0 / sim.physics_hz
        self.duration_s = scenario.duration_s
        world = scenario.world
        self.environment = Environment(
            world.current,
            world.current_gradient,
            world.wind,
            world.gusts,
            np.random.default_rng(np.random.SeedSequence([scenario.seed, 0x61157])),
        )
        self.mission = registry.build(
            "mission",
            PluginSpec(type=scenario.mission.kind),
            "mission.kind",
            scenario=scenario,
            environment=self.environment,
            seed=scenario.seed,
        )
        self.reference = self.mission.reference()
        self.profile = SpeedProfile(self.reference, scenario.mission.speed_mps)
        seeds = np.random.SeedSequence(scenario.seed).spawn(len(scenario.vehicles) + 1)
        # the part of the GNSS error every receiver of the team shares (its own stream)
        common = SharedGaussMarkov(
            300.0, 3, np.random.default_rng(np.random.SeedSequence([scenario.seed, 77017]))
        )
        # the receivers by vehicle name, for those on an RTK moving base: bases are built first
        # (a receiver takes a fix as its vehicle is built), the rest in the scenario's order
        receivers: dict[str, GNSSReceiver] = {}
        bases = {moving_base(v) for v in scenario.vehicles} - {None}
        names = [v.name for v in scenario.vehicles]
        order = sorted(range(len(names)), key=lambda i: names[i] not in bases)
        built: dict[int, VehicleAgent] = {}
        for i in order:
            spec, seed = scenario.vehicles[i], seeds[i]
            if only is not None and spec.name != only:
                continue
            agent = AGENTS[spec.kind](
                spec,
                self.reference,
                self.profile,
                self.physics_hz,
                np.random.default_rng(seed),
                sim.sensor_noise,
                agent_id=i,
                formation=scenario.mission.formation,
                navigation=sim.navigation,
                gnss_common=common,
                gnss_bases=receivers,
            )
            built[i] = agent
            receiver = getattr(agent, "gnss", None)
            if isinstance(receiver, GNSSReceiver):
                receivers[agent.name] = receiver
        self.agents: list[VehicleAgent] = [built[i] for i in sorted(built)]
        self.by_name = {a.name: a for a in self.agents}
        self._chart(scenario)
        self.record_period = period(sim.physics_hz, sim.record_hz)
        self.network: Network = NullNetwork()
        self.edges: list[tuple[str, str]] = []
        self._links_from: dict[str, list[int]] = {}  # first vehicle -> indices into edges
        self.coord_period = 0
        if scenario.coordination is not None:
            self._connect(scenario, np.random.default_rng(seeds[-1]))
        self.mission.attach(self.agents)
        self.faults = FaultInjector(scenario.faults, scenario.seed)
        self.faults.events = getattr(self.mission, "events", dict)
        self.faults.install(self.network, self.agents, self.mission.camera_sensor)
        self.build_s = time.perf_counter() - started

    def _chart(self, scenario: Scenario) -> None:
        """Each vessel keeps its limits.keep_out_m clear of the charted obstacles (a chart is
        known onboard before the mission: it is not the world's truth)."""
        from encircle.config.scenario import obstacle_shapes
        from encircle.planning.keepout import KeepOut, union

        chart = union(obstacle_shapes(scenario))
        margin = scenario.mission.formation.keep_out_margin_m
        for agent in self.agents:
            limits = getattr(agent.spec, "limits", None)
            if chart is None or limits is None:
                agent.keep_out = None
                continue
            agent.keep_out = KeepOut(chart, limits.keep_out_m, margin)
            agent.offset_builder.keep_out = agent.keep_out

    def _connect(self, scenario: Scenario, rng: np.random.Generator) -> None:
        """The radio links of the communication graph and each vehicle's coordinator."""
        coord = scenario.coordination
        assert coord is not None
        graph = scenario.graph()
        assert graph is not None
        self.network = _radio(scenario, rng)
        for a, b, _ in graph.edges:
            self.network.connect(a, b, scenario.link_config(a, b))
            self.edges.append((a, b))
        # the links grouped by their first vehicle, for _separations at every record tick
        for k, (a, _) in enumerate(self.edges):
            self._links_from.setdefault(a, []).append(k)
        for agent in self.agents:
            agent.coordinator = EventTriggeredCoordinator(
                graph.neighbours(agent.name),
                _profile_of(agent),  # the agent's current reference, whichever it follows
                agent.tangent_norm,
                coord.gains,
                gamma0=agent.spec.initial.gamma,
                continuous=coord.mode == "continuous",
                reference_norm=agent.tangent_norm_within,
                position_at=agent.positions_within,
            )
        self.coord_period = period(scenario.simulation.physics_hz, coord.trigger_rate_hz)

    def _separations(self, t: float) -> tuple[float, ...]:
        """``(gamma_a - gamma_b) |C_a'|`` at the pair's mid-gamma for every link: one array
        evaluation of each vehicle's reference for all its links (a complete graph has N^2)."""
        if not self.edges:
            return ()
        gamma = {name: agent.gamma_at(t) for name, agent in self.by_name.items()}
        out = np.empty(len(self.edges))
        for a, ks in self._links_from.items():
            ga = gamma[a]
            gb = np.array([gamma[self.edges[k][1]] for k in ks])
            d1 = self.by_name[a].reference.first_derivative(0.5 * (ga + gb))
            out[ks] = (ga - gb) * np.hypot(d1[:, 0], d1[:, 1])
        return tuple(out.tolist())

    def _event(self, t: float, sent: dict[str, int]) -> RecordEvent:
        env = self.environment
        vehicles = tuple(a.sample(t, env) for a in self.agents)
        broadcasts = []
        for a in self.agents:
            broadcasts += [(a.name, tb) for tb in a.broadcast_times[sent[a.name] :]]
            sent[a.name] = len(a.broadcast_times)
        separations = self._separations(t)
        world = self.mission.on_record(t)
        return RecordEvent(t, vehicles, tuple(broadcasts), separations, world)

    def run(
        self,
        duration_s: float | None = None,
        progress: Callable[[float], None] | None = None,
        recorders: Sequence[Recorder] = (),
    ) -> SimulationResult:
        """Simulate; every recorder gets a :class:`RecordEvent` at every record tick."""
        duration = self.duration_s if duration_s is None else duration_s
        n_steps = round(duration * self.physics_hz)
        series = SeriesRecorder()
        sent = {a.name: 0 for a in self.agents}
        coordinated = any(a.coordinator is not None for a in self.agents)
        spent = dict.fromkeys(PHASES, 0.0)  # wall time per phase [s]
        last = n_steps
        try:
            last = self._loop(n_steps, series, sent, coordinated, spent, progress, recorders)
        finally:
            self.network.close()
        result = self._result(series, last * self.dt)
        own = dict(getattr(self.mission, "spent_s", {}))  # the mission's account of its part
        spent["mission"] = max(spent["mission"] - sum(own.values()), 0.0)
        result.timing_s = {"build": self.build_s, **spent, **own}
        return result

    def _loop(
        self,
        n_steps: int,
        series: SeriesRecorder,
        sent: dict[str, int],
        coordinated: bool,
        spent: dict[str, float],
        progress: Callable[[float], None] | None,
        recorders: Sequence[Recorder],
    ) -> int:
        """The ticks; returns the last one simulated."""
        clock = time.perf_counter
        progress_every = max(1, n_steps // 200)
        last = n_steps
        for k in range(n_steps + 1):
            t = k * self.dt
            t0 = clock()
            if k % self.record_period == 0:
                event = self._event(t, sent)
                series.on_record(event)
                t1 = clock()
                for recorder in recorders:
                    recorder.on_record(event)
                spent["logging"] += clock() - t1
                spent["metrics"] += t1 - t0
                if self.mission.done():
                    last = k
                    break
            if k == n_steps:
                break
            self._step(TickContext(k, t, self.dt, self.network), coordinated, spent)
            if progress is not None and k % progress_every == 0:
                progress(t)
        return last

    def _step(self, ctx: TickContext, coordinated: bool, spent: dict[str, float]) -> None:
        """One physics tick: messages, the mission, coordination, control, the world, physics;
        the wall time of each phase is added to ``spent``."""
        clock = time.perf_counter
        k, t = ctx.k, ctx.t
        t1 = clock()
        for src, dst, data in self.network.deliver(t):
            self._deliver(src, dst, data, ctx)
        t2 = clock()
        self.mission.on_tick(ctx)
        t3 = clock()
        active = []
        for agent in self.agents:
            if agent.available(t):
                active.append(agent)
            else:
                agent.stop()
        if coordinated and k % self.coord_period == 0:
            for agent in active:
                agent.coordinate(ctx)
        t4 = clock()
        for agent in active:
            agent.on_tick(ctx)
        t5 = clock()
        if k % self.record_period == 0:
            self.environment.advance(self.record_period * self.dt)
        for agent in self.agents:
            agent.physics(self.dt, self.environment)
        t6 = clock()
        spent["network"] += t2 - t1
        spent["mission"] += t3 - t2
        spent["coordination"] += t4 - t3
        spent["control"] += t5 - t4
        spent["physics"] += t6 - t5

    def _deliver(self, src: str, dst: str, data: bytes, ctx: TickContext) -> None:
        message = self.decoded(src, dst, data, ctx.t)
        if message is not None:
            self.by_name[dst].receive(message, src, ctx)

    def decoded(self, src: str, dst: str, data: bytes, t: float) -> Any:
        """The message in ``data``, or None: malformed bytes are dropped and counted at the
        receiver, never acted on."""
        try:
            return decode(data)
        except MessageError as exc:
            self.by_name[dst].dropped_messages += 1
            log.debug("t=%.2f s %s -> %s: malformed message dropped (%s)", t, src, dst, exc)
            return None

    def _result(self, series: SeriesRecorder, sim_time_s: float) -> SimulationResult:
        g = np.linspace(self.reference.gamma_min, self.reference.gamma_max, 2000)
        coordination = None
        if self.edges:
            sep = series.separations(len(self.edges))
            coordination = CoordinationRecord(
                self.edges,
                {f"{a}-{b}": sep[:, i] for i, (a, b) in enumerate(self.edges)},
                {a.name: a.broadcast_times for a in self.agents},
                {name: vars(st).copy() for name, st in self.network.stats().items()},
            )
        return SimulationResult(
            self.scenario,
            series.series(),
            sim_time_s,
            self.reference.position(g)[:, :2],
            coordination,
            self.mission.result(),
            self.faults.report() if self.scenario.faults else None,
            {a.name: (a.estimate_name, a.estimate_truth(self.environment)) for a in self.agents},
        )


def _radio(scenario: Scenario, rng: np.random.Generator) -> Network:
    """The team's radio: the simulated bus, or the same links over a DDS transport."""
    spec = scenario.network
    if spec.transport == "memory":
        return Network(rng)
    from encircle.transport.cyclone import CycloneTransport
    from encircle.transport.radio import TransportNetwork

    ids = {v.name: i for i, v in enumerate(scenario.vehicles)}
    return TransportNetwork(rng, CycloneTransport(spec.dds_domain), ids)


def _profile_of(agent: VehicleAgent) -> Callable[[float], tuple[float, float]]:
    """``v_L`` of whatever reference the agent follows now (it changes with the path)."""

    def profile(gamma: float) -> tuple[float, float]:
        return agent.profile(gamma)

    return profile
