"""The world process: the physics of every vehicle, its sensors, the mission's world part and
the records; each vehicle's onboard stack runs elsewhere (``encircle agent``) and talks to it
over a transport.

Each tick the world publishes every vehicle's sensor readings (``rt/<vehicle>/sensors``) and,
with the lock-step clock, waits for every live vehicle's answer (``rt/<vehicle>/step``: its
command and its onboard state for the records) before it moves the inner loops and the
physics on: the run is then the run ``encircle run`` makes, tick for tick. With the real-time
clock it waits only until the tick's wall-clock deadline and uses the latest command it has.
A vehicle that does not answer within ``agent_timeout_s`` is lost: the world holds it still
from then on (as the dropout fault does) and says so; the others go on.

The world builds every vehicle's objects as ``encircle run`` does (it needs their models,
sensors and paths); it never runs their filters, laws or coordination: what the records show
of those comes from the vehicles' answers.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from encircle.analysis.series import SeriesRecorder
from encircle.config.scenario import Scenario
from encircle.contracts import Recorder
from encircle.coordination.messages import decode
from encircle.coordination.network import LinkStats
from encircle.distributed import camera, telemetry
from encircle.distributed import protocol as p
from encircle.errors import MessageError, ScenarioError
from encircle.missions.reported_planner import ReportedPlanner
from encircle.sim.agents import QuadrotorAgent
from encircle.sim.context import NullNetwork, TickContext
from encircle.sim.engine import Simulation
from encircle.transport.base import Transport
from encircle.transport.ros_types import topic_name

log = logging.getLogger(__name__)

DISTRIBUTED_MISSIONS = ("follow", "encircle")


def in_memory(scenario: Scenario) -> Scenario:
    """The scenario with its radio in memory (the world has no radio; an agent builds its own
    over the transport)."""
    network = scenario.network.model_copy(update={"transport": "memory"})
    return scenario.model_copy(update={"network": network})


def check_distributable(scenario: Scenario) -> None:
    kind = scenario.mission.kind
    if kind not in DISTRIBUTED_MISSIONS:
        raise ScenarioError(
            f"mission.kind: {kind!r} does not run distributed yet; expected one of"
            f" {', '.join(DISTRIBUTED_MISSIONS)}, or use `encircle run`"
        )
    if kind != "encircle":
        return
    if scenario.mission.team.spread:
        raise ScenarioError(
            "mission.team.spread: the perimeter team does not run distributed yet (its closed"
            " map acts on every vessel from one object); set it to false, or use `encircle run`"
        )


class WorldSimulation(Simulation):
    def __init__(
        self,
        scenario: Scenario,
        transport: Transport,
        clock: str = "lockstep",
        speed: float = 1.0,
        agent_timeout_s: float = 10.0,
    ) -> None:
        check_distributable(scenario)
        super().__init__(in_memory(scenario))
        self.transport = transport
        self.lockstep = clock == "lockstep"
        self.speed = speed
        self.agent_timeout_s = agent_timeout_s
        self.lost: dict[str, float] = {}  # vehicle -> the simulated time it was lost
        self.rejected = 0  # answers that failed the checks
        self._steps: dict[str, Any] = {}
        self._reports: dict[str, Any] = {}
        for agent in self.agents:
            name = agent.name
            transport.advertise(topic_name(name, "sensors"), p.SENSORS)
            transport.advertise(topic_name(name, "truth/pose"), telemetry.POSE)
            self._steps[name] = transport.subscribe(topic_name(name, "step"), p.STEP)
            self._reports[name] = transport.subscribe(topic_name(name, "report"), p.REPORT)
        self._wall0 = 0.0
        #: called while the world waits (the onboard stacks of a run in one process, over an
        #: in-memory transport: tests)
        self.idle: Callable[[], None] | None = None
        self._heard: dict[str, float] = {}  # vehicle -> when its last answer came (wall)
        self._published: dict[str, tuple[int, ...]] = {}  # vehicle -> its radio's counts
        self._camera: _CameraLink | None = None
        self._no_radio = NullNetwork()  # the copies' radio: they pass nothing on
        if scenario.mission.kind == "encircle":
            self._camera = _CameraLink(self, transport)

    def extra_metrics(self) -> dict:
        """For metrics.json: how the run was split, and what was lost."""
        return {
            "distributed": {
                "clock": "lockstep" if self.lockstep else "realtime",
                "processes": 1 + len(self.agents),
                "lost_vehicles": dict(self.lost),
                "rejected_answers": self.rejected,
            }
        }

    # -- the handshake, the ticks, the end -------------------------------------------------
    def _publish(self, name: str, sensors: p.Sensors) -> None:
        self.transport.publish(topic_name(name, "sensors"), p.SENSORS, p.encode_sensors(sensors))

    def _wait(self, timeout_s: float) -> None:
        if self.idle is not None:
            self.idle()
        self.transport.wait(timeout_s)

    def _take_steps(self) -> dict[str, p.Step]:
        out: dict[str, p.Step] = {}
        for agent in self.agents:
            for payload in self._steps[agent.name].take():
                try:
                    out[agent.name] = p.decode_step(payload, agent.kind)
                except MessageError as exc:
                    self.rejected += 1
                    log.debug("%s: step dropped (%s)", agent.name, exc)
        return out

    def connect_agents(self, timeout_s: float = 60.0) -> None:
        """Wait for every vehicle's process, give each the readings its navigation starts
        from, and wait until each says it is ready (its radio matched to its neighbours)."""
        deadline = time.monotonic() + timeout_s
        waiting = {a.name for a in self.agents}
        while waiting:
            for name in list(waiting):
                readers, _ = self.transport.matched(topic_name(name, "sensors"))
                _, writers = self.transport.matched(topic_name(name, "step"))
                if readers >= 1 and writers >= 1:
                    waiting.discard(name)
            if time.monotonic() > deadline:
                raise TimeoutError(f"no agent process for {', '.join(sorted(waiting))}")
            self._wait(0.02)
        for agent in self.agents:  # the readings this copy's navigation started from
            self._publish(agent.name, p.Sensors(0, 0.0, agent.initial_readings, initial=True))
        ready: set[str] = set()
        while len(ready) < len(self.agents):
            self._wait(0.05)
            for name, step in self._take_steps().items():
                if step.tick == p.READY:
                    ready.add(name)
            if time.monotonic() > deadline:
                missing = {a.name for a in self.agents} - ready
                raise TimeoutError(f"agents not ready: {', '.join(sorted(missing))}")
        self._wall0 = time.monotonic()
        self._heard = dict.fromkeys(ready, self._wall0)

    def _gather(self, k: int, expected: set[str]) -> dict[str, p.Step]:
        """Each expected vehicle's answer for tick ``k`` (lock-step: wait for all of them;
        real time: whatever came by the tick's deadline)."""
        got: dict[str, p.Step] = {}
        if not self.lockstep:
            deadline = self._wall0 + (k + 1) * self.dt / self.speed
            while True:
                fresh = self._take_steps()  # answers to this tick or late ones
                got.update(fresh)
                now = time.monotonic()
                self._heard.update(dict.fromkeys(fresh, now))
                left = deadline - now
                if left <= 0:
                    break
                self._wait(left)
            for name in expected:
                if now - self._heard.get(name, now) > self.agent_timeout_s:
                    self._lose(name, k * self.dt)
            return {n: s for n, s in got.items() if n in expected}
        last_heard = time.monotonic()
        while not expected <= got.keys():
            self._wait(0.05)
            for name, step in self._take_steps().items():
                if step.tick == k:
                    got[name] = step
                    self._published[name] = step.radio_published
                    last_heard = time.monotonic()
            if time.monotonic() - last_heard > self.agent_timeout_s:
                for name in expected - got.keys():
                    self._lose(name, k * self.dt)
                break
        return got

    def _show_truth(self, t: float) -> None:
        """Every vehicle's true pose on /<vehicle>/truth/pose (for rviz2 beside the
        estimates)."""
        for agent in self.agents:
            s = agent.state
            if agent.kind == "asv":
                msg = telemetry.pose_stamped(t, (s.x, s.y, 0.0), (0.0, 0.0, s.psi))
            else:
                msg = telemetry.pose_stamped(t, s.position, (s.roll, s.pitch, s.yaw))
            self.transport.publish(topic_name(agent.name, "truth/pose"), telemetry.POSE, msg)

    def _radio_expected(self, name: str) -> tuple[int, ...]:
        """What ``name``'s radio neighbours had published by their last answers."""
        out: list[int] = []
        for other in self.network.neighbours(name):
            out.extend(self._published.get(other, (0, 0, 0)))
        return tuple(out)

    def _lose(self, name: str, t: float) -> None:
        self.lost[name] = t
        log.warning(
            "t=%.2f s: %s's onboard stack stopped answering: held still from now on", t, name
        )

    def _step(self, ctx: TickContext, coordinated: bool, spent: dict[str, float]) -> None:
        """One tick with the onboard stacks elsewhere: the same phases as in one process,
        in the same order for each vehicle."""
        clock = time.perf_counter
        k, t = ctx.k, ctx.t
        t2 = clock()
        self.mission.on_tick(ctx)
        t3 = clock()
        expected, active = set(), []
        for agent in self.agents:
            if agent.name in self.lost:
                agent.stop()
                continue
            up = agent.available(t)
            if up:
                active.append(agent)
            else:
                agent.stop()
            readings = agent.sense(k) if up else {}
            counts = self._radio_expected(agent.name) if self.lockstep else ()
            sensors = p.Sensors(k, t, readings, available=up, radio_expected=counts)
            if self._camera is not None:
                self._camera.annotate(agent.name, sensors)
            self._publish(agent.name, sensors)
            expected.add(agent.name)
        steps = self._gather(k, expected)
        if self._camera is not None:
            self._camera.take_plans(k)
        t4 = clock()
        replay = TickContext(k, t, self.dt, self._no_radio)
        for agent in self.agents:
            step = steps.get(agent.name)
            for src, data in () if step is None else step.path_updates:
                # the path updates the vehicle took this tick, on the world's copy of it (its
                # path for the records); the copy passes nothing on
                try:
                    agent.receive(decode(data), src, replay)
                except MessageError as exc:
                    self.rejected += 1
                    log.debug("%s: path update in its step dropped (%s)", agent.name, exc)
            # real time: a late answer's command still goes in (the vehicle holds the last
            # setpoint until then)
            command = None if step is None else p.apply_step(agent, step)
            if agent in active and agent.name not in self.lost:
                agent.actuate(k, command)
                if command is not None and isinstance(agent, QuadrotorAgent):
                    agent.log_pose(t)  # the true attitude, for frames stamped in the past
        t5 = clock()
        if k % self.record_period == 0:
            self.environment.advance(self.record_period * self.dt)
            self._show_truth(t)
        for agent in self.agents:
            agent.physics(self.dt, self.environment)
        t6 = clock()
        spent["mission"] += t3 - t2
        spent["network"] += t4 - t3  # the round trip to the onboard stacks
        spent["control"] += t5 - t4
        spent["physics"] += t6 - t5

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
        last = super()._loop(n_steps, series, sent, coordinated, spent, progress, recorders)
        self.finish(last)
        return last

    def finish(self, last: int, timeout_s: float = 10.0) -> None:
        """Tell every live vehicle the run is over and take its radio's account."""
        t = last * self.dt
        live = [a for a in self.agents if a.name not in self.lost]
        for agent in live:
            self._publish(agent.name, p.Sensors(last, t, {}, finish=True))
        into = {a.name: [f"{s}->{d}" for (s, d) in self.network.links if d == a.name] for a in live}
        pending = {a.name for a in live}
        deadline = time.monotonic() + timeout_s
        while pending and time.monotonic() < deadline:
            self._wait(0.05)
            for name in list(pending):
                for payload in self._reports[name].take():
                    try:
                        report = p.decode_report(payload, name, into[name])
                    except MessageError as exc:
                        self.rejected += 1
                        log.debug("%s: report dropped (%s)", name, exc)
                        continue
                    for link, fields in report.links.items():
                        src, dst = link.split("->")
                        self.network.links[(src, dst)].stats = LinkStats(**fields)
                    sharing = self.by_name[name].path_sharing
                    if sharing is not None:  # what it sent and could not join, onboard
                        sharing.messages_sent = report.path_messages
                        sharing.bytes_sent = report.path_bytes
                        sharing.gaps = report.path_gaps
                    pending.discard(name)
        for name in pending:
            log.warning("%s sent no account of its radio: its links show no traffic", name)


