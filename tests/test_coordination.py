"""Graphs, messages, the network bus and event-triggered consensus (eqs. 39-48, Algorithm 1)."""

import math

import numpy as np
import pytest

from encircle.coordination.event_triggered import ETCGains, EventTriggeredCoordinator
from encircle.coordination.graph import CommunicationGraph, GraphError
from encircle.coordination.messages import GammaBroadcast, MessageError, PathUpdate, decode
from encircle.coordination.network import LinkConfig, Network

NAMES = [f"v{i}" for i in range(8)]


@pytest.mark.parametrize("kind", ["line", "ring", "complete"])
@pytest.mark.parametrize("n", [2, 3, 5, 8])
def test_laplacian_properties(kind, n):
    g = getattr(CommunicationGraph, kind)(NAMES[:n])
    lap = g.laplacian
    np.testing.assert_allclose(lap, lap.T)
    np.testing.assert_allclose(lap @ np.ones(n), 0.0, atol=1e-12)
    eig = np.sort(np.linalg.eigvalsh(lap))
    assert abs(eig[0]) < 1e-12 and eig[1] > 1e-9  # connected: a single zero eigenvalue
    expected_edges = {"line": n - 1, "ring": n if n > 2 else 1, "complete": n * (n - 1) // 2}
    assert len(g.edges) == expected_edges[kind]


def test_graph_refuses_bad_topologies():
    with pytest.raises(GraphError, match="not connected"):
        CommunicationGraph(["a", "b", "c"], [("a", "b")])
    with pytest.raises(GraphError, match="not symmetric"):
        CommunicationGraph(["a", "b"], [("a", "b", 1.0), ("b", "a", 2.0)])
    with pytest.raises(GraphError, match="unknown vehicle 'z'"):
        CommunicationGraph(["a", "b"], [("a", "z")])
    with pytest.raises(GraphError, match="itself"):
        CommunicationGraph(["a", "b"], [("a", "a"), ("a", "b")])
    g = CommunicationGraph(["a", "b", "c"], [("a", "b", 2.0), ("b", "c")])
    assert g.neighbours("b") == {"a": 2.0, "c": 1.0}


def test_messages_round_trip_compactly():
    msg = GammaBroadcast(3, 12.5, 1.23456789)
    data = msg.encode()
    assert len(data) == 36  # 11 of header, 8 + 1 + 4 x 4 of body
    back = decode(data)
    assert (back.sender, back.send_time, back.gamma) == (3, 12.5, 1.23456789)
    assert math.isnan(back.current[0]) and math.isnan(back.position[1])
    placed = decode(GammaBroadcast(3, 12.5, 1.0, 2, (0.25, -0.5), (1234.5, -87.25)).encode())
    assert placed.epoch == 2 and placed.current == (0.25, -0.5)
    assert placed.position == (1234.5, -87.25)  # exact in float32
    pts = np.array([[1.0, 2.0], [3.5, -4.25], [1000.0, 2000.0]])
    path = decode(PathUpdate(0, 4.0, 5, 17, pts).encode())
    assert path.gamma_s == 17 and path.send_time == 4.0 and path.seq == 5 and path.rebase is None
    np.testing.assert_array_equal(path.control_points, pts)
    first = decode(PathUpdate(0, 4.0, 1, 0, pts, rebase=(2.5, 15.0)).encode())
    assert first.rebase == (2.5, 15.0)
    for bad in (b"", b"\x01\x00", GammaBroadcast(1, 0.0, 1.0).encode()[:-1], b"\x09" + bytes(18)):
        with pytest.raises(MessageError):
            decode(bad)


def test_network_latency_loss_rate_and_counters():
    net = Network(np.random.default_rng(0))
    net.connect("a", "b", LinkConfig(latency_s=0.2, loss=0.3))
    ok = [net.send("a", "b", bytes(10), t=0.01 * k) for k in range(2000)]
    assert net.deliver(0.19) == []  # nothing arrives before the latency
    arrived = net.deliver(100.0)
    st = net.stats()["a->b"]
    assert st.sent == 2000 and st.delivered == len(arrived) == sum(ok)
    assert 0.26 < st.dropped_loss / st.sent < 0.34
    assert st.bytes_sent == 20000
    limited = Network(np.random.default_rng(0))
    limited.connect("a", "b", LinkConfig(latency_s=0.0, max_rate_hz=5.0))
    sent = [limited.send("a", "b", b"x", t=0.1 * k) for k in range(50)]
    assert sum(sent) == 25 and limited.stats()["a->b"].dropped_rate == 25


def test_bursty_loss_comes_in_runs():
    def runs(config):
        net = Network(np.random.default_rng(1))
        net.connect("a", "b", config)
        ok = np.array([net.send("a", "b", b"x", t=float(k)) for k in range(20000)])
        lost = ~ok
        starts = np.flatnonzero(lost[1:] & ~lost[:-1])
        return lost.mean(), lost.sum() / max(len(starts), 1)

    rate_ind, run_ind = runs(LinkConfig(loss=0.2))
    rate_burst, run_burst = runs(LinkConfig(burst_enter=0.06, burst_exit=0.25, burst_loss=1.0))
    assert abs(rate_ind - 0.2) < 0.02 and abs(rate_burst - 0.19) < 0.03
    assert run_burst > 2.5 * run_ind  # same loss, longer outages


def _consensus(graph, seconds=40.0, dt=0.02, rate_hz=10.0, v_l=0.01, loss=0.0, seed=0):
    """Single-integrator virtual targets (Assumption 1, eq. 39) coordinated by Algorithm 1.

    One gamma unit is 50 m of path (|C'| = 50) and V = 0.5 m/s; the vehicles start up to 5 m
    apart."""
    rng = np.random.default_rng(seed)
    names = graph.names
    gamma = {n: float(rng.uniform(-0.1, 0.1)) for n in names}
    net = Network(np.random.default_rng(seed))
    for a, b, _ in graph.edges:
        net.connect(a, b, LinkConfig(latency_s=0.0, loss=loss))

    def profile(g):
        return v_l, 0.0

    gains = ETCGains(k_eps=0.3, threshold_scale_m=50.0)  # c = 0.001 gamma = 5 cm here
    coords = {
        n: EventTriggeredCoordinator(graph.neighbours(n), profile, lambda g: 50.0, gains)
        for n in names
    }
    times = {n: [] for n in names}
    v = {n: 0.0 for n in names}
    period = round(1.0 / (rate_hz * dt))
    for k in range(round(seconds / dt)):
        t = k * dt
        for src, dst, data in net.deliver(t):
            msg = decode(data)
            coords[dst].on_message(src, msg.gamma, msg.send_time, t)
        if k % period == 0:
            for n in names:
                out = coords[n].step(t, gamma[n], v_l + v[n])
                v[n] = out.v_coord
                if out.broadcast:
                    net.broadcast(n, GammaBroadcast(0, t, gamma[n]).encode(), t)
                    times[n].append(t)
        for n in names:
            gamma[n] += dt * (v_l + v[n])
    g = np.array([gamma[n] for n in names])
    return g, graph.laplacian @ g, times


@pytest.mark.parametrize("kind", ["line", "ring", "complete"])
@pytest.mark.parametrize("n", [2, 3, 4, 6, 8])
def test_event_triggered_consensus_on_graphs(kind, n):
    graph = getattr(CommunicationGraph, kind)(NAMES[:n])
    lambda2 = np.sort(np.linalg.eigvalsh(graph.laplacian))[1]
    seconds = max(40.0, 8.0 / (0.3 * lambda2))  # eight time constants of the slowest mode
    g, lg, times = _consensus(graph, seconds=seconds)
    assert np.max(np.abs(lg)) * 50.0 < 0.05  # L gamma -> 0: within 5 cm of path
    # ISS w.r.t. the estimation errors, which the trigger keeps below c = 0.001 (5 cm here)
    index = {n: i for i, n in enumerate(graph.names)}
    worst = max(abs(g[index[a]] - g[index[b]]) for a, b, _ in graph.edges)
    assert worst * 50.0 < 2 * 0.001 * 50.0
    for t in times.values():
        assert len(t) <= 10 * seconds + 1  # never faster than the trigger rate
        if len(t) > 1:
            assert np.min(np.diff(t)) >= 0.1 - 1e-9  # no Zeno: events at least one check apart
    late = sum(np.count_nonzero(np.asarray(t) > 0.75 * seconds) for t in times.values())
    assert late < 0.1 * 10 * (0.25 * seconds) * n  # once agreed, the network goes quiet


def test_consensus_survives_packet_loss():
    _, lg, _ = _consensus(CommunicationGraph.ring(NAMES[:5]), seconds=80.0, loss=0.3)
    assert np.max(np.abs(lg)) * 50.0 < 0.05


def test_threshold_and_saturation():
    c = EventTriggeredCoordinator(
        {"b": 1.0},
        lambda g: (0.0, 0.0),
        lambda g: 60.0,
        ETCGains(k_eps=1.0, max_correction_mps=1.0),
    )
    assert c.threshold(0.0) == pytest.approx(5.001)
    assert c.threshold(10.0) == pytest.approx(0.001 + 5 * math.exp(-10))
    small = c.step(20.0, 1e-4)
    assert small.v_coord == pytest.approx(-1.0 * 1e-4, rel=1e-3)  # eq. 43 for small errors
    big = c.step(20.1, 1.0)  # 60 m ahead of the neighbour
    assert big.v_coord * 60.0 == pytest.approx(-1.0, rel=1e-6)  # bounded at 1 m/s
    unsat = EventTriggeredCoordinator(
        {"b": 1.0},
        lambda g: (0.0, 0.0),
        lambda g: 60.0,
        ETCGains(k_eps=1.0, max_correction_mps=None),
    )
    assert unsat.step(0.0, 1.0).v_coord == pytest.approx(-1.0)


def test_message_age_is_extrapolated_along_the_speed_profile():
    c = EventTriggeredCoordinator({"b": 1.0}, lambda g: (0.01, 0.0), lambda g: 50.0)
    c.on_message("b", 2.0, send_time=9.5, now=10.0)
    assert c.estimate("b") == 2.0  # as sent, until the next check advances it
    c.on_message("stranger", 7.0, 9.9, 10.0)  # not an in-neighbour: ignored
    c.on_message("b", math.nan, 9.9, 10.0)  # not finite: ignored
    c.step(10.0, 0.0)
    assert c.estimate("b") == pytest.approx(2.005)  # 0.5 s old at 0.01 per second


def test_estimators_advance_together_as_scipy_integrates_eq_44():
    """Every estimate moves along ``gamma' = v_L(gamma)`` (eq. 44) from its own time, all in one
    batch: on an ellipse's speed profile (``V / |C'|``, not constant) against SciPy's RK45 at
    tight tolerance (midpoint steps of 0.1 s: 2.7e-7 off over 5.3 s), estimates reset at
    different times and ages."""
    from scipy.integrate import solve_ivp

    from encircle.geometry.formation import SpeedProfile
    from encircle.geometry.periodic import PeriodicBSplinePath

    theta = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    ellipse = PeriodicBSplinePath(np.stack((60.0 * np.cos(theta), 25.0 * np.sin(theta)), -1))
    profile = SpeedProfile(ellipse, 0.5)
    resets = {"b": (3.0, 1.0), "c": (11.0, 2.0), "d": (17.5, 6.95), "e": (20.0, 7.3)}
    c = EventTriggeredCoordinator(dict.fromkeys(resets, 1.0), profile, lambda g: 1.0, t0=0.0)
    c.on_message("b", 3.0, send_time=1.0, now=1.4)  # 0.4 s old on arrival
    for name in ("c", "d", "e"):
        c.on_message(name, *resets[name], now=resets[name][1])
    c.step(7.3, 0.2, 0.0)  # five estimates: one batch (four or more)

    def exact(g0, t0, t1):
        sol = solve_ivp(lambda t, g: [profile(float(g[0]))[0]], (t0, t1), [g0], rtol=1e-11)
        return float(sol.y[0, -1])

    for name, (gamma, sent) in resets.items():
        assert c.estimate(name) == pytest.approx(exact(gamma, sent, 7.3), abs=5e-7), name
    assert c.estimate("e") == 20.0  # sent at the check's time: not moved
