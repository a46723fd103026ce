"""One vehicle's onboard stack as a process: navigation filter, path-following law and
coordination (Algorithm 1), fed by the world's sensor messages, steering by its commands, and
talking to its radio neighbours directly over the transport (``TransportNetwork``: the
scenario's links and link faults applied on receipt).

Each tick: the radio samples its neighbours published before the tick (the world passes on
their counts), the messages that have arrived, the trigger check (when due), the filter and the
law, then the answer to the world. The process builds its own vehicle as ``encircle run`` does
(the same seeds, coordinator and handlers, so that its numbers are the same) and no other; it
never steps the model or reads a sensor: its navigation starts from, and is fed by, the
world's readings.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any

import numpy as np

from encircle.config.scenario import Scenario
from encircle.coordination.messages import PathUpdate
from encircle.distributed import camera, telemetry
from encircle.distributed import protocol as p
from encircle.distributed.world import check_distributable, in_memory
from encircle.errors import MessageError
from encircle.missions.boundary_follower import BoundaryFollower
from encircle.missions.reported_planner import ReportedPlanner
from encircle.sim.context import TickContext
from encircle.sim.engine import Simulation
from encircle.transport.base import Transport
from encircle.transport.radio import TransportNetwork
from encircle.transport.ros_types import ROS_TYPES, topic_name

log = logging.getLogger(__name__)


class OnboardProcess:
    def __init__(self, scenario: Scenario, vehicle: str, transport: Transport) -> None:
        check_distributable(scenario)
        names = [v.name for v in scenario.vehicles]
        if vehicle not in names:
            raise KeyError(f"--vehicle: no vehicle {vehicle!r} in the scenario (it has {names})")
        sim = Simulation(in_memory(scenario), only=vehicle)
        self.sim, self.name, self.transport = sim, vehicle, transport
        self.agent = sim.by_name[vehicle]
        ids = {name: i for i, name in enumerate(names)}
        net = TransportNetwork(np.random.default_rng(0), transport, ids, local=[vehicle])
        net.seed = sim.network.seed  # the links' generators as in one process
        for a, b in sim.edges:
            net.connect(a, b, sim.network.link_config(a, b))
        if sim.faults._network_kinds:
            net.set_policy(sim.faults.link_policy)  # link faults act at the receiver
        self.net = net
        self.neighbours = net.neighbours(vehicle)
        self.coordinated = self.agent.coordinator is not None
        self.sensors = transport.subscribe(topic_name(vehicle, "sensors"), p.SENSORS)
        transport.advertise(topic_name(vehicle, "step"), p.STEP)
        transport.advertise(topic_name(vehicle, "report"), p.REPORT)
        for ros_type, suffix in ROS_TYPES.values():
            durable = suffix != "gamma"
            transport.advertise(topic_name(vehicle, suffix), ros_type, durable)
        transport.advertise(topic_name(vehicle, "odom"), telemetry.ODOMETRY)
        transport.advertise(topic_name(vehicle, "path"), telemetry.PATH, durable=True)
        self._shown_path: object = None  # the path last published on /<vehicle>/path
        #: the drone of an encircling mission plans here: frames in, plan reports out
        self.follower = getattr(sim.mission, "follower", None)
        self.plans_here = sim.scenario.mission.kind == "encircle" and self.agent.kind == "quadrotor"
        if self.plans_here:
            self.frames = transport.subscribe(topic_name(vehicle, "camera"), camera.FRAME)
            transport.advertise(topic_name(vehicle, "plan"), camera.PLAN)
        self._frames_taken = 0
        self._frame_queue: list[camera.Frame] = []
        self.rejected = 0  # world messages that failed the checks
        self.state = "initial"  # -> radio (matching the neighbours) -> running -> finished
        self.ticks = 0

    def _reply(self, step: p.Step) -> None:
        self.transport.publish(topic_name(self.name, "step"), p.STEP, p.encode_step(step))

    def _radio_matched(self) -> bool:
        """Every neighbour reads our topics, and we read every neighbour's."""
        for _, (_, suffix) in ROS_TYPES.items():
            readers, _ = self.transport.matched(topic_name(self.name, suffix))
            if readers < len(self.neighbours):
                return False
            for other in self.neighbours:
                if self.transport.matched(topic_name(other, suffix))[1] < 1:
                    return False
        return True

    def poll(self) -> bool:
        """Handle what the world has sent (never blocks); True once the run is over."""
        for payload in self.sensors.take():
            try:
                msg = p.decode_sensors(payload, self.agent.kind)
            except MessageError as exc:
                self.rejected += 1
                log.debug("%s: world message dropped (%s)", self.name, exc)
                continue
            self._handle(msg)
        if self.state == "radio" and self._radio_matched():
            self.state = "running"
            self._reply(p.step_of(self.agent, p.READY, None, ()))
        return self.state == "finished"

    def run(self, timeout_s: float = 60.0) -> int:
        """Serve the world until it says the run is over; returns the ticks served."""
        heard = time.monotonic()
        served = self.ticks
        while not self.poll():
            if self.ticks != served or self.state == "radio":
                heard, served = time.monotonic(), self.ticks
            if time.monotonic() - heard > timeout_s:
                what = "radio neighbours not found" if self.state == "radio" else "no word"
                raise TimeoutError(f"{self.name}: {what} from the world or the team")
            self.transport.wait(0.05)
        return self.ticks

    def _handle(self, msg: p.Sensors) -> None:
        agent, net, sim = self.agent, self.net, self.sim
        if msg.initial:
            agent.init_navigation(msg.readings)
            self.state = "radio"
            return
        if msg.finish:
            self._report(msg.time)
            self.state = "finished"
            return
        k, t = msg.tick, msg.time
        ctx = TickContext(k, t, sim.dt, net)
        if not self.plans_here and isinstance(self.follower, ReportedPlanner):
            self.follower.first_sight_t = msg.first_sight  # faults are timed from it
        self._await_radio(msg.radio_expected)
        taken: list[tuple[str, bytes]] = []
        sharing = agent.path_sharing
        for src, dst, data in net.deliver(t):
            message = sim.decoded(src, dst, data, t)
            if message is None:
                continue
            if sharing is not None and isinstance(message, PathUpdate):
                if message.seq > sharing.seen_seq:  # new to it: the world's copy takes it too
                    taken.append((src, data))
            sim.by_name[dst].receive(message, src, ctx)
        if self.plans_here:
            self._plan(ctx, msg.frames)
        sent = len(agent.broadcast_times)
        command = None
        if msg.available:
            if self.coordinated and k % sim.coord_period == 0:
                agent.coordinate(ctx)
            agent.take(msg.readings)
            command = agent.control(k, t)
        if k % sim.record_period == 0:
            self._show(t)
        own = net.topics_of(self.name)
        published = tuple(net.published.get(topic, 0) for topic in own)
        step = p.step_of(agent, k, command, agent.broadcast_times[sent:], published)  # type: ignore[arg-type]
        step.path_updates = tuple(taken)
        self._reply(step)
        self.ticks += 1

    def _plan(self, ctx: TickContext, frames: int, timeout_s: float = 10.0) -> None:
        """The frames due at the planner this tick (lock-step: all the world has sent so far),
        each handled as in one process; a report on each to the world."""
        deadline = time.monotonic() + timeout_s
        while self._frames_taken < frames:
            for payload in self.frames.take():
                try:
                    frame = camera.decode_frame(payload)
                except MessageError as exc:
                    self.rejected += 1
                    log.debug("%s: camera frame dropped (%s)", self.name, exc)
                    continue
                self._frames_taken += 1
                self._frame_queue.append(frame)
            if self._frames_taken >= frames:
                break
            if time.monotonic() > deadline:
                log.warning(
                    "%s: %d camera frames never came", self.name, frames - self._frames_taken
                )
                self._frames_taken = frames
                break
            self.transport.wait(0.01)
        due = [f for f in self._frame_queue if f.tick <= ctx.k]
        self._frame_queue = [f for f in self._frame_queue if f.tick > ctx.k]
        for frame in due:
            self._handle_frame(frame, ctx)

    def _handle_frame(self, frame: camera.Frame, ctx: TickContext) -> None:
        """``EncirclingMission._handle_frame``'s onboard half: the follower plans with its own
        position estimate and the world's AHRS reading."""
        drone: Any = self.agent
        follower = self.follower
        assert isinstance(follower, BoundaryFollower)
        drone.keep_pose_log = frame.late
        drone.attitude_reading = frame.attitude
        stamp = frame.stamp if frame.late else None
        try:
            if isinstance(frame.content, np.ndarray):
                outcome = follower.on_frame(frame.content, ctx.t, ctx.network, stamp)
            else:
                outcome = follower.on_detection(frame.content, ctx.t, ctx.network, 0.0, stamp)
        finally:
            drone.attitude_reading = None
        report = camera.encode_plan(ctx.k, frame.seq, ctx.t, outcome, follower)
        self.transport.publish(topic_name(self.name, "plan"), camera.PLAN, report)

    def _show(self, t: float) -> None:
        """The vehicle's estimate (Odometry) and, when it changed, its path, for rviz2."""
        agent: Any = self.agent  # a vessel's or a drone's readings
        name = self.name
        if agent.kind == "asv":
            x, y = agent.estimated_xy()
            yaw = float(agent.heading)
            odom = telemetry.odometry(t, name, (x, y, 0.0), yaw, (*agent.dvl, 0.0))
        else:
            yaw = float(agent.command[1])  # the attitude loop's yaw (the law's command)
            c, s = math.cos(yaw), math.sin(yaw)
            vx, vy, vz = (float(v) for v in agent.nav.velocity)
            body = (c * vx + s * vy, -s * vx + c * vy, vz)
            odom = telemetry.odometry(t, name, agent.nav.position, yaw, body)
        self.transport.publish(topic_name(name, "odom"), telemetry.ODOMETRY, odom)
        if agent.path is not self._shown_path:
            self._shown_path = agent.path
            shown = telemetry.path(t, telemetry.path_points(agent.path))
            self.transport.publish(topic_name(name, "path"), telemetry.PATH, shown, durable=True)

    def _await_radio(self, expected: tuple[int, ...], timeout_s: float = 10.0) -> None:
        """Lock-step: take every sample the neighbours had published before this tick (the
        world counts them from their answers), so that what is delivered does not depend on
        how fast the transport is."""
        topics = [t for other in self.neighbours for t in self.net.topics_of(other)]
        want = dict(zip(topics, expected, strict=False))
        deadline = time.monotonic() + timeout_s
        while True:
            self.net.pump()
            missing = [t for t, n in want.items() if self.net.taken_on.get(t, 0) < n]
            if not missing:
                return
            if time.monotonic() > deadline:
                log.warning("%s: samples on %s never came", self.name, ", ".join(missing))
                return
            self.transport.wait(0.01)

    def _report(self, t: float) -> None:
        links = {
            f"{src}->{dst}": vars(link.stats).copy()
            for (src, dst), link in self.net.links.items()
            if dst == self.name
        }
        rejected = sum(self.net.rejected.values()) + self.rejected
        sharing = self.agent.path_sharing
        counts = (0, 0, 0)
        if sharing is not None:
            counts = (sharing.messages_sent, sharing.bytes_sent, sharing.gaps)
        report = p.Report(self.name, links, rejected, *counts)
        self.transport.publish(
            topic_name(self.name, "report"), p.REPORT, p.encode_report(report, t)
        )
        self.transport.flush()
