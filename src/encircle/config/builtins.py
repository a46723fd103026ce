"""Built-in scenarios: the paper's missions, every default explicit (see ``scenarios show``)."""

from __future__ import annotations

from collections.abc import Callable

from encircle.config.scenario import (
    ASVSpec,
    CoordinationSpec,
    InitialSpec,
    MissionSpec,
    QuadrotorSpec,
    Scenario,
    SpillSpec,
    WorldSpec,
)
from encircle.vehicles.asv import ASVLimits

# The lab's lawn-mower (docs/reference.md): 4 legs of 60 m, 26.5 m apart, half circles of 13.25 m,
# 365 m in all: 730 s at 0.5 m/s.
_LAWN_MOWER_DURATION_S = 730.0


def paper_pf_asv() -> Scenario:
    return Scenario(
        name="paper-pf-asv",
        description="Single Medusa ASV (dynamic model) on the lab's lawn-mower at 0.5 m/s in a "
        "0.2 m/s current, starting 10 m off the path and 90 deg off its tangent (paper sec. 4.1).",
        duration_s=_LAWN_MOWER_DURATION_S,
        world=WorldSpec(current=(0.2, 0.0)),
        vehicles=[
            ASVSpec(
                name="medusa",
                model="dynamic",
                initial=InitialSpec(frame="path", position=(0.0, 10.0), heading_deg=90.0),
            )
        ],
    )


def paper_pf_quad() -> Scenario:
    return Scenario(
        name="paper-pf-quad",
        description="Single quadrotor at 30 m on the lab's lawn-mower at 0.5 m/s with a constant "
        "1 m/s^2 wind disturbance, starting 10 m off the path and 90 deg off its tangent "
        "(paper sec. 4.2).",
        duration_s=_LAWN_MOWER_DURATION_S,
        vehicles=[
            QuadrotorSpec(
                name="iris",
                altitude_m=30.0,
                disturbance_mps2=(1.0, 0.0, 0.0),
                initial=InitialSpec(frame="path", position=(0.0, 10.0), heading_deg=90.0),
            )
        ],
    )


def paper_lawnmower_2asv() -> Scenario:
    """Sec. 8.1: two Medusa vessels, the follower 5 m behind and 5 m to the right."""
    return Scenario(
        name="paper-lawnmower-2asv",
        description="Paper sec. 8.1: two Medusa ASVs (dynamic model) on the lab's lawn-mower at "
        "0.5 m/s, follower mu = [-5, -5, 0] m, bidirectional link, event-triggered CPF; both "
        "start at rest, 5 m from their desired start point and 45 deg off heading.",
        duration_s=_LAWN_MOWER_DURATION_S,
        vehicles=[
            ASVSpec(
                name="medusa2",
                model="dynamic",
                initial=InitialSpec(frame="path", position=(-3.0, 4.0), heading_deg=45.0),
            ),
            ASVSpec(
                name="medusa1",
                model="dynamic",
                mu=(-5.0, -5.0, 0.0),
                initial=InitialSpec(frame="path", position=(4.0, -3.0), heading_deg=-45.0),
            ),
        ],
        coordination=CoordinationSpec(edges=[("medusa2", "medusa1")]),
    )


def paper_lawnmower_quad_2asv() -> Scenario:
    """Sec. 8.2: a quadrotor at 30 m and two Medusa vessels behind it, side by side."""
    return Scenario(
        name="paper-lawnmower-quad-2asv",
        description="Paper sec. 8.2: a quadrotor at 30 m and two Medusa ASVs (dynamic model) on "
        "the lab's lawn-mower at 0.5 m/s, mu1 = [-5, 5, 0] m, mu2 = [-5, -5, 0] m, links "
        "quad-ASV1 and quad-ASV2, event-triggered CPF; all start at rest, 5 m from their "
        "desired start point and 45 deg off heading.",
        duration_s=_LAWN_MOWER_DURATION_S,
        vehicles=[
            QuadrotorSpec(
                name="iris",
                altitude_m=30.0,
                initial=InitialSpec(frame="path", position=(-3.0, -4.0), heading_deg=45.0),
            ),
            ASVSpec(
                name="medusa1",
                model="dynamic",
                mu=(-5.0, 5.0, 0.0),
                initial=InitialSpec(frame="path", position=(-4.0, 3.0), heading_deg=-45.0),
            ),
            ASVSpec(
                name="medusa2",
                model="dynamic",
                mu=(-5.0, -5.0, 0.0),
                initial=InitialSpec(frame="path", position=(3.0, -4.0), heading_deg=45.0),
            ),
        ],
        coordination=CoordinationSpec(edges=[("iris", "medusa1"), ("iris", "medusa2")]),
    )


