"""Every field of every scenario section reaches the component it configures.

For each leaf of a full scenario (paper-encircle with a link override and a fault), a valid
non-default value is set, the simulation is built, and the component that the field configures
is asked what it holds. A field nobody reads, or one wired to the wrong place (the planner's
settings once went in by position and ``mission.speed_mps`` landed in ``consistency_span_m``),
fails here. A new field fails too until it is wired and listed below.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from encircle import registry
from encircle.analysis.metrics import mission_metrics
from encircle.config.loading import load_scenario, validate_scenario
from encircle.control.asv_path_following import ASVPathFollowing
from encircle.control.quadrotor_path_following import QuadrotorPathFollowing
from encircle.errors import ScenarioError
from encircle.perception.detection import RedThresholdCanny
from encircle.sim.engine import Simulation
from encircle.vehicles.quadrotor import Quadrotor
from encircle.world.boundary_spill import LagrangianSpill


class _Aircraft(Quadrotor):
    pass


class _AircraftLaw(QuadrotorPathFollowing):
    pass


class _VesselLaw(ASVPathFollowing):
    pass


class _Detector(RedThresholdCanny):
    pass


class _Spill(LagrangianSpill):
    pass


ALTERNATIVES = {
    ("aircraft_model", "px4_lag"): ("wiring_aircraft", _Aircraft),
    ("aircraft_guidance", "lyapunov"): ("wiring_aircraft_law", _AircraftLaw),
    ("vessel_guidance", "lyapunov"): ("wiring_vessel_law", _VesselLaw),
    ("detector", "red_hsv_canny"): ("wiring_detector", _Detector),
    ("spill_model", "lagrangian"): ("wiring_spill", _Spill),
}
for (kind, _), (name, factory) in ALTERNATIVES.items():
    registry.register(kind, name, factory)


#: fields whose test starts from a base of its own (``base_data(path)``)
OWN_BASE = (("network", "default_link"), ("mission", "formation", "curvature_limit"))


def _own_base(path: tuple) -> tuple:
    return next((p for p in OWN_BASE if path[: len(p)] == p), ())


def base_data(path: tuple = ()) -> dict:
    data = load_scenario("paper-encircle").model_dump(mode="json")
    if path[:2] != ("network", "default_link"):  # an override would hide the default link
        data["network"]["links"] = [{"between": ["iris", "medusa"], "latency_s": 0.1}]
    if _own_base(path) != ("mission", "formation", "curvature_limit"):
        # the smoothing rule, whatever the default: under constrain every build fits the
        # vessel's search path with the curvature QP (0.3-2 s; 609 s for this test)
        data["mission"]["formation"]["curvature_limit"] = "smooth"
    data["faults"] = [{"kind": "glare", "start_s": 5.0, "duration_s": 2.0}]
    # a charted buoy far off, so that the vessel's keep-out zone is built
    data["world"]["obstacles"] = [{"name": "buoy", "center": [300.0, 300.0], "radius_m": 1.0}]
    return data


def leaves(node: Any, path: tuple = ()):
    """Leaf paths; lists are values, except the vehicles; a path spec is one value."""
    if isinstance(node, dict) and path != ("mission", "path"):
        for key, value in node.items():
            yield from leaves(value, (*path, key))
    elif isinstance(node, list) and path == ("vehicles",):
        for i, value in enumerate(node):
            yield from leaves(value, (*path, i))
    else:
        yield path


def _get(data: dict, path: tuple) -> Any:
    for p in path:
        data = data[p]
    return data


def _set(data: dict, path: tuple, value: Any) -> None:
    for p in path[:-1]:
        data = data[p]
    data[path[-1]] = value


# -- values to try ---------------------------------------------------------------------------
SPECIAL: dict[tuple, list] = {
    ("mission", "kind"): ["follow"],
    ("simulation", "navigation"): ["ideal"],
    ("mission", "path"): [{"type": "circle", "center": [3.0, 4.0], "radius_m": 70.0}],
    ("mission", "spill_side"): ["left"],
    ("vehicles", 0, "sensors", "gnss", "moving_base"): ["medusa"],
    ("vehicles", 1, "sensors", "gnss", "moving_base"): ["iris"],
    ("world", "origin"): [{"lat": 38.7, "lon": -9.1}],
    ("coordination", "mode"): ["continuous"],
    ("coordination", "edges"): [[["iris", "medusa", 2.5]]],
    ("network", "links"): [[{"between": ["iris", "medusa"], "latency_s": 0.3}]],
    ("faults",): [[{"kind": "pixel_noise", "start_s": 1.0, "fraction": 0.02}]],
    ("name",): ["renamed"],
    ("spill", "outline"): ["OUTLINE"],
    ("vehicles", 0, "camera", "render", "mode"): ["geometry"],
    ("vehicles", 0, "camera", "distortion"): [{"k1": -0.1, "k2": 0.01}],
    ("mission", "formation", "kind"): ["paper"],
    # both ways, so that the test holds whichever rule is the default
    ("mission", "formation", "curvature_limit"): ["constrain", "smooth"],
    ("mission", "formation", "targets"): ["closed"],
    ("planner", "curvature_limit"): ["constrain", "refuse"],
    ("planner", "drift_registration"): ["predicted", "nearest"],
    ("mission", "team", "deploy"): ["stations"],
    ("vehicles", 0, "altitude_control", "mode"): ["dynamic"],
    ("vehicles", 0, "camera", "gimbal", "mode"): ["tilt"],
    ("vehicles", 0, "camera", "gimbal", "when_lost"): ["sweep"],
    ("world", "obstacles"): [[{"name": "quay", "points": [[250, 250], [400, 250], [400, 260]]}]],
    # wider than the formation's 4 m, so that it binds
    ("vehicles", 1, "limits", "turning_radius_m"): [9.0],
}


def _renamed(data: Any, old: str, new: str) -> Any:
    """The scenario with a vehicle renamed everywhere it is named (values, not keys)."""
    if isinstance(data, dict):
        return {k: _renamed(v, old, new) for k, v in data.items()}
    if isinstance(data, list):
        return [_renamed(v, old, new) for v in data]
    return new if data == old else data


def candidates(path: tuple, default: Any) -> list:
    if path[-1] == "name" and path[0] == "vehicles":
        return [f"{default}-renamed"]
    if path in SPECIAL:
        return SPECIAL[path]
    leaf = path[-1]
    if path == ("spill", "model", "type"):
        return ["wiring_spill"]
    if path[-2:-1] in (("model",), ("guidance",), ("detector",)) and leaf == "type":
        kind = {
            ("vehicles", 0, "model"): "aircraft_model",
            ("vehicles", 0, "guidance"): "aircraft_guidance",
            ("vehicles", 1, "model"): "vessel_model",
            ("vehicles", 1, "guidance"): "vessel_guidance",
            ("vehicles", 0, "detector"): "detector",
        }[path[:-1]]
        if (kind, default) in ALTERNATIVES:
            return [ALTERNATIVES[(kind, default)][0]]
        return ["kinematic"]
    if isinstance(default, bool):
        return [not default]
    if leaf == "frame":
        return ["world"]
    if isinstance(default, int):
        return [default * 2, default + 1, default - 1, max(default // 2, 1)]
    if isinstance(default, float):
        if default == 0.0:
            return [0.3, 0.05, -0.3]
        return [default * 2.0, default * 0.5, default * 1.25, default * 0.8, default + 0.1]
    if default is None:
        return [5.0, 0.5]
    if isinstance(default, list) and default and all(isinstance(x, int | float) for x in default):
        return [[x + 0.7 for x in default], [x * 0.5 for x in default]]
    if isinstance(default, list) and default and isinstance(default[0], list):
        return [[[x + 0.001 for x in row] for row in default]]
    raise KeyError(f"no candidate values for {path} (default {default!r})")


# -- what the built components hold ----------------------------------------------------------
def _quad(sim):
    return sim.agents[0]


def _asv(sim):
    return sim.agents[1]


def _link(sim):
    return sim.network.link_config("iris", "medusa")


SECTIONS = {
    ("simulation",): None,
    ("world",): None,
    ("world", "gusts"): lambda sim: sim.environment.gusts.config,
    ("mission", "search"): lambda sim: sim.mission.search,
    ("mission", "formation"): lambda sim: _asv(sim).offset_builder.config,
    # the perimeter team and the spray model are built only when on: the mission holds them
    ("mission", "team"): lambda sim: sim.mission.team_config,
    ("mission", "dispersant"): lambda sim: sim.mission.dispersant_config,
    ("vehicles", 0, "gains", "kp"): lambda sim: _quad(sim).law.gains.kp,
    ("vehicles", 0, "gains", "kv"): lambda sim: _quad(sim).law.gains.kv,
    ("vehicles", 0, "gains", "k1"): lambda sim: _quad(sim).law.gains.k1,
    ("vehicles", 0, "gains"): lambda sim: _quad(sim).law.gains,
    ("vehicles", 0, "observer", "kd"): lambda sim: _quad(sim).law.observer.gains.kd,
    ("vehicles", 0, "observer"): lambda sim: _quad(sim).law.observer.gains,
    ("vehicles", 0, "params"): lambda sim: _quad(sim).model.params,
    ("vehicles", 0, "sensors", "gnss"): lambda sim: _quad(sim).gnss.config,
    ("vehicles", 0, "sensors", "imu"): lambda sim: _quad(sim).imu.config,
    ("vehicles", 0, "sensors", "ahrs"): lambda sim: _quad(sim).ahrs.config,
    ("vehicles", 0, "sensors", "baro"): lambda sim: _quad(sim).baro.config,
    ("vehicles", 0, "camera", "intrinsics"): lambda sim: sim.mission.camera.intrinsics,
    ("vehicles", 0, "camera", "mount"): lambda sim: sim.mission.camera.mount,
    ("vehicles", 0, "camera", "render"): lambda sim: sim.mission.camera_sensor.renderer.config,
    ("vehicles", 0, "detector"): lambda sim: sim.mission.follower.detector,
    ("vehicles", 0, "altitude_control"): lambda sim: sim.mission.follower.altitude.config,
    ("vehicles", 0, "camera", "gimbal"): lambda sim: sim.mission.follower.gimbal.config,
    ("vehicles", 1, "gains", "kp"): lambda sim: _asv(sim).law.gains.kp,
    ("vehicles", 1, "gains"): lambda sim: _asv(sim).law.gains,
    ("vehicles", 1, "observer"): lambda sim: _asv(sim).observer.gains,
    ("vehicles", 1, "limits"): lambda sim: _asv(sim).model.limits,
    ("vehicles", 1, "medusa"): lambda sim: _asv(sim).model.params,
    ("vehicles", 1, "sensors", "gnss"): lambda sim: _asv(sim).gnss.config,
    ("vehicles", 1, "sensors", "dvl"): lambda sim: _asv(sim).dvl_sensor.config,
    ("vehicles", 1, "sensors", "ahrs"): lambda sim: _asv(sim).ahrs.config,
    ("coordination", "gains"): lambda sim: _asv(sim).coordinator.gains,
    ("network", "default_link"): _link,
    ("planner",): lambda sim: sim.mission.follower.planner.config,
}


def _outline_print(sim) -> float:
    return round(float(np.abs(sim.mission.outline).sum()), 6)


def _pose(agent):
    s = agent.state
    if agent.kind == "asv":
        return [s.x, s.y, s.psi]
    return [float(s.position[0]), float(s.position[1]), s.yaw]


#: leaves held by several components or under another name: each must hold the value set
HOLDS = {
    ("duration_s",): lambda sim: [sim.duration_s],
    ("vehicles", 0, "camera", "time_offset_s"): lambda sim: [sim.mission.time_offset_s],
    ("vehicles", 0, "camera", "latency_s"): lambda sim: [
        sim.mission.latency_ticks / sim.physics_hz
    ],
    ("name",): lambda sim: [sim.scenario.name],
    ("simulation", "physics_hz"): lambda sim: [sim.physics_hz],
    ("simulation", "record_hz"): lambda sim: [sim.physics_hz / sim.record_period],
    ("simulation", "sensor_noise"): lambda sim: [s.enabled for s in _sensors(sim)],
    ("world", "current"): lambda sim: [sim.environment.current],
    ("world", "wind"): lambda sim: [sim.environment.wind, sim.mission.spill.wind],
    ("mission", "speed_mps"): lambda sim: [
        sim.profile.speed_mps,
        sim.mission.follower.planner.travel_speed_mps,
    ],
    ("mission", "laps"): lambda sim: [sim.mission.target_laps],
    ("mission", "spill_side"): lambda sim: [sim.mission.follower.planner.spill_side],
    ("vehicles", 0, "name"): lambda sim: [_quad(sim).name],
    ("vehicles", 1, "name"): lambda sim: [_asv(sim).name],
    ("vehicles", 0, "altitude_m"): lambda sim: [_quad(sim).path.altitude],
    # a vessel's formation is built from mu_x (lag) and mu_y (offset); mu_z has no use on water
    ("vehicles", 1, "mu"): lambda sim: [
        [_asv(sim).offset_builder.lag_m, _asv(sim).offset_builder.distance_m, _asv(sim).spec.mu[2]]
    ],
    ("vehicles", 0, "disturbance_mps2"): lambda sim: [_quad(sim).model.disturbance],
    ("vehicles", 0, "initial", "gamma"): lambda sim: [_quad(sim).law.gamma],
    ("vehicles", 1, "initial", "gamma"): lambda sim: [_asv(sim).law.gamma],
    ("seed",): lambda sim: [int(_asv(sim).gnss.rng.bit_generator.seed_seq.entropy)],
    # the keep-out zone round the charted obstacles is built with them
    ("vehicles", 1, "limits", "keep_out_m"): lambda sim: [
        _asv(sim).keep_out.keep_out_m,
        _asv(sim).offset_builder.keep_out.keep_out_m,
    ],
    ("mission", "formation", "keep_out_margin_m"): lambda sim: [_asv(sim).keep_out.margin_m],
}
for _leaf in (
    "resolution_m",
    "margin_m",
    "threshold",
    "diffusivity_m2ps",
    "wind_drift_factor",
    "wind_drift_deflection_deg",
    "edge_width_m",
    "spreading_mps",
):
    HOLDS[("spill", _leaf)] = lambda sim, f=_leaf: [getattr(sim.mission.spill.config, f)]


#: leaves whose effect is not a value held as given: the observed effect must change
def _base_of(agent):
    """The name of the vehicle whose receiver ``agent``'s takes its fixes from (or None)."""

    def name(sim):
        base = agent(sim).gnss._moving_base()
        return next((a.name for a in sim.agents if a.gnss is base), None)

    return name


