"""The team's messages as ROS 2 types, their checks, and the radio over a transport.

The codec is checked against two independent serialisers: rosbags decodes what the project
sends as the ROS 2 type it claims, field by field, and Cyclone's IDL classes (built from the
same definitions) serialise the same message to the same bytes. The radio over a transport
must deliver what the in-memory bus delivers (same links, same losses, same order).
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest

from encircle.coordination.messages import ClosedPathUpdate, GammaBroadcast, PathUpdate
from encircle.coordination.network import LinkConfig, Network
from encircle.errors import MessageError

pytest.importorskip("rosbags")

from encircle.transport.base import LoopbackTransport
from encircle.transport.radio import TransportNetwork
from encircle.transport.ros_types import (
    PACKAGE_DIR,
    ROS_TYPES,
    dds_type_name,
    from_cdr,
    to_cdr,
    topic_name,
    type_hash,
    typestore,
)

GAMMA = GammaBroadcast(2, 12.34, 7.25, 3, (0.05, -0.02), (10.5, -3.25))
PATH = PathUpdate(0, 5.5, 9, 14, np.arange(14.0).reshape(7, 2) * 1.5, (3.5, 0.8), (0.01, 0.02))
CLOSED = ClosedPathUpdate(0, 8.0, 4, np.column_stack([np.cos(range(6)), np.sin(range(6))]))


def _f32(x: float) -> float:
    return float(np.float32(x))


def test_rosbags_decodes_each_message_as_the_type_it_claims():
    store = typestore()
    ros_type, raw = to_cdr(GAMMA, [0, 1])
    assert ros_type == "encircle_msgs/msg/GammaBroadcast"
    assert raw[:4] == b"\x00\x01\x00\x00"  # plain CDR, little-endian: what ROS 2 writes
    ros = store.deserialize_cdr(raw, ros_type)
    assert (ros.header.stamp.sec, ros.header.stamp.nanosec) == (12, 340_000_000)
    assert ros.header.frame_id == "map"
    assert (ros.sender, list(ros.recipients), ros.send_time) == (2, [0, 1], 12.34)
    assert (ros.gamma, ros.epoch) == (7.25, 3)
    assert list(ros.current) == [_f32(0.05), _f32(-0.02)]
    assert list(ros.position) == [10.5, -3.25]

    ros_type, raw = to_cdr(PATH, [1], transmit_time=6.0)  # a relay's copy
    ros = store.deserialize_cdr(raw, ros_type)
    assert (ros.seq, ros.gamma_s, ros.has_rebase) == (9, 14, True)
    assert (ros.rebase_old_gamma, ros.rebase_scale) == (3.5, 0.8)
    assert (ros.send_time, ros.transmit_time, ros.header.stamp.sec) == (5.5, 6.0, 6)
    np.testing.assert_array_equal(ros.control_points, PATH.control_points.reshape(-1))

    ros_type, raw = to_cdr(CLOSED, [1, 2])
    ros = store.deserialize_cdr(raw, ros_type)
    assert ros.epoch == 4 and all(math.isnan(d) for d in ros.drift)
    np.testing.assert_array_equal(ros.control_points, CLOSED.control_points.reshape(-1))


def test_round_trip_gives_what_the_in_memory_bus_gives():
    """What a receiver gets over the transport is exactly what the bus's bytes give (the
    single-precision fields rounded as the bus rounds them)."""
    from encircle.coordination.messages import decode

    for message in (GAMMA, PATH, CLOSED):
        ros_type, raw = to_cdr(message, [3])
        back, recipients, sent = from_cdr(ros_type, raw)
        assert recipients == (3,) and sent == message.send_time
        assert back.encode() == decode(message.encode()).encode()


def test_cyclone_idl_classes_serialise_to_the_same_bytes():
    """Cyclone's own serialiser, given the classes built from the .msg definitions, writes the
    bytes rosbags writes: the DDS type and the ROS type are one definition."""
    pytest.importorskip("cyclonedds")
    from encircle.transport.cyclone import idl_struct

    store = typestore()
    for message in (GAMMA, PATH, CLOSED):
        ros_type, raw = to_cdr(message, [0, 5])
        cls = idl_struct(ros_type)
        assert cls.__idl_typename__ == dds_type_name(ros_type)
        ros = store.deserialize_cdr(raw, ros_type)

        def convert(value, kind):
            fields = getattr(kind, "__annotations__", None)
            if value.__class__.__name__.endswith(("Header", "Time")) and fields:
                names = list(fields)
                return kind(*(convert(getattr(value, n), fields[n]) for n in names))
            if isinstance(value, np.ndarray):
                return value.tolist()
            return value

        sample = cls(
            **{
                name: convert(getattr(ros, name), kind)
                for name, kind in cls.__annotations__.items()
            }
        )
        assert sample.serialize() == raw.ljust((len(raw) + 3) & ~3, b"\0")


def test_names_and_hashes():
    assert dds_type_name("encircle_msgs/msg/PathUpdate") == "encircle_msgs::msg::dds_::PathUpdate_"
    assert topic_name("medusa1", "gamma") == "rt/medusa1/gamma"
    hashes = {name: type_hash(name) for name, _ in ROS_TYPES.values()}
    assert all(h.startswith("RIHS01_") and len(h) == 7 + 64 for h in hashes.values())
    assert len(set(hashes.values())) == 3
    assert {p.stem for p in (PACKAGE_DIR / "msg").glob("*.msg")} >= {
        name.rsplit("/", 1)[1] for name, _ in ROS_TYPES.values()
    }


def test_every_truncation_and_random_payload_is_refused():
    rng = np.random.default_rng(5)
    for message in (GAMMA, PATH, CLOSED):
        ros_type, raw = to_cdr(message, [1])
        for n in range(len(raw)):
            with pytest.raises(MessageError):
                from_cdr(ros_type, raw[:n])
        with pytest.raises(MessageError):
            from_cdr(ros_type, raw + b"\0" * 4)  # more than DDS's padding
        from_cdr(ros_type, raw.ljust((len(raw) + 3) & ~3, b"\0"))  # DDS's padding is fine
        for _ in range(300):
            junk = rng.bytes(int(rng.integers(0, 400)))
            with pytest.raises(MessageError):
                from_cdr(ros_type, junk)
    with pytest.raises(MessageError, match="unknown"):
        from_cdr("std_msgs/msg/String", to_cdr(GAMMA, [])[1])


@pytest.mark.parametrize(
    "bad",
    [
        GammaBroadcast(0, 1.0, math.nan),
        GammaBroadcast(0, math.inf, 1.0),
        PathUpdate(0, 1.0, 1, 0, np.array([[0.0, math.nan]] * 4)),
        PathUpdate(0, 1.0, 1, 0, np.zeros((5000, 2))),
        PathUpdate(0, 1.0, 1, 0, np.zeros((4, 2)), (math.nan, 1.0)),
        ClosedPathUpdate(0, 1.0, 1, np.zeros((3, 2))),
    ],
)
def test_valid_cdr_with_bad_values_is_refused(bad):
    ros_type, raw = to_cdr(bad, [1])
    with pytest.raises(MessageError):
        from_cdr(ros_type, raw)


def test_odd_coordinates_are_refused():
    store = typestore()
    ros_type, raw = to_cdr(PATH, [1])
    ros = store.deserialize_cdr(raw, ros_type)
    ros.control_points = ros.control_points[:-1]
    with pytest.raises(MessageError, match="coordinates"):
        from_cdr(ros_type, bytes(store.serialize_cdr(ros, ros_type)))


def _traffic(network, names, rng, steps=400, dt=0.01):
    """Random sends and relays on a line of vehicles; returns what was delivered, when."""
    delivered = []
    for k in range(steps):
        t = k * dt
        for src, dst, data in network.deliver(t):
            delivered.append((round(t, 6), src, dst, data))
        src = names[int(rng.integers(len(names)))]
        if rng.random() < 0.5:
            msg = GammaBroadcast(names.index(src), t, float(rng.random()), 0, (0.1, 0.0))
            network.broadcast(src, msg.encode(), t)
        elif rng.random() < 0.3:
            pts = rng.normal(size=(5, 2))
            msg = PathUpdate(0, t - 0.05, k, 3, pts)  # a relay: sent earlier, by the drone
            network.multicast(src, network.neighbours(src)[:1], msg.encode(), t)
    return delivered


def test_radio_over_a_transport_delivers_what_the_bus_delivers():
    names = ["drone", "a", "b", "c"]
    config = LinkConfig(latency_s=0.03, jitter_s=0.02, loss=0.2, burst_enter=0.1)
    runs = []
    for over_transport in (False, True):
        rng = np.random.default_rng(11)
        if over_transport:
            ids = {n: i for i, n in enumerate(names)}
            net = TransportNetwork(rng, LoopbackTransport(), ids)
        else:
            net = Network(rng)
        for a, b in itertools.pairwise(names):
            net.connect(a, b, config)
        runs.append((_traffic(net, names, np.random.default_rng(3)), net.stats()))
    (memory, stats_m), (transport, stats_t) = runs
    assert len(memory) > 100
    assert memory == transport
    assert stats_m == stats_t


def test_radio_counts_what_fails_the_checks_and_goes_on():
    ids = {"drone": 0, "a": 1}
    bus = LoopbackTransport()
    net = TransportNetwork(np.random.default_rng(0), bus, ids, local=["a"])
    net.connect("drone", "a", LinkConfig(latency_s=0.0))
    ros_type, raw = to_cdr(GAMMA, [1])  # claims sender 2 on the drone's topic: spoofed
    bus.publish("rt/drone/gamma", ros_type, raw)
    bus.publish("rt/drone/gamma", ros_type, raw[:20])
    good_type, good = to_cdr(GammaBroadcast(0, 0.0, 1.5), [1])
    bus.publish("rt/drone/gamma", good_type, good)
    out = net.deliver(0.01)
    assert net.rejected == {"rt/drone/gamma": 2}
    assert [(s, d) for s, d, _ in out] == [("drone", "a")]


class _InFlightLoopback(LoopbackTransport):
    """A loopback whose payloads reach the subscriptions ``delay_s`` of wall time after they
    were published, as a DDS sample is in flight for a moment."""

    def __init__(self, delay_s: float) -> None:
        super().__init__()
        self.delay_s = delay_s
        self._pending: list[tuple[float, str, str, bytes, bool]] = []

    def publish(self, topic: str, ros_type: str, payload: bytes, durable: bool = False) -> None:
        self._pending.append((time.monotonic() + self.delay_s, topic, ros_type, payload, durable))

    def subscribe(self, topic: str, ros_type: str, durable: bool = False):
        queue = super().subscribe(topic, ros_type, durable)
        take = queue.take

        def landed() -> list[bytes]:
            now, still = time.monotonic(), []
            for item in self._pending:
                if item[0] <= now:
                    LoopbackTransport.publish(self, *item[1:])
                else:
                    still.append(item)
            self._pending = still
            return take()

        queue.take = landed  # type: ignore[method-assign]
        return queue


def test_closing_the_radio_counts_the_messages_still_in_flight():
    """A broadcast of the run's last tick, still in flight when the run ends: a link counts a
    message as sent when the receiver takes it, so closing waits for it, and the counts are
    those of the same traffic in memory (before: 0 sent over the transport against 1; over
    DDS, encircle-team under constrain sent 3638 messages against 3644)."""
    ids = {"a": 0, "b": 1}
    counts = []
    for net in (
        Network(np.random.default_rng(5)),
        TransportNetwork(np.random.default_rng(5), _InFlightLoopback(0.05), ids),
    ):
        net.connect("a", "b", LinkConfig(latency_s=0.1))
        net.broadcast("a", GammaBroadcast(0, 99.9, 4.0).encode(), 99.9)
        net.close()
        counts.append((net.stats()["a->b"].sent, net.stats()["a->b"].bytes_sent))
    assert counts[0] == (1, len(GammaBroadcast(0, 99.9, 4.0).encode()))
    assert counts[1] == counts[0]


# -- the world and the onboard stacks, split over an in-memory transport ----------------------
def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def _in_one_and_split(sc):
    """The scenario's metrics in one process, and split into the world and one onboard stack
    per vehicle over an in-memory transport; with the world and the stacks."""
    from encircle.analysis.metrics import mission_metrics
    from encircle.distributed.agent import OnboardProcess
    from encircle.distributed.world import WorldSimulation
    from encircle.sim.engine import Simulation

    reference = mission_metrics(Simulation(sc).run(), 1.0)
    bus = LoopbackTransport(depth=1000)
    world = WorldSimulation(sc, bus)
    onboard = [OnboardProcess(sc, v.name, bus) for v in sc.vehicles]
    world.idle = lambda: [o.poll() for o in onboard]
    world.connect_agents(10.0)
    return reference, mission_metrics(world.run(), 1.0), world, onboard


#: wall-clock figures, which no two runs share
_TIMINGS = ("wall_time_s", "real_time_factor", "timing_s.", "planner.latency_ms.")
_TIMINGS += ("planner.detection_ms.", "planner.render_ms.", "planner.offset_build_ms.")


@pytest.mark.parametrize(
    ("scenario", "duration", "faults", "sets"),
    [
        ("paper-lawnmower-quad-2asv", 40.0, ["lossy-30-bursty"], []),
        ("paper-lawnmower-quad-2asv", 40.0, ["dropout", "gnss-outage-10s"], []),
        ("paper-lawnmower-2asv", 40.0, ["slow-radio"], []),
        # the drone's camera frames (images) and plans cross too; first sight at 26 s
        ("paper-encircle", 45.0, [], []),
        # the geometric detection instead of an image, and the faults timed from first sight
        (
            "paper-encircle",
            90.0,
            ["detection-dropout-20s", "lossy-30-bursty"],
            ["vehicles.0.camera.render.mode=geometry"],
        ),
        # the drone changes altitude (the plan reports carry its decisions); first sight 16 s
        ("encircle-dynamic-altitude", 120.0, [], ["vehicles.0.camera.render.mode=geometry"]),
    ],
)
def test_the_team_split_into_processes_runs_as_in_one(scenario, duration, faults, sets):
    """The world and one onboard stack per vehicle, each with its own objects, exchanging
    only messages (sensor readings, commands, the radio; camera frames and plan reports) over
    an in-memory transport: the same metrics as the run in one process, faults included."""
    from encircle.config.loading import load_scenario

    sc = load_scenario(scenario, sets, duration_s=duration, faults=faults)
    reference, split, world, onboard = _in_one_and_split(sc)
    ticks = round(duration * sc.simulation.physics_hz)
    assert all(o.state == "finished" and o.ticks == ticks for o in onboard)
    a, b = _flat(reference), _flat(split)
    assert len(a) > 70
    same = {k for k in a if k.startswith(_TIMINGS) or a[k] == b.get(k)}
    assert {k: (a[k], b.get(k)) for k in set(a) - same} == {}
    if sc.mission.kind == "encircle":  # it planned: the frames reached the drone's planner
        assert 10.0 < a["encircling.boundary_detected_at_s"] < 30.0  # 26.1, 24.1, 16.1 s seen
        link = world._camera
        assert link.sent == link.taken == duration * sc.planner.rate_hz  # one a second
        assert world.rejected == 0
    if scenario == "encircle-dynamic-altitude":  # it moved (24.8-34.9 m in 150 s, measured)
        z = b["encircling.drone_altitude_m.min"], b["encircling.drone_altitude_m.max"]
        assert z[0] < 28.0 or z[1] > 32.0


def test_a_tilting_camera_split_into_processes_runs_as_in_one(monkeypatch):
    """The drone's process decides the camera's tilt; the world takes each frame with the
    tilt its plan report carried (here forced: 15 deg down from first sight, 45 from 40 s)."""
    from encircle.config.loading import load_scenario
    from encircle.planning.gimbal import GimbalGovernor

    monkeypatch.setattr(
        GimbalGovernor,
        "decide",
        lambda self, t, in_view, pts, pose, lost_since=None: -15.0 if t < 40 else -45.0,
    )
    sets = ["vehicles.0.camera.render.mode=geometry", "vehicles.0.camera.gimbal.mode=tilt"]
    sc = load_scenario("encircle-dynamic-altitude", sets, duration_s=75.0)
    reference, split, _, _ = _in_one_and_split(sc)
    a, b = _flat(reference), _flat(split)
    same = {k for k in a if k.startswith(_TIMINGS) or a[k] == b.get(k)}
    assert {k: (a[k], b.get(k)) for k in set(a) - same} == {}
    first = a["encircling.boundary_detected_at_s"]
    assert a["encircling.camera_tilt_deg.min"] == -45.0
    assert a["encircling.camera_tilt_deg.tilted_s"] == pytest.approx(75.0 - first, abs=1.5)


def test_faults_timed_from_first_sight_act_alike_split(tmp_path):
    """A link cut and a GNSS outage timed from the drone's first sight: the link's end is in
    the vessel's process (which learns first sight from the world's readings), the outage in
    the world's; the same metrics as in one process, and the cut cut."""
    from encircle.config.loading import load_scenario

    faults = tmp_path / "faults.yaml"
    faults.write_text(
        "- {kind: partition, between: [drone, vessel], after: first_sight, start_s: 5,"
        " duration_s: 10}\n"
        "- {kind: gnss_outage, vehicle: vessel, after: first_sight, start_s: 8, duration_s: 6}\n"
    )
    sets = ["vehicles.0.camera.render.mode=geometry"]
    sc = load_scenario("paper-encircle", sets, duration_s=60.0, faults=[str(faults)])
    reference, split, _, _ = _in_one_and_split(sc)
    a, b = _flat(reference), _flat(split)
    assert {k: (a[k], b.get(k)) for k in a if not k.startswith(_TIMINGS) and a[k] != b.get(k)} == {}
    cut = next(f for f in reference["faults"]["injected"] if f["kind"] == "partition")
    assert cut["start_s"] == pytest.approx(a["encircling.boundary_detected_at_s"] + 5.0)
    # no loss but the cut's on these links: 11 and 19 messages measured
    assert 8 <= b["coordination.links.iris->medusa.dropped_loss"] <= 14
    assert 15 <= b["coordination.links.medusa->iris.dropped_loss"] <= 23
    assert b["faults.effects.gnss_fixes_withheld"] == 60  # 6 s at 10 Hz