def paper_encircle() -> Scenario:
    """Sec. 8.3: the quadrotor searches, finds the spill and encircles it with one Medusa."""
    return Scenario(
        name="paper-encircle",
        description="Paper sec. 8.3: a quadrotor at 30 m flies a lawn-mower search at 0.5 m/s; "
        "on first sight of the spill it re-plans at 1 Hz along the boundary, and one Medusa ASV "
        "(dynamic model) follows with mu = [-5, 5, 0] m through event-triggered CPF, outside the "
        "spill; 1.2 laps of a 60 x 40 m irregular, creased spill drifting at 0.05 m/s.",
        duration_s=1200.0,
        world=WorldSpec(current=(0.05, 0.0)),
        mission=MissionSpec(kind="encircle", laps=1.2),
        spill=SpillSpec(),
        vehicles=[
            QuadrotorSpec(name="iris", altitude_m=30.0),
            # 5 m outside the drone's track the vessel must outrun it round convex bends (by
            # (R + 5) / R): the lab's 0.7 m/s surge cap made it lag at creases and crescent tips
            # (offset error p95 2.09 m against 1.67 m on the crescent); 1.0 m/s is well within
            # the Medusa's 1.62 m/s top speed.
            ASVSpec(
                name="medusa",
                model="dynamic",
                mu=(-5.0, 5.0, 0.0),
                limits=ASVLimits(surge_max_mps=1.0),
            ),
        ],
        coordination=CoordinationSpec(edges=[("iris", "medusa")]),
    )


def paper_encircle_faithful() -> Scenario:
    """Sec. 8.3 with every choice beyond the paper turned off (for the ablation in
    docs/results.md): ideal navigation, the paper's formation (eq. 67), the given lawn-mower
    search, no drift estimate or compensation, no consistency check, no curvature refusal or
    curvature-bounded fits, no extra held control points, no reacquisition, no link limit, the
    lab's 0.7 m/s surge cap, Table A1's k_eps = 1.0, the trigger in raw gamma units, no
    heartbeat or neighbour timeout, the yaw along the path tangent. Kept (without them the
    pair does not converge, see coordination/event_triggered.py): the bound on the
    coordination speed."""
    data = paper_encircle().model_dump(mode="json")
    data["name"] = "paper-encircle-faithful"
    data["duration_s"] = 1800.0  # the given lawn-mower finds the spill later than the report
    data["description"] = (
        "paper-encircle with every choice beyond the paper turned off (see docs/results.md)"
    )
    data["simulation"]["navigation"] = "ideal"
    data["mission"]["formation"]["kind"] = "paper"
    data["mission"]["formation"]["curvature_limit"] = "smooth"
    data["mission"]["search"]["auto"] = False
    # the lab's lawn-mower (4 legs 26.5 m apart), laid across the spill by hand
    data["mission"]["path"] = {
        "type": "lawn_mower",
        "start": [-60.0, -35.0],
        "heading_deg": 0.0,
        "leg_length_m": 120.0,
        "spacing_m": 26.5,
        "n_legs": 4,
        "first_turn": "left",
    }
    data["planner"].update(
        drift_estimation=False,
        drift_compensation=False,
        drift_lead_from_drone=False,
        gap_from_plan=False,
        reacquire_with_drift=False,
        approach_drift_lead=False,
        consistency_m=1e6,
        max_curvature_per_m=1e6,
        curvature_limit="refuse",
        held_control_points_extra=0,
        reacquisition=False,
        max_link_m=1e6,
        max_join_deg=180.0,
    )
    data["vehicles"][0]["gains"]["yaw_lookahead_m"] = 0.0
    data["vehicles"][1]["limits"]["surge_max_mps"] = 0.7
    data["coordination"]["gains"].update(
        k_eps=1.0, threshold_scale_m=None, heartbeat_s=None, neighbour_timeout_s=None
    )
    return Scenario.model_validate(data)


