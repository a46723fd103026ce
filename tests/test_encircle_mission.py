"""The encircling mission 8.3 end to end: the paper's bounds, files, determinism."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from encircle.analysis.metrics import mission_metrics
from encircle.cli import app
from encircle.config.loading import load_scenario
from encircle.sim.engine import Simulation
from encircle.world.shapes import irregular_spill


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("encircle")
    res = CliRunner().invoke(app, ["run", "paper-encircle", "--out", str(out), "-q"])
    assert res.exit_code == 0, res.output
    return out, json.loads((out / "metrics.json").read_text())


def test_paper_encircle_meets_its_bounds(full_run):
    _, m = full_run
    e, v = m["encircling"], m["vehicles"]
    assert e["boundary_detected_at_s"] is not None
    assert e["laps"] >= 1.2 and e["perimeter_covered_fraction"] > 0.99
    assert m["sim_time_s"] < 1200  # it ended on its laps, not on the time limit
    assert v["iris"]["boundary_distance_m"]["p95"] <= 3.0  # the paper bounds it by 6 m
    assert v["medusa"]["boundary_offset_error_m"]["p95"] <= 2.0
    assert v["medusa"]["boundary_distance_m"]["mean"] > 3.0  # outside the spill, not on it
    p = m["planner"]
    assert p["replans"] > 100 and p["fit_rms_m"] < 0.3
    assert p["latency_ms"]["median"] > 0
    # one build of the vessel's offset path a path update at least, its fit a part of it
    build = p["offset_build_ms"]["medusa"]
    assert build["builds"] >= p["replans"]
    assert 0 < build["fit_median"] < build["median"] and build["fit_p95"] < build["p95"]
    assert e["path_messages"] >= p["replans"] and e["path_gaps"] == 0


def test_paper_encircle_writes_its_figures_and_animation(full_run):
    out, _ = full_run
    names = (
        "encircling_xy.png",
        "boundary_distances.png",
        "point_clouds.png",
        "camera_frame.png",
        "curvature.png",
        "mission.gif",
        "coordination.png",
        "metrics.json",
    )
    for name in names:
        assert (out / name).stat().st_size > 1000, name


def test_the_vessels_path_curvature_is_recorded_from_first_sight():
    """The series behind curvature.png: every record tick from first sight, its largest
    value the metric's."""
    result = Simulation(load_scenario("paper-encircle", duration_s=150.0)).run()
    rec = result.encircling
    t, ratio = np.array(rec.path_curvature["medusa"]).T
    assert t[0] >= rec.detected_at_s and len(t) > 50 and np.all(np.diff(t) > 0)
    assert np.all(np.isfinite(ratio)) and np.all(ratio >= 0.0)
    metrics = mission_metrics(result, 1.0)
    assert metrics["encircling"]["vessel_path_curvature_over_limit"]["medusa"] == ratio.max()


def test_short_mission_is_deterministic():
    sc = load_scenario("paper-encircle", duration_s=120.0)
    a = mission_metrics(Simulation(sc).run(), 1.0)
    b = mission_metrics(Simulation(sc).run(), 1.0)
    for m in (a, b):
        m.pop("wall_time_s"), m.pop("real_time_factor"), m.pop("planner"), m.pop("timing_s")
    assert a == b
    assert a["encircling"]["boundary_detected_at_s"] is not None


def test_a_users_csv_outline_anywhere_in_the_frame(tmp_path):
    outline = irregular_spill(70.0, 35.0, center=(300.0, -150.0), rotation=0.7)
    path = tmp_path / "my_slick.csv"
    path.write_text("x,y\n" + "\n".join(f"{x:.3f},{y:.3f}" for x, y in outline))
    sc = load_scenario(
        "paper-encircle", [f"spill.outline={path}", "world.current=[0.1,0]"], duration_s=200.0
    )
    res = Simulation(sc).run()
    e = res.encircling
    assert e.detected_at_s is not None and e.detected_at_s < 120.0
    d = np.abs(np.asarray(e.signed_distance["iris"]))
    t = res.series["iris"]["t"]
    assert np.percentile(d[t > e.detected_at_s + 60], 95) < 3.0


def test_spatially_varying_current_reaches_the_spill_and_the_vessels():
    sc = load_scenario(
        "paper-encircle", ["world.current_gradient=[[0,-0.002],[0.002,0]]"], duration_s=5.0
    )
    sim = Simulation(sc)
    asv = sim.by_name["medusa"]
    x, y = asv.state.x, asv.state.y
    u, v = sim.environment.current_at(asv.position_xy)
    assert (u, v) == pytest.approx((0.05 - 0.002 * y, 0.002 * x))
    assert sim.mission.spill.current_fn is not None  # the spill is advected by the field
    sim.run()


def test_planner_settings_reach_the_planner_by_name():
    """Regression: positional arguments put mission.speed_mps into consistency_span_m."""
    sc = load_scenario(
        "paper-encircle", ["mission.speed_mps=0.8", "planner.consistency_m=4.5"], duration_s=5.0
    )
    planner = Simulation(sc).mission.follower.planner
    cfg = planner.config
    assert planner.travel_speed_mps == 0.8
    assert cfg.consistency_span_m == 20.0
    assert cfg.consistency_m == 4.5