def test_world_and_vehicle_messages_are_checked():
    from encircle.distributed import protocol as p

    readings = {"fix": np.array([1.0, 2.0]), "dvl": np.array([0.5, 0.0]), "heading": 0.3}
    raw = p.encode_sensors(p.Sensors(7, 0.07, readings, radio_expected=(1, 0, 0)))
    back = p.decode_sensors(raw, "asv")
    assert (back.tick, back.time, back.radio_expected) == (7, 0.07, (1, 0, 0))
    np.testing.assert_array_equal(back.readings["fix"], readings["fix"])
    assert back.readings["heading"] == 0.3
    with pytest.raises(MessageError, match="fix has 2 values"):
        p.decode_sensors(raw, "quadrotor")  # a drone's fix has 3
    withheld = p.decode_sensors(p.encode_sensors(p.Sensors(1, 0.01, {"fix": None})), "quadrotor")
    assert withheld.readings == {"fix": None}
    step = p.Step(7, (0.5, 0.01), 1.0, 0.1, 0.08, 0.0, 0.0, 0.0, (0.5, 0.01), (0.01, 0.02))
    assert p.decode_step(p.encode_step(step), "asv") == step
    rng = np.random.default_rng(2)
    for payload in (raw, p.encode_step(step)):
        for n in range(len(payload)):
            with pytest.raises(MessageError):
                p.decode_sensors(payload[:n], "asv")
            with pytest.raises(MessageError):
                p.decode_step(payload[:n], "asv")
    for _ in range(200):
        junk = rng.bytes(int(rng.integers(0, 300)))
        with pytest.raises(MessageError):
            p.decode_step(junk, "quadrotor")
    bad = p.Step(7, (math.nan, 0.0), estimate=(0.0, 0.0))
    with pytest.raises(MessageError, match="finite"):
        p.decode_step(p.encode_step(bad), "asv")


