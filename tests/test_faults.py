"""The team keeps working under faults: a test per fault class (issue 7)."""

import numpy as np
import pytest
from typer.testing import CliRunner

from encircle.analysis.metrics import mission_metrics
from encircle.cli import app
from encircle.config.builtins import BUILTINS
from encircle.config.loading import ScenarioError, load_scenario
from encircle.runner import run_scenario
from encircle.sim.engine import Simulation


def _metrics(name, duration, sets=(), faults=()):
    sc = load_scenario(name, list(sets), duration_s=duration, faults=list(faults))
    res = Simulation(sc).run()
    return res, mission_metrics(res, 1.0)


def _loss(m):
    links = m["coordination"]["links"].values()
    return sum(s["dropped_loss"] for s in links) / max(sum(s["sent"] for s in links), 1)


@pytest.mark.parametrize("preset", ["lossy-30-bursty", "lossy-50", "slow-radio"])
def test_mission_82_converges_under_network_faults(preset):
    _, m = _metrics("paper-lawnmower-quad-2asv", 110.0, faults=[preset])
    c = m["coordination"]
    assert c["convergence_time_s"] is not None and c["convergence_time_s"] < 50.0
    assert m["faults"]["injected"][0]["kind"] in ("loss", "latency")
    if preset == "lossy-30-bursty":  # 30 % in the long run; a few hundred messages vary
        assert 0.1 < _loss(m) < 0.5
    if preset == "lossy-50":
        assert 0.4 < _loss(m) < 0.6


def test_a_silent_vehicle_is_aged_out_and_readmitted():
    sc = load_scenario("paper-lawnmower-quad-2asv", duration_s=110.0)
    data = sc.model_dump(mode="json")
    data["faults"] = [
        {"kind": "silence", "vehicle": "medusa1", "start_s": 30.0, "duration_s": 40.0}
    ]
    sim = Simulation(type(sc).model_validate(data))
    seen = {}

    class Watch:
        def on_record(self, event):
            t = event.t
            if abs(t - 65.0) < 1e-6:
                seen["during"] = set(sim.by_name["iris"].coordinator.active_neighbours(t))
            if abs(t - 105.0) < 1e-6:
                seen["after"] = set(sim.by_name["iris"].coordinator.active_neighbours(t))

        def close(self):
            pass

    result = sim.run(recorders=[Watch()])
    assert seen["during"] == {"medusa2"}  # aged out after 25 s without a word
    assert seen["after"] == {"medusa1", "medusa2"}  # readmitted when it speaks again
    sep = result.coordination.separation_m["iris-medusa1"]
    assert abs(sep[-1]) < 1.0


def test_the_team_carries_on_when_a_vessel_drops_out():
    res, _ = _metrics("paper-lawnmower-quad-2asv", 120.0, faults=["dropout"])
    sep = res.coordination.separation_m
    assert abs(sep["iris-medusa1"][-1]) < 1.0  # the others stay coordinated
    left, s = res.series["medusa2"], res.series["medusa1"]
    # the one that dropped out (at 12 s) stopped and was left behind: its virtual target holds
    # where it was (measured: gamma 0.085 from 20 s on, medusa1 0.98), it stays by it
    after = left["t"] > 20.0
    assert np.ptp(left["gamma"][after]) == 0.0
    assert left["gamma"][-1] < s["gamma"][-1] - 0.8 and left["pf_error"][-1] < 0.5
    assert left["speed"][-1] < 0.3
    assert np.max(s["pf_error"][s["t"] > 60.0]) < 1.0


def test_vessel_dead_reckons_through_a_gnss_outage_and_recovers_from_a_jump():
    base = ["mission.path={type: line, start: [0, 0], end: [200, 0]}"]
    outage = [{"kind": "gnss_outage", "vehicle": "medusa", "start_s": 60.0, "duration_s": 10.0}]
    res, m = _metrics("paper-pf-asv", 100.0, [*base, f"faults={outage}"])
    s = res.series["medusa"]
    window = (s["t"] >= 60.0) & (s["t"] <= 75.0)
    assert np.max(s["pf_error"][window]) < 1.0  # DVL + heading keep the estimate
    assert m["faults"]["effects"]["gnss_fixes_withheld"] == 100  # 10 s at 10 Hz
    jump = [
        {
            "kind": "gnss_jump",
            "vehicle": "medusa",
            "start_s": 60.0,
            "duration_s": 10.0,
            "offset_m": [0.0, 5.0],
        }
    ]
    res, _ = _metrics("paper-pf-asv", 130.0, [*base, f"faults={jump}"])
    s = res.series["medusa"]
    assert np.max(s["pf_error"][(s["t"] > 60) & (s["t"] < 75)]) > 0.5  # it was fooled
    assert np.max(s["pf_error"][s["t"] > 115.0]) < 0.5  # and it came back


@pytest.fixture(scope="module")
def encircle_with(request):
    def run(faults):
        sc = load_scenario(
            "paper-encircle", ["mission.laps=1.0", "outputs.animation=false"], faults=faults
        )
        res = Simulation(sc).run()
        return res, mission_metrics(res, 1.0)

    return run