def encircle_team() -> Scenario:
    """Issue 17: one drone maps a spill of about 470 m perimeter while four vessels wait on
    station round it; once the boundary is closed they spread evenly round it and spray."""
    from encircle.missions.perimeter import TeamConfig
    from encircle.world.dispersant import DispersantConfig

    # stations 25 m outside the reported spill (a 160 x 120 m ellipse), at the compass points
    stations = [
        ((105.0, 0.0), 90.0),
        ((0.0, 85.0), 180.0),
        ((-105.0, 0.0), -90.0),
        ((0.0, -85.0), 0.0),
    ]
    names = ["iris"] + [f"medusa{i + 1}" for i in range(len(stations))]
    return Scenario(
        name="encircle-team",
        description="Issue 17: a quadrotor at 30 m maps a 160 x 120 m spill (about 470 m of "
        "perimeter) at 1 m/s while four Medusa ASVs loiter on station round it; once the drone "
        "has gone round, the boundary is closed into a periodic spline and the vessels spread "
        "evenly round it at 0.5 m/s, 3 m outside, spraying dispersant, until 99 % of the "
        "edge has been sprayed (the 0.05 m/s current carries the spill about 25 m east "
        "while the drone maps it).",
        duration_s=1500.0,
        world=WorldSpec(current=(0.05, 0.0)),
        mission=MissionSpec(
            kind="encircle",
            laps=1.0,
            speed_mps=1.0,
            team=TeamConfig(spread=True, deploy="stations", vessel_speed_mps=0.5),
            dispersant=DispersantConfig(enabled=True),
        ),
        spill=SpillSpec(length_m=160.0, width_m=120.0),
        vehicles=[
            QuadrotorSpec(name="iris", altitude_m=30.0),
            *[
                ASVSpec(
                    name=f"medusa{i + 1}",
                    model="dynamic",
                    mu=(0.0, 0.0, 0.0),
                    limits=ASVLimits(surge_max_mps=1.0),
                    initial=InitialSpec(frame="world", position=xy, heading_deg=psi),
                )
                for i, (xy, psi) in enumerate(stations)
            ],
        ],
        coordination=CoordinationSpec(
            edges=[(a, b) for i, a in enumerate(names) for b in names[i + 1 :]]
        ),
    )


def _packaged_outline(name: str) -> str:
    """The path of an outline shipped in ``encircle/data/outlines``."""
    from importlib.resources import files

    return str(files("encircle") / "data" / "outlines" / name)


def encircle_dynamic_altitude() -> Scenario:
    """Issue 16: paper-encircle round a crescent with a deep bay, the drone choosing its
    altitude from what its camera sees."""
    data = paper_encircle().model_dump(mode="json")
    data.update(
        name="encircle-dynamic-altitude",
        description="Issue 16: paper-encircle round a crescent with a deep bay (242 m of "
        "perimeter, the robustness corpus's shape 6 of its crescent/inlet/ragged families; "
        "data/outlines/deep_crescent_242m.csv), one lap; the drone climbs (to at most 60 m, "
        "1 m/s) when the boundary leaves its view or the part in view is short, and comes "
        "back down when it is well in view and the ground resolution coarse.",
        duration_s=1000.0,
    )
    data["spill"]["outline"] = _packaged_outline("deep_crescent_242m.csv")
    data["mission"]["laps"] = 1.0
    data["vehicles"][0]["altitude_control"]["mode"] = "dynamic"
    return Scenario.model_validate(data)