def test_camera_frames_and_plan_reports_are_checked():
    """The encircling mission's two messages: round trips (image and geometric detection),
    every truncation and random bytes refused, and valid CDR with bad values refused."""
    from encircle.distributed import camera
    from encircle.perception.detection import Detection

    rng = np.random.default_rng(5)
    image = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    frame = camera.Frame(300, 4, 2.99, True, 3.01, (0.01, -0.02, 1.5), image)
    back = camera.decode_frame(camera.encode_frame(frame))
    np.testing.assert_array_equal(back.content, image)
    assert (back.tick, back.seq, back.taken, back.late, back.stamp, back.attitude) == (
        300,
        4,
        2.99,
        True,
        3.01,
        (0.01, -0.02, 1.5),
    )
    seen = Detection(rng.uniform(0, 600, (30, 2)), np.array([320.5, 240.25]), 1234, 2)
    geometric = camera.decode_frame(
        camera.encode_frame(camera.Frame(1, 1, 0, 0, 0, (0, 0, 0), seen))
    )
    np.testing.assert_array_equal(geometric.content.pixels, seen.pixels)
    np.testing.assert_array_equal(geometric.content.region_centroid, seen.region_centroid)
    assert (geometric.content.region_area_px, geometric.content.regions) == (1234, 2)
    good = camera.encode_frame(camera.Frame(1, 1, 0, 0, 0, (0, 0, 0), image[:4, :4]))
    for n in range(len(good)):
        with pytest.raises(MessageError):
            camera.decode_frame(good[:n])
    for _ in range(100):
        with pytest.raises(MessageError):
            camera.decode_frame(rng.bytes(int(rng.integers(0, 400))))
    store = typestore()
    msg = store.deserialize_cdr(good, camera.FRAME)
    for change, says in [
        (lambda m: setattr(m.image, "encoding", "rgba16"), "encoding"),
        (lambda m: setattr(m.image, "step", 13), "4 x 4 with step 13"),
        (lambda m: setattr(m.image, "height", 5), "48 bytes, not 60"),
        (lambda m: setattr(m, "attitude", np.array([0.0, np.nan, 0.0])), "finite"),
        (lambda m: setattr(m, "geometric", True) or setattr(m, "pixels", np.ones(3)), "pairs"),
    ]:
        bad = store.deserialize_cdr(good, camera.FRAME)
        change(bad)
        with pytest.raises(MessageError, match=says):
            camera.decode_frame(bytes(store.serialize_cdr(bad, camera.FRAME)))
    assert msg.image.encoding == "bgr8"