DIRECT = {
    ("faults",): lambda sim: [f.kind for f in sim.faults.faults],
    ("vehicles", 0, "sensors", "gnss", "moving_base"): _base_of(_quad),
    ("vehicles", 1, "sensors", "gnss", "moving_base"): _base_of(_asv),
    ("simulation", "navigation"): lambda sim: _asv(sim).gnss.profile.gnss_bias_std_m,
    ("vehicles", 0, "camera", "misalignment_deg"): lambda sim: (
        sim.mission.camera_sensor.camera.mount.pitch_deg
    ),
    # the lens reaches the planner's (calibrated) camera and the simulated one
    ("vehicles", 0, "camera", "distortion"): lambda sim: [
        c.distortion.coefficients().tolist()
        for c in (sim.mission.camera, sim.mission.camera_sensor.camera)
    ],
    ("world", "current_gradient"): lambda sim: sim.environment.gradient.tolist(),
    # the turning limit binds the vessel's offset path (the wider of it and the formation's)
    ("vehicles", 1, "limits", "turning_radius_m"): lambda sim: (
        _asv(sim).offset_builder.min_radius_m
    ),
    ("world", "origin"): lambda sim: sim.mission.origin,
    # the planner's config holds it; the drift estimator is what must use it
    ("planner", "drift_registration"): lambda sim: (
        sim.mission.follower.drift_estimator.registration
    ),
    ("mission", "kind"): lambda sim: type(sim.mission).__name__,
    ("mission", "path"): lambda sim: sim.reference.position(0.0).tolist(),
    ("vehicles", 0, "mu"): lambda sim: [*_quad(sim).path.planar.mu[:2], _quad(sim).path.altitude],
    ("vehicles", 0, "model", "type"): lambda sim: type(_quad(sim).model).__name__,
    ("vehicles", 1, "model", "type"): lambda sim: type(_asv(sim).model).__name__,
    ("vehicles", 0, "guidance", "type"): lambda sim: type(_quad(sim).law).__name__,
    ("vehicles", 1, "guidance", "type"): lambda sim: type(_asv(sim).law).__name__,
    ("vehicles", 0, "detector", "type"): lambda sim: type(sim.mission.follower.detector).__name__,
    ("vehicles", 0, "rates", "control_hz"): lambda sim: _quad(sim).p_ctrl,
    ("vehicles", 1, "rates", "control_hz"): lambda sim: _asv(sim).p_ctrl,
    ("vehicles", 1, "rates", "inner_loop_hz"): lambda sim: _asv(sim).p_inner,
    ("vehicles", 0, "sensors", "gnss", "rate_hz"): lambda sim: _quad(sim).p_gnss,
    ("vehicles", 1, "sensors", "gnss", "rate_hz"): lambda sim: _asv(sim).p_gnss,
    ("vehicles", 1, "sensors", "dvl", "rate_hz"): lambda sim: _asv(sim).p_dvl,
    ("vehicles", 1, "sensors", "ahrs", "rate_hz"): lambda sim: _asv(sim).p_ahrs,
    ("coordination", "mode"): lambda sim: _asv(sim).coordinator.continuous,
    ("coordination", "edges"): lambda sim: _asv(sim).coordinator.neighbours,
    ("coordination", "trigger_rate_hz"): lambda sim: sim.coord_period,
    ("network", "links"): lambda sim: _link(sim).latency_s,
    ("spill", "model", "type"): lambda sim: type(sim.mission.spill).__name__,
    ("spill", "update_hz"): lambda sim: sim.mission.p_field,
    # the chart reaches the vessel's keep-out zone and the mission's clearance metric
    ("world", "obstacles"): lambda sim: [
        round(float(_asv(sim).keep_out.obstacles.area), 3),
        round(float(sim.mission.chart.area), 3),
    ],
}
for _leaf in ("outline", "length_m", "width_m", "center", "rotation_deg", "crease_depth"):
    DIRECT[("spill", _leaf)] = _outline_print
