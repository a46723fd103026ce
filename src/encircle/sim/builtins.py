"""Built-in scenarios: the paper's missions, every default explicit (see ``scenarios show``)."""

from __future__ import annotations

from collections.abc import Callable

from encircle.sim.scenario import ASVSpec, InitialSpec, QuadrotorSpec, Scenario, WorldSpec

# The lab's lawn-mower (facts.md): 4 legs of 60 m, 26.5 m apart, half circles of 13.25 m,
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


BUILTINS: dict[str, Callable[[], Scenario]] = {
    "paper-pf-asv": paper_pf_asv,
    "paper-pf-quad": paper_pf_quad,
}