def _a_plan_report() -> bytes:
    """A plan report from the drone of a short paper-encircle run (after first sight)."""
    from types import SimpleNamespace

    from encircle.distributed import camera
    from encircle.geometry.paths import BSplinePath
    from encircle.missions.boundary_follower import PlanOutcome
    from encircle.perception.detection import Detection
    from encircle.planning.growing import GrowingSpline
    from encircle.planning.planner import PlanResult

    points = np.column_stack((np.arange(8.0), np.sin(np.arange(8.0))))
    result = PlanResult(
        BSplinePath(points, 3), "updated", 5, points=points, ordered=points[:5], fit_rms_m=0.1
    )
    outcome = PlanOutcome(Detection(np.ones((6, 2)), None, 0), result, True, 3.0, 9.0, "boundary")
    outcome.gimbal_tilt_deg = -30.0
    follower = SimpleNamespace(
        planner=SimpleNamespace(spline=GrowingSpline(points[2:], 5)),
        drone=SimpleNamespace(rebases=[(1.5, 5.0, 0.8)]),
        lost_episodes=[(10.0, 12.5)],
        first_sight_t=26.1,
        lost_since=None,
        continuations=2,
        area=SimpleNamespace(offset=np.array([0.3, -0.1])),
    )
    return camera.encode_plan(2700, 27, 27.0, outcome, follower)