for _leaf in ("frame", "position", "heading_deg"):
    DIRECT[("vehicles", 0, "initial", _leaf)] = lambda sim: _pose(_quad(sim))
    DIRECT[("vehicles", 1, "initial", _leaf)] = lambda sim: _pose(_asv(sim))

#: read by the run's outputs or its metrics, not by a simulation component: tested below
ELSEWHERE = {
    ("description",): "documentation only",
    ("vehicles", 0, "kind"): "the discriminator of the vehicle type",
    ("vehicles", 1, "kind"): "the discriminator of the vehicle type",
    ("simulation", "convergence_threshold_m"): "metrics: test_thresholds_reach_the_metrics",
    ("coordination", "separation_threshold_m"): "metrics: test_thresholds_reach_the_metrics",
    ("outputs", "mcap"): "runner: test_outputs_settings_reach_the_writers",
    ("outputs", "log_image_every_s"): "runner: test_outputs_settings_reach_the_writers",
    ("outputs", "animation"): "runner: test_outputs_settings_reach_the_writers",
    ("outputs", "figures"): "runner: test_cli.py::test_no_figures_and_no_gif",
    ("outputs", "animation_frames"): "runner: test_outputs_settings_reach_the_writers",
    ("outputs", "time_base"): "the MCAP writer: test_mcap_log.py::test_the_wall_time_base",
    ("outputs", "video"): "the runner: test_encircle_mission.py::test_no_video_when_turned_off",
    # a DDS participant opens sockets: only inside a network namespace (test_dds.py)
    ("network", "transport"): "radio: test_dds.py::test_a_run_over_dds_equals_the_run_in_memory",
    ("network", "dds_domain"): "radio: test_dds.py::test_a_run_over_dds_equals_the_run_in_memory",
}


