"""encircle-team (or encircle-harbour) over seeds (two at a time), one JSON row per seed.

    python scripts/team_seeds.py team|dropout|follow|harbour SEED...   [WORKERS=1 for one]
    SET="mission.formation.keep_out_margin_m=3;..." python scripts/team_seeds.py harbour ...

``team``: the built-in; ``dropout``: with the ``dropout-mid`` preset; ``follow``: deploy follow,
the drone at 0.5 m/s, the four vessels in a line on one offset path (mu = [-5, 5, 0]) starting
12 m apart behind the path's start, 1800 s. Each row: closing time, first full coverage, the
bound and their ratio, the closest two vessels, the spacing round the closed path.
"""

import json
import sys
from multiprocessing import Pool


def scenario(kind, seed):
    from encircle.config.builtins import encircle_team
    from encircle.config.loading import load_scenario
    from encircle.config.scenario import Scenario

    if kind == "dropout":
        return load_scenario("encircle-team", faults=["dropout-mid"], seed=seed)
    if kind == "harbour":
        import os

        overrides = [s for s in os.environ.get("SET", "").split(";") if s]
        return load_scenario("encircle-harbour", overrides, seed=seed)
    data = encircle_team().model_dump(mode="json")
    data["seed"] = seed
    if kind == "follow":
        data["duration_s"] = 1800.0
        data["mission"]["speed_mps"] = 0.5
        data["mission"]["team"]["deploy"] = "follow"
        for k, v in enumerate(data["vehicles"][1:]):
            v["mu"] = [-5.0, 5.0, 0.0]
            v["initial"] = {"frame": "path", "position": [-12.0 * k, 0.0], "heading_deg": 0.0}
    return Scenario.model_validate(data)


def run(job):
    kind, seed = job
    from encircle.sim.engine import Simulation

    sim = Simulation(scenario(kind, seed))
    rec = sim.run().encircling
    d, team = rec.dispersant, sim.mission.team
    spacing = None
    if team.closed:
        n = team.boundary.path.period
        g = sorted(a.law.gamma % n for a in sim.agents[1:] if a.available(sim.mission._t))
        spacing = [round(((b - a) % n) / n, 3) for a, b in zip(g, g[1:] + g[:1], strict=True)]
    return {
        "kind": kind,
        "seed": seed,
        "first_sight_s": sim.mission.follower.first_sight_t,
        "closed_s": rec.team["closed_at_s"],
        "full_s": d["first_full_coverage_s"],
        "bound_s": d["bound_s"],
        "ratio": d["coverage_over_bound"],
        "sprayed": round(d["sprayed_share"], 4),
        "closest_vessels_m": round(rec.min_vessel_separation_m, 2),
        "spacing": spacing,
        "laps": round(rec.laps, 2),
        "obstacle_clearance_m": {k: round(v, 2) for k, v in rec.obstacle_clearance_m.items()},
        "keep_out_violations": rec.keep_out_violations,
    }


if __name__ == "__main__":
    kind, seeds = sys.argv[1], [int(s) for s in sys.argv[2:]]
    import os

    with Pool(int(os.environ.get("WORKERS", "2"))) as pool:
        for row in pool.imap(run, [(kind, s) for s in seeds]):
            print(json.dumps(row), flush=True)
