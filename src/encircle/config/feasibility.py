"""Can a scenario finish, fit in memory and work at all? Checked at load, before simulating.

Valid fields can still make an impossible mission: a thrust that cannot lift the drone, a
current faster than the vessels, a camera that sees nothing within the planner's range, a run
that would take years or a raster that cannot fit. What can never work is refused (a
:class:`ScenarioError` naming the field and the estimate); what is valid but unwise is returned
as warnings, which the command line prints and ``metrics.json`` records.

The cost model is measured on this project's 2-core reference machine (``encircle bench``); it
is an order of magnitude, used only to tell minutes from years.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.ops import polylabel

from encircle.config.scenario import ASVSpec, QuadrotorSpec, Scenario, spill_outline
from encircle.errors import OutlineError, ScenarioError

#: wall time per vehicle per physics step [s] (paper-pf-asv: about 40 us, with recording)
VEHICLE_STEP_S = 50e-6
#: wall time per boundary point per spill update, and per point and curvature sub-step [s]
SPILL_POINT_S, SPILL_SUBSTEP_S = 2e-6, 1e-7
#: wall time per raster cell per spill update (semi-Lagrangian step and Gaussian filter) [s]
RASTER_CELL_S = 1e-7
#: bytes per raster cell held at once (concentration, grids, back-traced coordinates)
RASTER_CELL_BYTES = 8 * 8
#: refuse beyond these; warn beyond a tenth of them
MAX_WALL_S = 48 * 3600.0
MAX_MEMORY_BYTES = 8 * 2**30
G = 9.81


def _duration(seconds: float) -> str:
    for unit, size in (("years", 3.156e7), ("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def check_feasibility(scenario: Scenario) -> list[str]:
    """Warnings for ``scenario``; raises :class:`ScenarioError` for what cannot work."""
    warnings: list[str] = []
    outline = _outline(scenario, warnings)
    _check_cost(scenario, outline, warnings)
    for i, v in enumerate(scenario.vehicles):
        if isinstance(v, QuadrotorSpec):
            _check_lift(v, i, warnings)
        elif isinstance(v, ASVSpec):
            _check_headway(scenario, v, i, warnings)
    if outline is not None and scenario.mission.kind == "encircle":
        _check_camera_and_spill(scenario, outline, warnings)
        _check_formation(scenario, outline)
    warnings += ignored_fields(scenario)
    return warnings


def _outline(scenario: Scenario, warnings: list[str]) -> np.ndarray | None:
    if scenario.spill is None:
        return None
    try:
        return spill_outline(scenario, warnings)[0]
    except OutlineError as exc:
        raise ScenarioError(f"spill.outline: {exc}") from None


def _check_cost(scenario: Scenario, outline: np.ndarray | None, warnings: list[str]) -> None:
    sim = scenario.simulation
    steps = scenario.duration_s * sim.physics_hz
    wall = steps * len(scenario.vehicles) * VEHICLE_STEP_S
    memory = 0.0
    spill = scenario.spill
    if spill is not None and outline is not None:
        updates = scenario.duration_s * spill.update_hz
        ring = shapely.Polygon(outline)
        span = float(np.min(np.ptp(outline, axis=0)))
        if spill.resolution_m * 4 > span:
            raise ScenarioError(
                f"spill.resolution_m: {spill.resolution_m:g} m is too coarse for a spill "
                f"{span:.3g} m across (at most a quarter of it)"
            )
        if spill.model.type == "advection_diffusion":
            lo, hi = outline.min(axis=0), outline.max(axis=0)
            cells = float(np.prod((hi - lo + 2 * spill.margin_m) / spill.resolution_m + 1))
            memory = cells * RASTER_CELL_BYTES
            wall += updates * cells * RASTER_CELL_S
        else:
            points = ring.length / spill.resolution_m
            h = spill.resolution_m
            dt = 1.0 / spill.update_hz
            sub = max(1.0, math.ceil(dt * spill.diffusivity_m2ps / (0.2 * h * h)))
            wall += updates * points * (SPILL_POINT_S + sub * SPILL_SUBSTEP_S)
    if memory > MAX_MEMORY_BYTES:
        raise ScenarioError(
            f"spill.resolution_m: {spill.resolution_m:g} m over this spill needs about "  # type: ignore[union-attr]
            f"{memory / 2**30:.3g} GiB for the raster; the limit is "
            f"{MAX_MEMORY_BYTES / 2**30:.0f} GiB: coarsen the resolution or use the "
            "lagrangian model"
        )
    if wall > MAX_WALL_S:
        raise ScenarioError(
            f"duration_s: {scenario.duration_s:g} s at {sim.physics_hz:g} Hz with "
            f"{len(scenario.vehicles)} vehicle(s) (spill.resolution_m "
            f"{spill.resolution_m if spill else '-'}) would take about {_duration(wall)} to "
            f"simulate; the limit is {_duration(MAX_WALL_S)}: shorten the run, lower the rates "
            "or coarsen the spill"
        )
    if wall > MAX_WALL_S / 10:
        warnings.append(f"the run may take about {_duration(wall)} to simulate")
    if memory > MAX_MEMORY_BYTES / 10:
        warnings.append(f"the spill raster needs about {memory / 2**30:.2g} GiB")


def _check_lift(v: QuadrotorSpec, i: int, warnings: list[str]) -> None:
    weight = v.params.mass_kg * G
    if v.params.thrust_max_n <= weight:
        raise ScenarioError(
            f"vehicles[{i}].params.thrust_max_n: {v.params.thrust_max_n:g} N cannot lift "
            f"{v.name} ({v.params.mass_kg:g} kg needs more than m g = {weight:.3g} N)"
        )
    if v.params.thrust_max_n < 1.3 * weight:
        warnings.append(
            f"vehicles[{i}] ({v.name}): thrust_max_n {v.params.thrust_max_n:g} N leaves under "
            f"30 % over its weight ({weight:.3g} N) to tilt and climb"
        )


def _check_headway(scenario: Scenario, v: ASVSpec, i: int, warnings: list[str]) -> None:
    current = math.hypot(*scenario.world.current)
    top = v.limits.surge_max_mps
    if current >= top:
        raise ScenarioError(
            f"world.current: {current:.3g} m/s is at least {v.name}'s top surge speed "
            f"(vehicles[{i}].limits.surge_max_mps = {top:g} m/s): it cannot make headway"
        )
    if current > 0.6 * top:
        warnings.append(
            f"world.current {current:.3g} m/s is over 60 % of {v.name}'s top speed {top:g} m/s: "
            "against it the vessel cannot keep the mission's speed"
        )


def _check_camera_and_spill(scenario: Scenario, outline: np.ndarray, warnings: list[str]) -> None:
    from encircle.perception.camera import CameraPose, drone_camera

    drone = next((v for v in scenario.vehicles if isinstance(v, QuadrotorSpec)), None)
    if drone is None:
        return
    camera = drone_camera(drone.camera, scenario.simulation.navigation)
    pose = CameraPose((0.0, 0.0, drone.altitude_m))
    reach = scenario.planner.max_range_m
    nearest = camera.nearest_visible_m(pose)
    if nearest is None:
        raise ScenarioError(
            f"vehicles.{drone.name}.camera.mount: the camera sees no sea surface (it looks at the "
            "sky or the horizon)"
        )
    if nearest > reach:
        raise ScenarioError(
            f"vehicles.{drone.name}.altitude_m: from {drone.altitude_m:g} m the camera's view "
            f"begins {nearest:.0f} m ahead, beyond planner.max_range_m = {reach:g} m: the planner "
            "would discard every point"
        )
    control = drone.altitude_control
    if control.mode == "dynamic":
        top = camera.nearest_visible_m(CameraPose((0.0, 0.0, control.max_m)))
        if top is not None and top > reach:
            raise ScenarioError(
                f"vehicles.{drone.name}.altitude_control.max_m: from {control.max_m:g} m the "
                f"camera's view begins {top:.0f} m ahead, beyond planner.max_range_m = "
                f"{reach:g} m: a climb there would lose every point"
            )
    area = shapely.Polygon(outline).area
    need = scenario.planner.acquisition_min_area_m2
    if area < need:
        raise ScenarioError(
            f"spill: its area {area:.3g} m^2 is below planner.acquisition_min_area_m2 = "
            f"{need:g} m^2: the drone would never accept a sighting"
        )


def _check_formation(scenario: Scenario, outline: np.ndarray) -> None:
    """A vessel offset towards the spill by more than the spill's inscribed radius would have
    to sail on the far side of it."""
    poly = shapely.Polygon(outline)
    inner = polylabel(poly, tolerance=0.5).distance(poly.exterior)
    inward_sign = -1.0 if scenario.mission.spill_side == "right" else 1.0  # mu_y is to the left
    for i, v in enumerate(scenario.vehicles):
        if not isinstance(v, ASVSpec):
            continue
        inward = inward_sign * v.mu[1]
        if inward > inner:
            raise ScenarioError(
                f"vehicles[{i}].mu: an offset of {inward:g} m into the spill is wider than the "
                f"spill (its largest inscribed circle has radius {inner:.1f} m)"
            )


def ignored_fields(scenario: Scenario) -> list[str]:
    """Fields set away from their defaults that this scenario then does not use."""
    out: list[str] = []
    spill = scenario.spill
    if spill is not None:
        defaults = type(spill)()
        if spill.outline is not None:
            for name in ("length_m", "width_m", "center", "rotation_deg", "crease_depth"):
                if getattr(spill, name) != getattr(defaults, name):
                    out.append(f"spill.{name} is ignored: the spill comes from spill.outline")
        if spill.model.type == "lagrangian":
            for name in ("margin_m", "threshold", "edge_width_m"):
                if getattr(spill, name) != getattr(defaults, name):
                    out.append(
                        f"spill.{name} is ignored by the lagrangian spill model (it is used by "
                        "advection_diffusion)"
                    )
    mission = scenario.mission
    if mission.kind == "encircle" and mission.search.auto:
        defaults_mission = type(mission)()
        if mission.path != defaults_mission.path:
            out.append(
                "mission.path is ignored: mission.search.auto lays the search out from the report"
            )
    return out