def _sensors(sim) -> list:
    quad, asv = _quad(sim), _asv(sim)
    return [quad.gnss, quad.imu, quad.ahrs, asv.gnss, asv.dvl_sensor, asv.ahrs]


def observe(sim, path: tuple) -> Any:
    if path in HOLDS:
        return HOLDS[path](sim)
    if path in DIRECT:
        return DIRECT[path](sim)
    for n in range(len(path) - 1, 0, -1):
        getter = SECTIONS.get(path[:n])
        if getter is not None:
            return getattr(getter(sim), path[-1])
    raise KeyError(path)


def _normal(value: Any) -> Any:
    if isinstance(value, tuple | list):
        return [_normal(v) for v in value]
    if isinstance(value, np.ndarray):
        return _normal(value.tolist())
    if isinstance(value, float) and math.isfinite(value):
        return round(value, 9)
    if isinstance(value, dict):
        return {k: _normal(v) for k, v in value.items()}
    return value


@pytest.fixture(scope="module")
def outline_file(tmp_path_factory):
    from encircle.world.shapes import irregular_spill

    path = tmp_path_factory.mktemp("outline") / "slick.csv"
    xy = irregular_spill(90.0, 30.0, center=(10.0, 5.0))
    path.write_text("x,y\n" + "\n".join(f"{x:.3f},{y:.3f}" for x, y in xy))
    return str(path)


