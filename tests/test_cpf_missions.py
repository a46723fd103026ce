"""The paper's cooperative missions 8.1 and 8.2: convergence, broadcast rate, packet loss."""

import pytest

from encircle.analysis.metrics import mission_metrics
from encircle.config.loading import load_scenario
from encircle.sim.engine import Simulation


def _run(name, duration, sets=()):
    sc = load_scenario(name, list(sets), duration_s=duration)
    return mission_metrics(Simulation(sc).run(), wall_time_s=1.0)


def _models(name, model):
    n = 2 if name == "paper-lawnmower-2asv" else 3
    first = 0 if n == 2 else 1
    return [f"vehicles[{i}].model={model}" for i in range(first, n)]


# duration 110 s: the whole first 60 m leg, so "until the end" is a real test of staying converged
@pytest.mark.parametrize(
    ("name", "bound"), [("paper-lawnmower-2asv", 50.0), ("paper-lawnmower-quad-2asv", 25.0)]
)
@pytest.mark.parametrize("model", ["kinematic", "dynamic"])
def test_missions_converge_within_the_papers_times(name, bound, model):
    m = _run(name, 110.0, _models(name, model))
    c = m["coordination"]
    assert c["convergence_time_s"] is not None and c["convergence_time_s"] < bound
    assert c["final_error_m"] < 0.5
    assert all(v["kind"] in ("asv", "quadrotor") for v in m["vehicles"].values())
    # compact messages (gamma, epoch, current, position: 36 bytes), counted per link
    assert c["bytes_sent"] == 36 * c["messages_sent"]


@pytest.mark.parametrize(
    "name",
    ["paper-lawnmower-2asv", pytest.param("paper-lawnmower-quad-2asv", marks=pytest.mark.slow)],
)
def test_broadcast_rate_falls_over_the_full_mission(name):
    c = _run(name, 730.0)["coordination"]
    rate = c["broadcast_rate_hz"]
    assert rate["last_third"] < rate["first_third"]
    assert c["convergence_time_s"] is not None


@pytest.mark.parametrize("name", ["paper-lawnmower-2asv", "paper-lawnmower-quad-2asv"])
def test_missions_converge_with_20_percent_packet_loss(name):
    c = _run(name, 110.0, ["network.default_link.loss=0.2"])["coordination"]
    assert c["convergence_time_s"] is not None and c["convergence_time_s"] < 50.0
    links = c["links"].values()
    lost = sum(s["dropped_loss"] for s in links) / sum(s["sent"] for s in links)
    assert 0.1 < lost < 0.3


def test_continuous_mode_sends_at_the_trigger_rate():
    c = _run("paper-lawnmower-2asv", 30.0, ["coordination.mode=continuous"])["coordination"]
    assert c["broadcasts"] == {"medusa2": 300, "medusa1": 300}
    et = _run("paper-lawnmower-2asv", 30.0)["coordination"]
    assert sum(et["broadcasts"].values()) < 0.5 * 600


def test_graph_errors_are_reported_with_the_field():
    from encircle.config.loading import ScenarioError

    with pytest.raises(ScenarioError, match=r"coordination.edges: graph.edges\[0\]: unknown"):
        load_scenario("paper-lawnmower-2asv", ["coordination.edges=[[medusa2, nobody]]"])
    with pytest.raises(ScenarioError, match="not connected"):
        load_scenario("paper-lawnmower-quad-2asv", ["coordination.edges=[[iris, medusa1]]"])