def test_plan_reports_carry_what_the_records_need_and_are_checked():
    from encircle.distributed import camera

    raw = _a_plan_report()
    plan = camera.decode_plan(raw)
    assert (plan.tick, plan.seq, plan.first_sight, plan.lost_since) == (2700, 27, 26.1, None)
    assert plan.rebase == (1.5, 5.0, 0.8) and plan.lost_episodes == [(10.0, 12.5)]
    assert plan.continuations == 2 and plan.outcome.kind == "boundary" and plan.outcome.first
    path = plan.outcome.result.path
    assert path.gamma_min == 3.0 and path.control_points.shape == (8, 2)
    assert plan.spline.gamma_offset == 5 and len(plan.spline.control_points) == 6
    np.testing.assert_array_equal(plan.area_offset, [0.3, -0.1])
    assert plan.outcome.gimbal_tilt_deg == -30.0 and plan.outcome.altitude_target is None
    for n in range(len(raw)):
        with pytest.raises(MessageError):
            camera.decode_plan(raw[:n])
    store = typestore()
    for change, says in [
        (lambda m: setattr(m, "kind", "sideways"), "kind"),
        (lambda m: setattr(m, "path_points", np.ones(6)), "at least 4"),
        (lambda m: setattr(m, "rebase", np.ones(2)), "rebase"),
        (lambda m: setattr(m, "lost_episodes", np.array([1.0, np.inf])), "lost_episodes"),
        (lambda m: setattr(m, "first_sight", np.inf), "first_sight"),
        (lambda m: setattr(m, "planner_ms", -1.0), "timings"),
        (lambda m: setattr(m, "fit_rms_m", np.inf), "fit_rms_m"),
        (lambda m: setattr(m, "gimbal_tilt_deg", -120.0), "expected -90 to 0"),
        (lambda m: setattr(m, "gimbal_tilt_deg", -np.inf), "gimbal_tilt_deg"),
    ]:
        bad = store.deserialize_cdr(raw, camera.PLAN)
        change(bad)
        with pytest.raises(MessageError, match=says):
            camera.decode_plan(bytes(store.serialize_cdr(bad, camera.PLAN)))