def _build(data: dict):
    return Simulation(validate_scenario(data))


def test_every_field_reaches_its_component(outline_file):
    base = base_data()
    default_sim = _build(base)
    own_sims = {p: _build(base_data(p)) for p in OWN_BASE}
    unwired, unchanged = [], []
    checked = 0
    for path in leaves(base):
        if path in ELSEWHERE:
            continue
        own = _own_base(path)
        default = _get(base_data(own) if own else base, path)
        reference = own_sims[own] if own else default_sim
        try:
            before = _normal(observe(reference, path))
        except (KeyError, AttributeError) as exc:
            unwired.append(f"{path}: {exc!r}")
            continue
        for value in candidates(path, default):
            value = outline_file if value == "OUTLINE" else value
            if value == default:
                continue
            data = base_data(path)
            if path == ("mission", "path"):
                data["mission"]["search"]["auto"] = False
            if path == ("mission", "kind"):
                data["faults"] = []  # a camera fault needs the encircling mission
            if path[-1] == "name" and path[0] == "vehicles":
                data = _renamed(data, default, value)
            _set(data, path, value)
            try:
                sim = _build(data)
            except ScenarioError:
                continue  # not a valid value here: try the next
            after = _normal(observe(sim, path))
            held = after if path in HOLDS else [after]
            if after == before:
                unchanged.append(f"{path}: {default!r} -> {value!r} left {before!r}")
            elif path not in DIRECT and any(h != _normal(value) for h in held):
                unchanged.append(f"{path}: set {value!r}, the components hold {after!r}")
            checked += 1
            break
        else:
            unwired.append(f"{path}: no valid non-default value among the candidates")
    assert not unwired, "\n".join(unwired)
    assert not unchanged, "\n".join(unchanged)
    assert checked >= 170