def test_the_animation_is_tight_and_a_video_comes_with_ffmpeg(tmp_path):
    """The GIF's frames show the planned path and the camera's view, with no empty margins;
    mission.mp4 is written when imageio-ffmpeg is installed."""
    from PIL import Image

    from encircle.runner import run_scenario

    sc = load_scenario("paper-encircle", ["outputs.animation_frames=12"], duration_s=60.0)
    run_scenario(sc, tmp_path)
    gif = Image.open(tmp_path / "mission.gif")
    assert gif.n_frames == 12
    gif.seek(11)
    frame = np.asarray(gif.convert("RGB")).astype(int)
    # no empty margins: the drawing reaches within 25 px of every edge (measured 4-17 px; the
    # square figure of before left about 90 px on each side)
    ink = frame.sum(axis=-1) < 700
    cols, rows = np.flatnonzero(ink.any(axis=0)), np.flatnonzero(ink.any(axis=1))
    h, w = ink.shape
    assert max(cols[0], w - 1 - cols[-1], rows[0], h - 1 - rows[-1]) <= 25
    # the camera view (light blue fill) and the planned path (red, dashed) are drawn
    blue = (abs(frame[..., 0] - 224) < 12) & (abs(frame[..., 2] - 239) < 12)
    red = (frame[..., 0] > 180) & (frame[..., 1] < 80) & (frame[..., 2] < 80)
    assert blue.mean() > 0.02 and red.sum() > 50
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        assert not (tmp_path / "mission.mp4").exists()
        return
    video = (tmp_path / "mission.mp4").read_bytes()
    assert video[4:8] == b"ftyp" and len(video) > 10_000


def test_no_video_when_turned_off(tmp_path):
    from encircle.runner import run_scenario

    sc = load_scenario(
        "paper-encircle", ["outputs.animation_frames=3", "outputs.video=false"], duration_s=25.0
    )
    run_scenario(sc, tmp_path)
    assert (tmp_path / "mission.gif").exists() and not (tmp_path / "mission.mp4").exists()


def test_approach_plans_do_not_double_back():
    """Before first sight the drone re-plans towards the edge it sees ahead. Those plans
    began at the drone's own point while the fit began at the re-planning start p_s ahead of
    it: the path doubled back and the held control points kept the loop (encircle-team seed
    3, geometry camera: an approach path turned by 388 degrees within 6 segments; in image
    mode the drone never reached first sight in 1500 s). Re-planned every frame from p_s it
    then weaved in 8 m swings and had not reached first sight at 260 s. Now the largest turn
    within 6 segments is the first one off the search path (82 degrees), and first sight
    comes at 169 s."""
    import math

    from encircle.config.builtins import encircle_team
    from encircle.config.scenario import Scenario

    data = encircle_team().model_dump(mode="json")
    data.update(seed=3, duration_s=185.0)
    data["vehicles"][0]["camera"]["render"]["mode"] = "geometry"
    data["outputs"].update(mcap=False, figures=False, animation=False)
    sim = Simulation(Scenario.model_validate(data))
    mission = sim.mission
    turns: list[float] = []
    handle = mission.follower.on_detection

    def watched(detection, t, network, detection_ms=0.0, stamp=None):
        outcome = handle(detection, t, network, detection_ms, stamp)
        if outcome.kind == "approach" and outcome.result.updated:
            path, g = mission.drone.reference, mission.drone.gamma_at(t)
            d1 = path.first_derivative(np.linspace(g, min(g + 6.0, path.gamma_max), 60))
            turns.append(float(np.ptp(np.unwrap(np.arctan2(d1[:, 1], d1[:, 0])))))
        return outcome

    mission.follower.on_detection = watched
    sim.run()
    assert len(turns) > 3  # the approach ran
    assert math.degrees(max(turns)) < 90.0
    assert mission.follower.first_sight_t is not None
    assert mission.follower.first_sight_t < 180.0


def test_a_vessel_launched_outside_the_area_is_reported_not_counted_as_leaving_it():
    """The operating area is drawn round the report, not the team's start: a vessel launched
    400 m off transits in, which is no excursion (corpus 016-lobed-272m seed 1 counted 158
    ticks for it); once a vehicle has been inside, every tick outside counts."""
    far = ["vehicles[1].initial.frame=world", "vehicles[1].initial.position=[400.0, 0.0]"]
    sim = Simulation(load_scenario("paper-encircle", far, duration_s=5.0))
    result = sim.run()
    rec = result.encircling
    assert rec.started_outside == ["medusa"]
    assert rec.operating_area_excursions == 0
    # the area moved away from both: only the drone, which had been inside, has left it
    sim.mission.area.offset = np.array([5000.0, 0.0])
    sim.mission.on_record(5.1)
    assert rec.operating_area_excursions == 1
    near = Simulation(load_scenario("paper-encircle", duration_s=5.0)).run().encircling
    assert near.started_outside == [] and near.operating_area_excursions == 0