def encircle_curvature_limited() -> Scenario:
    """Issue 16: the same crescent with the plans' and the vessel's curvature bounded."""
    data = encircle_dynamic_altitude().model_dump(mode="json")
    data.update(
        name="encircle-curvature-limited",
        description="Issue 16: paper-encircle round the deep crescent of encircle-dynamic-"
        "altitude (at the fixed 30 m), its plans fitted with their curvature bounded by "
        "planner.max_curvature_per_m and the vessel's offset path by its turning limit "
        "(convex QPs, planning/curvature.py) instead of refusing a fit that bends too tight.",
    )
    data["vehicles"][0]["altitude_control"]["mode"] = "fixed"
    data["planner"]["curvature_limit"] = "constrain"
    data["mission"]["formation"]["curvature_limit"] = "constrain"
    return Scenario.model_validate(data)


def encircle_harbour() -> Scenario:
    """Issue 16: a spill in a harbour basin next to a quay, a moored ship and a buoy; two
    vessels on station spread round it once the drone has mapped it, keeping clear of them."""
    from encircle.config.scenario import ObstacleSpec

    data = encircle_team().model_dump(mode="json")
    data.update(
        name="encircle-harbour",
        description="Issue 16: an 80 x 60 m spill (about 230 m of perimeter) 4 m off a quay "
        "in a harbour basin, with a 40 m ship moored alongside the quay east of it and a "
        "mooring buoy 3 m off its west edge. A quadrotor at 30 m maps it at 1 m/s while two "
        "Medusa ASVs loiter on station; once it is closed they spread round it 3 m outside, "
        "spraying, each keeping 3 m (plus 2.5 m of margin) clear of the quay, the ship and the "
        "buoy: along the quay the vessels run as close as that allows, inside their offset.",
        duration_s=1200.0,
    )
    data["world"]["current"] = [0.01, 0.0]  # sheltered water: a weak current along the quay
    data["spill"].update(length_m=80.0, width_m=60.0)
    # stations 15 m off the spill, clear of the obstacles: a vessel joins the closed path by
    # converging on it (the approach is not planned round obstacles: NOTES.md), and from 25 m
    # off it took 100 s and 60 m along the path, past the buoy
    stations = [((0.0, -46.0), 0.0), ((56.0, -20.0), 90.0)]
    names = ["iris", "medusa1", "medusa2"]
    vessel = data["vehicles"][1]
    data["vehicles"] = [data["vehicles"][0]]
    for name, (xy, psi) in zip(names[1:], stations, strict=True):
        v = dict(vessel, name=name)
        v["initial"] = dict(vessel["initial"], position=list(xy), heading_deg=psi)
        data["vehicles"].append(v)
    data["coordination"]["edges"] = [[a, b] for i, a in enumerate(names) for b in names[i + 1 :]]
    scenario = Scenario.model_validate(data)
    scenario.world.obstacles = [
        ObstacleSpec(
            name="quay", points=[(-150.0, 34.0), (150.0, 34.0), (150.0, 80.0), (-150.0, 80.0)]
        ),
        ObstacleSpec(
            name="moored ship", points=[(30.0, 26.0), (70.0, 26.0), (70.0, 34.0), (30.0, 34.0)]
        ),
        ObstacleSpec(name="mooring buoy", center=(-44.0, -8.0), radius_m=1.5),
    ]
    return Scenario.model_validate(scenario.model_dump(mode="json"))


BUILTINS: dict[str, Callable[[], Scenario]] = {
    "paper-pf-asv": paper_pf_asv,
    "paper-pf-quad": paper_pf_quad,
    "paper-lawnmower-2asv": paper_lawnmower_2asv,
    "paper-lawnmower-quad-2asv": paper_lawnmower_quad_2asv,
    "paper-encircle": paper_encircle,
    "paper-encircle-faithful": paper_encircle_faithful,
    "encircle-team": encircle_team,
    "encircle-harbour": encircle_harbour,
    "encircle-dynamic-altitude": encircle_dynamic_altitude,
    "encircle-curvature-limited": encircle_curvature_limited,
}