def test_thresholds_reach_the_metrics():
    sc = load_scenario("paper-lawnmower-2asv", duration_s=30.0)
    base = mission_metrics(Simulation(sc).run(), 1.0)
    wide = load_scenario(
        "paper-lawnmower-2asv",
        ["simulation.convergence_threshold_m=100", "coordination.separation_threshold_m=100"],
        duration_s=30.0,
    )
    loose = mission_metrics(Simulation(wide).run(), 1.0)
    assert base["vehicles"]["medusa1"]["convergence_time_s"] > 5.0
    assert loose["vehicles"]["medusa1"]["convergence_time_s"] == 0.0
    assert base["coordination"]["convergence_time_s"] > 5.0
    assert loose["coordination"]["convergence_time_s"] == 0.0


def test_outputs_settings_reach_the_writers(tmp_path):
    from encircle.runner import run_scenario

    sc = load_scenario(
        "paper-encircle",
        ["outputs.mcap=false", "outputs.animation=false"],
        duration_s=3.0,
    )
    run_scenario(sc, tmp_path / "a")
    assert not (tmp_path / "a" / "run.mcap").exists()
    assert not (tmp_path / "a" / "mission.gif").exists()
    sc = load_scenario(
        "paper-encircle",
        ["outputs.animation_frames=3", "outputs.log_image_every_s=1"],
        duration_s=3.0,
    )
    run_scenario(sc, tmp_path / "b")
    from mcap.reader import make_reader
    from PIL import Image

    with open(tmp_path / "b" / "run.mcap", "rb") as fh:
        images = sum(1 for _ in make_reader(fh).iter_messages(topics=["/camera/image"]))
    assert images == 3  # frames at 0, 1, 2 s (every 1 s), not every 5 s
    assert Image.open(tmp_path / "b" / "mission.gif").n_frames == 3