class _CameraLink:
    """The encircling mission's camera split from the drone's planner: each frame, with the
    drone's AHRS reading for its stamp, to the drone's process; each plan report back into
    the mission's records (``EncirclingMission.take_plan``)."""

    def __init__(self, world: WorldSimulation, transport: Transport) -> None:
        mission: Any = world.mission
        self.world, self.mission = world, mission
        self.drone = mission.drone
        self.topic = topic_name(self.drone.name, "camera")
        transport.advertise(self.topic, camera.FRAME)
        self.plans = transport.subscribe(topic_name(self.drone.name, "plan"), camera.PLAN)
        self.sent = 0
        self.taken = 0
        #: frames sent, not yet reported on: seq -> (image or None, render ms, capture time)
        self.pending: dict[int, tuple[np.ndarray | None, float, float]] = {}
        mission.follower = ReportedPlanner()
        mission.remote = self.send

    def send(
        self,
        ctx: TickContext,
        taken: float,
        frame: Any,
        render_ms: float,
        late: bool,
        stamp: float | None,
    ) -> None:
        """A frame due at the planner this tick: read the AHRS as the planner would (at the
        stamp, or now), before this tick's sensors (the same draws as in one process)."""
        if self.drone.name in self.world.lost:
            return
        drone = self.drone
        _, attitude = (
            drone.estimated_pose(ctx.t) if stamp is None else drone.estimated_pose_at(stamp)
        )
        self.sent += 1
        message = camera.Frame(
            ctx.k, self.sent, taken, late, ctx.t if stamp is None else stamp, attitude, frame
        )
        self.world.transport.publish(self.topic, camera.FRAME, camera.encode_frame(message))
        image = frame if isinstance(frame, np.ndarray) else None
        self.pending[self.sent] = (image, render_ms, taken)

    def annotate(self, name: str, sensors: p.Sensors) -> None:
        sensors.first_sight = self.mission.follower.first_sight_t
        if name == self.drone.name:
            sensors.frames = self.sent

    def take_plans(self, k: int, timeout_s: float = 10.0) -> None:
        """The drone's reports (lock-step: on every frame sent so far, before the tick goes
        on, as the planner's work is part of the tick in one process)."""
        deadline = time.monotonic() + timeout_s
        while True:
            for payload in self.plans.take():
                try:
                    plan = camera.decode_plan(payload)
                except MessageError as exc:
                    self.world.rejected += 1
                    log.debug("%s: plan report dropped (%s)", self.drone.name, exc)
                    continue
                entry = self.pending.pop(plan.seq, None)
                if entry is None:
                    self.world.rejected += 1
                    continue
                image, render_ms, taken = entry
                self.taken += 1
                self.mission.take_plan(plan, image, render_ms, taken, plan.tick * self.world.dt)
            done = not self.pending or self.drone.name in self.world.lost
            if not self.world.lockstep or done:
                return
            if time.monotonic() > deadline:
                log.warning("t=%.2f s: no plan report from %s", k * self.world.dt, self.drone.name)
                self.pending.clear()
                return
            self.world._wait(0.01)