def test_encircling_survives_a_20_s_detection_dropout(encircle_with):
    _, m = encircle_with(["detection-dropout-20s"])
    assert m["encircling"]["laps"] >= 1.0
    assert m["faults"]["effects"]["frames_blanked"] == 20
    assert m["vehicles"]["iris"]["boundary_distance_m"]["p95"] <= 3.0


def test_encircling_survives_the_vessels_link_cut_for_30_s(encircle_with):
    _, m = encircle_with(["link-cut-30s"])
    assert m["encircling"]["laps"] >= 1.0
    assert m["vehicles"]["medusa"]["boundary_offset_error_m"]["p95"] <= 2.5
    assert m["vehicles"]["iris"]["boundary_distance_m"]["p95"] <= 3.0


def test_encircling_with_glare_and_noisy_pixels(encircle_with):
    _, m = encircle_with(["noisy-frames"])
    assert m["encircling"]["laps"] >= 1.0
    assert m["faults"]["effects"]["glare_frames"] > 100
    assert m["vehicles"]["iris"]["boundary_distance_m"]["p95"] <= 3.0


def test_encircling_ignores_false_red_blobs(encircle_with):
    _, m = encircle_with(["false-blobs"])
    assert m["encircling"]["laps"] >= 1.0
    assert m["faults"]["effects"]["false_blobs"] > 300
    assert m["vehicles"]["iris"]["boundary_distance_m"]["p95"] <= 3.0
    assert m["vehicles"]["medusa"]["boundary_offset_error_m"]["p95"] <= 2.5


def test_a_small_red_patch_alone_is_not_taken_for_the_spill():
    from encircle.geometry.paths import Line
    from encircle.perception.camera import Camera, CameraPose
    from encircle.perception.detection import RedThresholdCanny
    from encircle.perception.rendering import render_polygons
    from encircle.planning.planner import BoundaryPlanner

    ang = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    buoy = np.array([14.0, 0.0]) + 2.0 * np.column_stack((np.cos(ang), np.sin(ang)))
    cam, pose = Camera(), CameraPose((0.0, 0.0, 30.0))
    det = RedThresholdCanny().detect(render_polygons(cam, pose, [buoy]))
    res = BoundaryPlanner(camera=cam).update(det, pose, Line((0, 0), (10, 0)), 0.0)
    assert not res.updated and "too small" in res.reason


def test_bad_fault_input_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match="no such preset or file"):
        load_scenario("paper-pf-asv", faults=["nonsense"])
    bad = tmp_path / "f.yaml"
    bad.write_text("- kind: gnss_outage\n  vehicle: nobody\n")
    with pytest.raises(ScenarioError, match="unknown vehicle 'nobody'"):
        load_scenario("paper-pf-asv", faults=[str(bad)])
    bad.write_text("- kind: meteor\n")
    res = CliRunner().invoke(app, ["run", "paper-pf-asv", "--faults", str(bad)])
    assert res.exit_code == 2


#: building encircle-curvature-limited takes 12 s (its vessel's constrained offset of the long
#: search path: 60 rounds of the QP, NOTES.md session 13), 10 presets 4 min of CI's critical
#: path; its faults are wired as encircle-dynamic-altitude's (same mission and outline)
_SLOW_TO_BUILD = {"encircle-curvature-limited"}


@pytest.mark.parametrize(
    "scenario",
    [
        pytest.param(name, marks=pytest.mark.slow) if name in _SLOW_TO_BUILD else name
        for name in sorted(BUILTINS)
    ],
)
def test_every_preset_runs_on_every_scenario_it_applies_to_or_says_why(scenario):
    from encircle.config.faults import PRESETS

    applied = 0
    for preset in PRESETS:
        try:
            sc = load_scenario(scenario, faults=[preset], duration_s=30.0)
        except ScenarioError as exc:
            assert "needs" in str(exc), str(exc)
            continue
        applied += 1
        metrics = run_scenario(sc)[1]
        seen = (metrics.get("encircling") or {}).get("boundary_detected_at_s") is not None
        for fault in metrics["faults"]["injected"]:
            # every fault began within the run (roles and relative times resolved), but one
            # timed from the first sight in a run that never saw the spill
            if fault["start_s"] is None:
                assert fault["after"] == "first_sight" and not seen, (preset, fault)
                continue
            # (30 s runs keep the suite short: a fault timed 30 s after the first sight may
            # fall after the end; the encircling tests above run those through)
            assert fault["start_s"] < 30.0 or fault["after"] == "first_sight", (preset, fault)
            if "vehicle" in fault:
                assert fault["vehicle"] in {v.name for v in sc.vehicles}
    # single vehicles take only their own GNSS faults; a team takes the radio ones; the
    # encircling missions also the camera ones (dropout needs a second vessel)
    expected = {
        "paper-pf-asv": 2,
        "paper-pf-quad": 0,
        "paper-lawnmower-2asv": 8,
        "paper-lawnmower-quad-2asv": 9,
        "paper-encircle": 10,
        "paper-encircle-faithful": 10,
        "encircle-team": 12,
        "encircle-harbour": 12,
        "encircle-dynamic-altitude": 10,
        "encircle-curvature-limited": 10,
    }
    assert applied == expected[scenario]
