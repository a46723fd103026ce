"""Navigation errors (issue 12): Gauss-Markov biases with the statistics asked for, a team's
shared GNSS error, and the tests that would catch a ground-truth leak: a known navigation bias
moves the planner's point cloud by what the camera geometry predicts, and the camera model
agrees with pixels computed by hand."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from encircle.config.loading import load_scenario
from encircle.perception.camera import Camera, CameraPose, Intrinsics, Mount
from encircle.sim.engine import Simulation
from encircle.vehicles.sensors import (
    AHRS,
    IDEAL,
    REALISTIC,
    AHRSConfig,
    GaussMarkov,
    GNSSConfig,
    GNSSReceiver,
    SharedGaussMarkov,
)

PAPER = Intrinsics(width_px=640, height_px=480, fx=381.4, fy=381.4, cx=320.5, cy=240.5)


def test_gauss_markov_has_its_std_and_correlation_time():
    """Over 4,000 independent processes: std 0.7 and correlation exp(-1) one tau apart."""
    rng = np.random.default_rng(1)
    n, tau = 4000, 300.0
    procs = [GaussMarkov(0.7, tau, 1, rng) for _ in range(n)]
    start = np.array([p.value[0] for p in procs])
    for _ in range(30):  # 30 steps of 10 s = one tau
        for p in procs:
            p.step(10.0)
    later = np.array([p.value[0] for p in procs])
    assert start.std() == pytest.approx(0.7, rel=0.04) and later.std() == pytest.approx(
        0.7, rel=0.04
    )
    assert np.corrcoef(start, later)[0, 1] == pytest.approx(math.exp(-1.0), abs=0.04)


def test_gnss_bias_is_shared_by_the_team_in_the_profile_share():
    """Two receivers on one common process: bias correlation = the common share (0.75)."""
    a_bias, b_bias = [], []
    for seed in range(600):
        common = SharedGaussMarkov(300.0, 3, np.random.default_rng([seed, 1]))
        cfg = GNSSConfig()
        a = GNSSReceiver(cfg, np.random.default_rng([seed, 2]), True, REALISTIC, None, common)
        b = GNSSReceiver(cfg, np.random.default_rng([seed, 3]), True, REALISTIC, None, common)
        a.position(np.zeros(3), 10.0)
        b.position(np.zeros(3), 10.0)
        a_bias.append(a.bias)
        b_bias.append(b.bias)
    a_bias, b_bias = np.array(a_bias), np.array(b_bias)
    assert a_bias[:, 0].std() == pytest.approx(0.7, rel=0.1)
    assert a_bias[:, 2].std() == pytest.approx(1.4, rel=0.1)
    assert np.corrcoef(a_bias[:, 0], b_bias[:, 0])[0, 1] == pytest.approx(0.75, abs=0.06)


def test_the_ideal_profile_has_no_slow_error_and_draws_nothing_for_it():
    rng = np.random.default_rng(5)
    gnss = GNSSReceiver(GNSSConfig(), rng, True, IDEAL)
    ahrs = AHRS(AHRSConfig(), rng, True, IDEAL)
    state = rng.bit_generator.state
    assert not gnss.bias.any() and ahrs.heading_bias == 0.0
    assert rng.bit_generator.state == state


def test_realistic_is_the_default_and_reaches_every_sensor():
    sim = Simulation(load_scenario("paper-encircle", duration_s=1.0))
    quad, asv = sim.agents
    assert quad.gnss.profile is REALISTIC and asv.dvl_sensor.profile is REALISTIC
    assert quad._use_baro and abs(asv.dvl_sensor.scale - 1.0) > 0
    ideal = Simulation(
        load_scenario("paper-encircle", ["simulation.navigation=ideal"], duration_s=1.0)
    )
    assert not ideal.agents[1].gnss.bias.any() and ideal.agents[1].dvl_sensor.scale == 1.0


# -- a known navigation bias moves the point cloud by what the geometry predicts -----------------


def _paper_camera() -> Camera:
    return Camera(PAPER, Mount(offset_m=(0.0, 0.0, -0.021), pitch_deg=-45.0))


def _ground_ring(centre, radius, n=64) -> np.ndarray:
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack((centre[0] + radius * np.cos(th), centre[1] + radius * np.sin(th)))


def test_a_horizontal_navigation_bias_shifts_the_point_cloud_by_the_bias():
    camera = _paper_camera()
    true = CameraPose((0.0, 0.0, 30.0), 0.0, 0.0, 0.3)
    ring = _ground_ring((30.0, 10.0), 8.0)
    pixels, seen = camera.world_to_pixel(np.column_stack((ring, np.zeros(len(ring)))), true)
    assert seen.sum() > 40
    believed = CameraPose((2.0, 0.0, 30.0), 0.0, 0.0, 0.3)  # the estimate is 2 m east
    points, _ = camera.pixel_to_plane(pixels[seen], believed)
    assert points - ring[seen] == pytest.approx(np.tile([2.0, 0.0], (seen.sum(), 1)), abs=1e-9)


def test_an_altitude_bias_scales_the_point_cloud_about_the_nadir():
    """Similar triangles: believing h + 3 instead of h puts a point seen d from the nadir at
    d (h + 3) / h (the camera's 21 mm below the centre of mass scales with it)."""
    camera = Camera(PAPER, Mount(offset_m=(0.0, 0.0, 0.0), pitch_deg=-45.0))
    true = CameraPose((5.0, -3.0, 30.0), 0.0, 0.0, -0.4)
    ring = _ground_ring((30.0, -15.0), 6.0)
    pixels, seen = camera.world_to_pixel(np.column_stack((ring, np.zeros(len(ring)))), true)
    believed = CameraPose((5.0, -3.0, 33.0), 0.0, 0.0, -0.4)
    points, _ = camera.pixel_to_plane(pixels[seen], believed)
    nadir = np.array([5.0, -3.0])
    expected = nadir + (ring[seen] - nadir) * 33.0 / 30.0
    assert points == pytest.approx(expected, abs=1e-9)


def test_a_biased_drone_tracks_the_true_boundary_and_its_vessel_carries_the_bias():
    """End to end, the test that catches a ground-truth leak: the drone's GNSS carries a
    constant 2 m east error, the vessel's does not. The drone sees the boundary relative to
    itself and plans in its own (biased) frame, so it still flies on the true boundary; the
    path it shares is 2 m east of the truth, and the vessel, navigating in the true frame,
    follows it there: its signed distance to the boundary moves by 2 m x |n_east|, whose
    median round a circle is 2 m x 0.71 = 1.4 m (less on an elongated spill). If the planner
    used the true pose, the drone would fly 2 m off and the vessel would not move."""
    # geometry camera: the detector's pixels from the true contour through the true pose,
    # what a rendered frame gives (the planner still sees them through the biased pose)
    base = [
        "outputs.animation=false",
        "simulation.navigation=ideal",
        "vehicles[0].camera.render.mode=geometry",
    ]
    jump = "faults=[{kind: gnss_jump, vehicle: iris, offset_m: [2.0, 0.0]}]"
    signed = {}
    for label, extra in (("plain", []), ("biased", [jump])):
        sc = load_scenario("paper-encircle", [*base, *extra], seed=0, duration_s=300.0)
        result = Simulation(sc).run()
        rec = result.encircling
        assert rec is not None and rec.detected_at_s is not None
        late = result.series["iris"]["t"] > rec.detected_at_s + 60.0
        signed[label] = {n: np.asarray(rec.signed_distance[n])[late] for n in ("iris", "medusa")}
    # measured (seed 0, first sight at 23 s, 217 s after the first minute on the edge): 0.084 m
    # and 0.058 m; seed 2: 0.077 m and 0.063 m
    assert np.median(np.abs(signed["plain"]["iris"])) < 0.12
    assert np.median(np.abs(signed["biased"]["iris"])) < 0.12  # on the boundary all the same
    n = min(len(signed["plain"]["medusa"]), len(signed["biased"]["medusa"]))
    moved = np.abs(signed["biased"]["medusa"][:n] - signed["plain"]["medusa"][:n])
    # measured 0.864 m (seed 2: 0.811 m) over this part of the 60 x 40 m creased spill
    assert 0.7 < np.median(moved) < 1.05


# -- the camera model against pixels computed by hand --------------------------------------------


def test_a_circle_seen_from_straight_above_matches_pixels_computed_by_hand():
    """Camera looking straight down from h = 20 m, yaw 0 (body x east): image right is body
    right (south), image down is body backward (west), so a ground point (E, N) relative to the
    drone is at u = cx - fx N / h, v = cy - fy E / h. A 5 m circle: a 95.35 px circle."""
    camera = Camera(PAPER, Mount(offset_m=(0.0, 0.0, 0.0), pitch_deg=-90.0))
    pose = CameraPose((10.0, 4.0, 20.0), 0.0, 0.0, 0.0)
    ring = _ground_ring((10.0, 4.0), 5.0, 36)
    e, n = ring[:, 0] - 10.0, ring[:, 1] - 4.0
    by_hand = np.column_stack((320.5 - 381.4 * n / 20.0, 240.5 - 381.4 * e / 20.0))
    pixels, seen = camera.world_to_pixel(np.column_stack((ring, np.zeros(36))), pose)
    assert seen.all() and pixels == pytest.approx(by_hand, abs=1e-9)
    assert np.hypot(*(by_hand - [320.5, 240.5]).T) == pytest.approx(np.full(36, 95.35), abs=1e-9)
    back, keep = camera.pixel_to_plane(by_hand, pose)
    assert keep.all() and back == pytest.approx(ring, abs=1e-9)


def test_the_optical_axis_meets_the_sea_where_trigonometry_says():
    """Pitched -45 deg at h = 30 m (mount at the centre): the principal point sees the sea
    30 m ahead along the heading; the image's bottom row, 45 + 32.2 deg down, 30/tan(77.2 deg)."""
    camera = Camera(PAPER, Mount(offset_m=(0.0, 0.0, 0.0), pitch_deg=-45.0))
    yaw = math.radians(30.0)
    pose = CameraPose((0.0, 0.0, 30.0), 0.0, 0.0, yaw)
    centre, _ = camera.pixel_to_plane([[320.5, 240.5]], pose)
    assert centre[0] == pytest.approx([30.0 * math.cos(yaw), 30.0 * math.sin(yaw)], abs=1e-9)
    half_fov = math.atan((479.0 - 240.5) / 381.4)  # to the bottom row's centre
    bottom, _ = camera.pixel_to_plane([[320.5, 479.0]], pose)
    assert np.hypot(*bottom[0]) == pytest.approx(30.0 / math.tan(math.pi / 4 + half_fov), abs=1e-9)


# -- an RTK moving base ----------------------------------------------------------------------


def test_a_rover_on_a_moving_base_carries_the_bases_error_not_its_own():
    """Two standalone receivers' slow errors differ by sqrt(2 x 0.25) x 0.7 = 0.49 m per axis
    (their own shares); a rover on the other as its moving base differs from it by its RTK
    noise alone (0.02 m), whatever its own bias would have been. 2 x 10^5 s at 0.1 Hz is 667
    correlation times, so the sampled std is within about 4 % of the process's."""
    cfg = GNSSConfig(rate_hz=0.1)
    common = SharedGaussMarkov(300.0, 3, np.random.default_rng(11))
    receivers: dict[str, GNSSReceiver] = {}
    base = GNSSReceiver(cfg, np.random.default_rng(1), True, REALISTIC, None, common, receivers)
    receivers["base"] = base
    alone = GNSSReceiver(cfg, np.random.default_rng(2), True, REALISTIC, None, common, receivers)
    rover_cfg = GNSSConfig(rate_hz=0.1, moving_base="base")
    rover = GNSSReceiver(
        rover_cfg, np.random.default_rng(3), True, REALISTIC, None, common, receivers
    )
    truth = np.zeros(2)
    errors = {"base": [], "alone": [], "rover": []}
    for k in range(20000):
        t = 10.0 * (k + 1)
        for name, rx in (("base", base), ("alone", alone), ("rover", rover)):
            errors[name].append(rx.position(truth, t) - truth)
    e = {k: np.array(v) for k, v in errors.items()}
    white = cfg.position_std_m  # each standalone fix's own white noise, 0.17 m
    standalone = math.sqrt(2 * (0.25 * 0.7**2 + white**2))
    assert (e["alone"] - e["base"]).std(axis=0) == pytest.approx([standalone] * 2, rel=0.06)
    rtk = math.hypot(white, 0.02)  # the base's fix carries its white noise; the rover's bias not
    assert (e["rover"] - e["base"]).std(axis=0) == pytest.approx([rtk] * 2, rel=0.03)
    assert np.allclose(rover.bias, base.bias)


def test_a_moving_base_named_wrongly_is_refused_with_its_field():
    from encircle.errors import ScenarioError

    for value, says in (
        ("nope", "'nope' is not another vehicle (others: iris)"),
        ("medusa", "'medusa' is not another vehicle"),
    ):
        with pytest.raises(ScenarioError, match=r"vehicles\[1\]\.sensors\.gnss\.moving_base"):
            load_scenario("paper-encircle", [f"vehicles[1].sensors.gnss.moving_base={value}"])
        with pytest.raises(ScenarioError, match=re.escape(says)):
            load_scenario("paper-encircle", [f"vehicles[1].sensors.gnss.moving_base={value}"])
    with pytest.raises(ScenarioError, match="a moving base must be a standalone receiver"):
        load_scenario(
            "paper-encircle",
            [
                "vehicles[0].sensors.gnss.moving_base=medusa",
                "vehicles[1].sensors.gnss.moving_base=iris",
            ],
        )


def test_a_base_listed_after_its_rover_is_built_first_and_the_team_keeps_its_order():
    sc = load_scenario("paper-encircle", ["vehicles[0].sensors.gnss.moving_base=medusa"])
    sim = Simulation(sc)
    assert [a.name for a in sim.agents] == ["iris", "medusa"]
    assert [a.agent_id for a in sim.agents] == [0, 1]
    drone, vessel = sim.by_name["iris"].gnss, sim.by_name["medusa"].gnss
    assert np.any(vessel.bias != 0) and np.array_equal(drone.bias, vessel.bias)


def test_a_vessel_on_the_drones_moving_base_follows_the_drones_biased_path_onto_the_boundary():
    """The end-to-end counterpart of the biased-drone test above: the drone's receiver carries a
    slow error of a few metres (drawn once, a correlation time of months), so the path it
    shares sits that far off the truth. A standalone vessel follows the path there; a vessel
    whose receiver has the drone as its moving base is off by the same error, and so lies where
    the unbiased team puts it."""
    base = [
        "outputs.animation=false",
        "simulation.navigation=ideal",
        "vehicles[0].camera.render.mode=geometry",
    ]
    bias = [
        "vehicles[0].sensors.gnss.bias_std_m=3.0",
        "vehicles[0].sensors.gnss.bias_correlation_s=1e7",
    ]
    rtk = ["vehicles[1].sensors.gnss.moving_base=iris"]
    signed, drone_bias = {}, None
    for label, extra in (("plain", []), ("alone", bias), ("rtk", [*bias, *rtk])):
        sc = load_scenario("paper-encircle", [*base, *extra], seed=0, duration_s=300.0)
        sim = Simulation(sc)
        result = sim.run()
        rec = result.encircling
        assert rec is not None and rec.detected_at_s is not None
        late = result.series["medusa"]["t"] > rec.detected_at_s + 60.0
        signed[label] = np.asarray(rec.signed_distance["medusa"])[late]
        if label == "rtk":
            drone_bias = sim.by_name["iris"].gnss.bias
    assert drone_bias is not None
    size = float(np.hypot(*drone_bias[:2]))
    n = min(len(v) for v in signed.values())
    moved = {k: np.median(np.abs(signed[k][:n] - signed["plain"][:n])) for k in ("alone", "rtk")}
    # measured, median |shift| against the unbiased run / the bias's size: seed 0 (3.64 m)
    # 2.39 m alone and 0.133 m on the base; seed 1 (0.58 m) 0.63 and 0.078 m; seed 2 (2.60 m)
    # 2.47 and 0.078 m. Alone the vessel moves by |b| x |n . b/|b||, 0.66-1.08 |b| here
    assert size == pytest.approx(3.64, abs=0.01)
    assert moved["alone"] == pytest.approx(2.39, abs=0.3)
    assert moved["rtk"] < 0.2
