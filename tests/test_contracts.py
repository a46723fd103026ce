"""Every registered implementation of every plug-in kind passes the same checks.

Like rotorpy's controller templates: the built-in parts, the example plug-ins of
``examples/plugins`` and any installed entry point run through one behavioural check per kind
(a vessel model tracks its references and drifts with the current; a detector finds the edge
of a red disc and nothing in an empty sea; a spill model drifts and keeps its boundary; ...).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from encircle import registry
from encircle.config.loading import load_scenario
from encircle.control.gains import (
    ASVPathFollowingGains,
    DisturbanceObserverGains,
    QuadrotorPathFollowingGains,
)
from encircle.geometry.formation import SpeedProfile
from encircle.geometry.paths import Elevated, Line
from encircle.perception.camera import Camera, CameraPose
from encircle.perception.rendering import render_polygons
from encircle.sim.context import Environment, NullNetwork, TickContext
from encircle.vehicles.asv import ASVKinematic, ASVLimits, ASVState
from encircle.vehicles.params.iris import IRIS
from encircle.vehicles.params.medusa import MEDUSA
from encircle.vehicles.quadrotor import QuadrotorState
from encircle.world.spill import SpillFieldConfig

PLUGINS = Path(__file__).parent.parent / "examples" / "plugins"
registry.register(
    "detector",
    "example_lab",
    registry.resolve("detector", f"{PLUGINS / 'lab_detector.py'}:LabDetector"),
)
registry.register(
    "vessel_model",
    "example_first_order",
    registry.resolve("vessel_model", f"{PLUGINS / 'first_order_boat.py'}:FirstOrderBoat"),
)


def implementations(kind: str) -> list[str]:
    return registry.names(kind)


def test_every_kind_has_implementations_and_examples_are_among_them():
    for kind in registry.KINDS:
        assert implementations(kind), kind
    assert "example_lab" in implementations("detector")
    assert "example_first_order" in implementations("vessel_model")


# -- vessel models ---------------------------------------------------------------------------
def _vessel(name: str, state: ASVState, dt: float = 0.01):
    return registry.build(
        "vessel_model", name, state=state, limits=ASVLimits(), physics_dt=dt, params=MEDUSA
    )


def _drive(model, seconds: float, current=(0.0, 0.0), dt: float = 0.01) -> None:
    for k in range(round(seconds / dt)):
        if k % 10 == 0:
            model.inner_loop(0.1)
        model.step(dt, current)


@pytest.mark.parametrize("name", implementations("vessel_model"))
def test_vessel_model_tracks_references_and_drifts_with_the_current(name):
    model = _vessel(name, ASVState())
    model.set_reference(0.5, 0.0)
    _drive(model, 60.0)
    s = model.state
    assert abs(s.u - 0.5) < 0.05 and abs(s.psi) < 1e-6 and abs(s.y) < 1e-6
    assert 25.0 < s.x < 30.0  # 0.5 m/s for 60 s, less the spin-up
    model.set_reference(0.5, 0.2)
    _drive(model, 40.0)
    assert abs(model.state.r - 0.2) < 0.03  # a steady turn at the commanded rate
    drifting = _vessel(name, ASVState())
    drifting.set_reference(0.0, 0.0)
    _drive(drifting, 20.0, current=(0.2, -0.1))
    assert drifting.state.x == pytest.approx(4.0, abs=0.05)
    assert drifting.state.y == pytest.approx(-2.0, abs=0.05)


@pytest.mark.parametrize("name", implementations("vessel_model"))
def test_vessel_model_respects_its_limits(name):
    model = _vessel(name, ASVState())
    model.set_reference(5.0, 3.0)
    _drive(model, 60.0)
    lim = ASVLimits()
    assert model.state.u <= lim.surge_max_mps + 0.02
    assert abs(model.state.r) <= lim.yaw_rate_max_rps + 0.02
    assert all(math.isfinite(v) for v in vars(model.state).values())


# -- aircraft models -------------------------------------------------------------------------
@pytest.mark.parametrize("name", implementations("aircraft_model"))
def test_aircraft_model_hovers_and_accelerates_as_asked(name):
    state = QuadrotorState(position=np.array([0.0, 0.0, 30.0]))
    model = registry.build("aircraft_model", name, state=state, params=IRIS)
    model.set_reference(np.zeros(3), 0.0)
    for _ in range(500):
        model.step(0.01)
    assert np.linalg.norm(model.state.position - [0.0, 0.0, 30.0]) < 0.05
    model.set_reference(np.array([1.0, 0.0, 0.0]), 0.5)
    for _ in range(300):
        model.step(0.01)
    np.testing.assert_allclose(model.acceleration(), [1.0, 0.0, 0.0], atol=0.02)
    assert abs(model.state.yaw - 0.5) < 0.01


# -- guidance laws ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", implementations("vessel_guidance"))
def test_vessel_guidance_converges_on_a_line(name):
    path = Line((0.0, 0.0), (200.0, 0.0))
    profile = SpeedProfile(path, 0.5)
    law = registry.build(
        "vessel_guidance",
        name,
        path=path,
        speed_profile=profile,
        gains=ASVPathFollowingGains(),
        gamma0=0.0,
    )
    boat = ASVKinematic(ASVState(x=0.0, y=6.0, psi=1.0))
    for _ in range(1200):  # 120 s at 10 Hz
        s = boat.state
        cmd = law.step((s.x, s.y), s.psi, (s.u, s.v), (0.0, 0.0), 0.1)
        boat.set_reference(cmd.surge_mps, cmd.yaw_rate_rps)
        for _ in range(10):
            boat.step(0.01, (0.0, 0.0))
    assert abs(boat.state.y) < 0.05  # on the line
    assert abs(law.gamma_dot * 200.0 - 0.5) < 0.02  # the virtual target at the desired speed


@pytest.mark.parametrize("name", implementations("aircraft_guidance"))
def test_aircraft_guidance_converges_on_a_line(name):
    path = Elevated(Line((0.0, 0.0), (200.0, 0.0)), 30.0)
    profile = SpeedProfile(path, 0.5)
    law = registry.build(
        "aircraft_guidance",
        name,
        path=path,
        speed_profile=profile,
        gains=QuadrotorPathFollowingGains(),
        observer_gains=DisturbanceObserverGains(),
        gamma0=0.0,
    )
    p, v = np.array([0.0, 5.0, 28.0]), np.zeros(3)
    d = np.array([0.5, -0.3, 0.0])  # a constant wind acceleration the observer must learn
    for _ in range(3000):  # 60 s at 50 Hz, double integrator
        cmd = law.step(p, v, 0.02)
        v = v + (np.asarray(cmd.accel_mps2) + d) * 0.02
        p = p + v * 0.02
    assert abs(p[1]) < 0.05 and abs(p[2] - 30.0) < 0.05
    np.testing.assert_allclose(law.disturbance_estimate, d, atol=0.05)


# -- detectors -------------------------------------------------------------------------------
@pytest.mark.parametrize("name", implementations("detector"))
def test_detector_finds_a_disc_edge_and_nothing_in_an_empty_sea(name):
    detector = registry.build("detector", name)
    camera = Camera()
    pose = CameraPose((0.0, 0.0, 30.0), yaw=0.0)
    empty = render_polygons(camera, pose, [], np.random.default_rng(0))
    assert len(detector.detect(empty).pixels) == 0
    centre, radius = np.array([40.0, 0.0]), 8.0
    ang = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    disc = centre + radius * np.column_stack((np.cos(ang), np.sin(ang)))
    image = render_polygons(camera, pose, [disc], np.random.default_rng(0))
    det = detector.detect(image)
    assert len(det.pixels) > 100 and np.all(np.isfinite(det.pixels))
    points, _ = camera.pixel_to_plane(det.pixels, pose)
    distance = np.abs(np.hypot(*(points - centre).T) - radius)
    assert np.median(distance) < 0.2 and np.max(distance) < 0.8
    assert det.region_centroid is not None
    centroid, _ = camera.pixel_to_plane(det.region_centroid[None], pose)
    assert np.hypot(*(centroid[0] - centre)) < radius  # the region lies inside the disc
    noise = np.random.default_rng(1).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    assert np.all(np.isfinite(detector.detect(cv2.GaussianBlur(noise, (5, 5), 0)).pixels))


# -- spill models ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", implementations("spill_model"))
def test_spill_model_drifts_and_keeps_its_boundary(name):
    square = np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 20.0], [0.0, 20.0]])
    spill = registry.build(
        "spill_model",
        name,
        outline=square,
        config=SpillFieldConfig(diffusivity_m2ps=0.0),
        current=(0.1, -0.05),
        wind=(0.0, 0.0),
    )
    area0 = _area(spill.boundary()[0])
    for _ in range(100):
        spill.step(1.0)
    ring = spill.boundary()[0]
    np.testing.assert_allclose(ring.mean(axis=0), [15.0 + 10.0, 10.0 - 5.0], atol=0.3)
    assert abs(_area(ring) - area0) / area0 < 0.02
    assert spill.concentration([[25.0, 5.0]])[0] > 0.9
    assert spill.concentration([[0.0, 40.0]])[0] < 0.01


def _area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


# -- missions --------------------------------------------------------------------------------
MISSION_SCENARIO = {"follow": "paper-lawnmower-quad-2asv", "encircle": "paper-encircle"}


@pytest.mark.parametrize("name", implementations("mission"))
def test_mission_gives_a_reference_and_runs_ticks(name):
    from encircle.sim.engine import Simulation

    sc = load_scenario(MISSION_SCENARIO.get(name, "paper-encircle"), duration_s=5.0)
    data = sc.model_dump(mode="json")
    data["mission"]["kind"] = name
    sim = Simulation(type(sc).model_validate(data))
    mission = sim.mission
    assert mission.reference() is sim.reference
    p = mission.reference().position(0.0)
    assert np.all(np.isfinite(p))
    ctx = TickContext(0, 0.0, 0.01, NullNetwork())
    mission.on_tick(ctx)
    assert mission.done() in (False, True)
    result = sim.run()
    assert result.sim_time_s == 5.0


def test_a_part_that_breaks_its_contract_is_refused():
    from encircle.errors import PluginError

    class NoStep:
        def __init__(self, state):
            self.state = state

        def set_reference(self, surge_mps, yaw_rate_rps):
            pass

    registry.register("vessel_model", "broken", NoStep)
    try:
        with pytest.raises(PluginError, match="missing: inner_loop, step"):
            registry.validate("vessel_model", registry.PluginSpec(type="broken"), "model")
    finally:
        registry.KINDS["vessel_model"].added.pop("broken")
    with pytest.raises(PluginError, match="not a known vessel model"):
        registry.resolve("vessel_model", "nope")
    with pytest.raises(PluginError, match="cannot import"):
        registry.resolve("vessel_model", "no_such_module_xyz:Boat")


def test_an_installed_entry_point_is_found(tmp_path, monkeypatch):
    """A package that declares ``[project.entry-points."encircle.detector"]`` is found by
    name, without an import path in the scenario."""
    (tmp_path / "thermal_pkg.py").write_text(
        "from encircle.perception.detection import RedThresholdCanny\n"
        "class ThermalDetector(RedThresholdCanny):\n    pass\n"
    )
    info = tmp_path / "thermal_pkg-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: thermal-pkg\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[encircle.detector]\nthermal = thermal_pkg:ThermalDetector\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "thermal" in registry.names("detector")
    detector = registry.build("detector", "thermal")
    assert type(detector).__name__ == "ThermalDetector"
    monkeypatch.delitem(sys.modules, "thermal_pkg", raising=False)


def test_environment_is_the_one_current_field():
    env = Environment((0.1, 0.0), ((0.0, -0.01), (0.01, 0.0)), (3.0, 1.0))
    assert env.current_at((10.0, 20.0)) == pytest.approx((0.1 - 0.2, 0.1))
    u, v = env.current_field(np.array([10.0]), np.array([20.0]), 0.0)
    assert (float(u[0]), float(v[0])) == pytest.approx((0.1 - 0.2, 0.1))
