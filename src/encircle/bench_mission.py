"""Benchmarks of whole missions (``encircle bench sim | team | coverage | evaluate``).

``sim``: ``paper-encircle`` as ``encircle run`` runs it (MCAP log, figures, GIF and MP4), once
with rendered frames and once in the geometric camera mode: the real-time factor of the
simulation loop, its wall time per simulated second split by component (the engine's own
account, ``metrics["timing_s"]``), and the post-run time (closing the log, tables, figures,
animation) against the simulation's wall time. ``team``: the cost per simulated second of the
encircling mission with 1, 4, 16 and 64 vessels in both camera modes. ``coverage``: the
perimeter formation (issue 17) with 1, 2, 4, 8 and 16 vessels on station: full coverage against
its bound, the closest vessels, the cost per simulated second. ``evaluate``: missions
per minute of ``encircle evaluate`` on all cores, and what that makes of the robustness corpus
(40 shapes x 3 seeds). Figures are from one run each; never asserted in tests.
"""

from __future__ import annotations

import itertools
import os
import tempfile
import time
from pathlib import Path

from encircle.evaluate import camera_mode_override

MODES = ("image", "geometry")
#: the engine's components, in the order the table shows them (``timing_s`` keys)
COMPONENTS = (
    "physics",
    "control",
    "coordination",
    "network",
    "camera",
    "planner",
    "spill",
    "mission",
    "metrics",
    "logging",
    "build",
)


def bench_mission_modes(scenario: str = "paper-encircle", duration_s: float | None = None) -> dict:
    """The whole run of ``scenario`` in both camera modes, with every output file (to its end,
    or ``duration_s``)."""
    from encircle.config.loading import load_scenario
    from encircle.runner import run_scenario

    out: dict = {"scenario": scenario}
    for mode in MODES:
        base = load_scenario(scenario)
        sc = load_scenario(scenario, [camera_mode_override(base, mode)], duration_s=duration_s)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            result, metrics = run_scenario(sc, out=Path(tmp))
            total = time.perf_counter() - t0
        timing = dict(metrics["timing_s"])
        post = timing.pop("post_run")
        beside = timing.pop("post_run_beside", {})  # drawn beside the figures: not in the sum
        sim_wall = sum(timing.values())
        sim_time = float(result.sim_time_s)
        out[mode] = {
            "sim_time_s": sim_time,
            "sim_wall_s": sim_wall,
            "real_time_factor": sim_time / sim_wall,
            "real_time_factor_without_log": sim_time / (sim_wall - timing.get("logging", 0.0)),
            "components_ms_per_sim_s": {k: 1e3 * timing.get(k, 0.0) / sim_time for k in COMPONENTS},
            "post_run_s": post,
            "post_run_beside_s": beside,
            "post_run_share": sum(post.values()) / sim_wall,
            "total_wall_s": total,
        }
    return out


def team_scenario(n_vessels: int, mode: str, duration_s: float):
    """``paper-encircle`` with ``n_vessels`` Medusa vessels in a chain behind the drone (4 m
    apart along the formation, 5 m outside the boundary)."""
    from encircle.config.loading import load_scenario
    from encircle.config.scenario import Scenario

    data = load_scenario("paper-encircle").model_dump(mode="json")
    drone, vessel = data["vehicles"][0], data["vehicles"][1]
    vessels = []
    for k in range(n_vessels):
        v = {**vessel, "name": f"medusa{k + 1}", "mu": [-5.0 - 4.0 * k, 5.0, 0.0]}
        vessels.append(v)
    names = [drone["name"]] + [v["name"] for v in vessels]
    data["vehicles"] = [drone, *vessels]
    data["coordination"]["edges"] = [list(pair) for pair in itertools.pairwise(names)]
    data["duration_s"] = duration_s
    data["name"] = f"encircle-team-{n_vessels}"
    data["vehicles"][0]["camera"]["render"]["mode"] = mode
    data["outputs"].update(mcap=False, figures=False, animation=False)
    return Scenario.model_validate(data)


def bench_team(sizes=(1, 4, 16, 64), duration_s: float = 60.0) -> dict:
    """Wall time per simulated second of the encircling mission against the team's size."""
    from encircle.sim.engine import Simulation

    out: dict = {"duration_s": duration_s}
    for mode in MODES:
        rows = []
        for n in sizes:
            sim = Simulation(team_scenario(n, mode, duration_s))
            t0 = time.perf_counter()
            res = sim.run()
            wall = time.perf_counter() - t0
            rows.append(
                {
                    "vessels": n,
                    "vehicles": n + 1,
                    "wall_per_sim_s_ms": 1e3 * wall / res.sim_time_s,
                    "per_vehicle_ms": 1e3 * wall / res.sim_time_s / (n + 1),
                }
            )
        first, last = rows[0], rows[-1]
        growth = (last["wall_per_sim_s_ms"] / first["wall_per_sim_s_ms"]) / (
            last["vehicles"] / first["vehicles"]
        )
        out[mode] = {"sizes": rows, "cost_growth_vs_linear": growth}
    return out


def coverage_scenario(n_vessels: int, seed: int = 0, duration_s: float = 2400.0):
    """``encircle-team`` with ``n_vessels`` on stations evenly round the spill (on the ellipse
    25 m outside its built-in size, at angles 2 pi k / N, heading along it counter-clockwise so
    that the spill is on their left); a complete graph, as the built-in."""
    import math

    from encircle.config.builtins import encircle_team
    from encircle.config.scenario import Scenario

    data = encircle_team().model_dump(mode="json")
    drone, vessel = data["vehicles"][0], data["vehicles"][1]
    a = 0.5 * data["spill"]["length_m"] + 25.0
    b = 0.5 * data["spill"]["width_m"] + 25.0
    vessels = []
    for k in range(n_vessels):
        th = 2 * math.pi * k / n_vessels
        heading = math.degrees(math.atan2(b * math.cos(th), -a * math.sin(th)))
        initial = {**vessel["initial"], "position": [a * math.cos(th), b * math.sin(th)]}
        initial["heading_deg"] = heading
        vessels.append({**vessel, "name": f"medusa{k + 1}", "initial": initial})
    names = [drone["name"]] + [v["name"] for v in vessels]
    data["vehicles"] = [drone, *vessels]
    data["coordination"]["edges"] = [[x, y] for i, x in enumerate(names) for y in names[i + 1 :]]
    data.update(seed=seed, duration_s=duration_s, name=f"encircle-team-{n_vessels}")
    data["outputs"].update(mcap=False, figures=False, animation=False)
    return Scenario.model_validate(data)


def bench_coverage(sizes=(1, 2, 4, 8, 16), seed: int = 0) -> dict:
    """The perimeter formation's coverage against the team's size: time to full coverage
    against the bound (switch + P / (N v)), the closest two vessels, the cost per simulated
    second."""
    from encircle.sim.engine import Simulation

    rows = []
    for n in sizes:
        sim = Simulation(coverage_scenario(n, seed))
        t0 = time.perf_counter()
        res = sim.run()
        wall = time.perf_counter() - t0
        rec = res.encircling
        assert rec is not None and rec.dispersant is not None
        d = rec.dispersant
        rows.append(
            {
                "vessels": n,
                "switch_s": d["switch_s"],
                "first_full_coverage_s": d["first_full_coverage_s"],
                "bound_s": d["bound_s"],
                "coverage_over_bound": d["coverage_over_bound"],
                "min_vessel_separation_m": rec.min_vessel_separation_m,
                "sim_time_s": res.sim_time_s,
                "wall_per_sim_s_ms": 1e3 * wall / res.sim_time_s,
            }
        )
    first, last = rows[0], rows[-1]
    growth = (last["wall_per_sim_s_ms"] / first["wall_per_sim_s_ms"]) / (
        (last["vessels"] + 1) / (first["vessels"] + 1)
    )
    return {"seed": seed, "sizes": rows, "cost_growth_vs_linear": growth}


def bench_evaluation(
    shapes: int = 4, workers: int | None = None, extra: tuple[str, ...] = ()
) -> dict:
    """Missions per minute of ``encircle evaluate`` (geometry mode, default conditions) on all
    cores, and the projected time of the 40 x 3 corpus (``extra``: overrides, for tests)."""
    from encircle import evaluate as ev
    from encircle.config.loading import load_scenario

    workers = workers or os.cpu_count() or 1
    base = load_scenario("paper-encircle")
    evaluation = ev.Evaluation(
        "paper-encircle",
        ev.corpus_outlines(shapes),
        (0,),
        ev.Conditions(),
        (camera_mode_override(base, "geometry"), *extra),
    )
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rows, summary = ev.run_evaluation(evaluation, Path(tmp), workers=workers)
        wall = time.perf_counter() - t0
    sim_s = sum(float(r.get("sim_time_s") or 0.0) for r in rows)
    per_min = 60.0 * len(rows) / wall
    return {
        "missions": len(rows),
        "workers": workers,
        "wall_s": wall,
        "simulated_s": sim_s,
        "missions_per_minute": per_min,
        "corpus_40x3_projected_min": 120 / per_min,
        "success_rate": summary.get("success_rate"),
    }


def table_rows(results: dict) -> list[tuple[str, str]]:
    """Rows for the command's table."""
    rows: list[tuple[str, str]] = []
    if "sim" in results:
        sim = results["sim"]
        for mode in MODES:
            m = sim[mode]
            rows.append(
                (
                    f"{sim['scenario']} ({mode}, {m['sim_time_s']:.0f} s): real-time factor",
                    f"{m['real_time_factor']:.1f}x ({m['real_time_factor_without_log']:.1f}x "
                    "without the MCAP log)",
                )
            )
        rows.append(("  component: ms per simulated s (image / geometry)", ""))
        for k in COMPONENTS:
            a, b = (sim[mode]["components_ms_per_sim_s"][k] for mode in MODES)
            rows.append((f"    {k}", f"{a:.2f} / {b:.2f}"))
        for mode in MODES:
            post = sim[mode]["post_run_s"]
            parts = ", ".join(f"{k} {v:.2f}" for k, v in post.items())
            rows.append(
                (
                    f"  post-run ({mode}) [s]: {parts}",
                    f"{100 * sim[mode]['post_run_share']:.0f} % of the simulation",
                )
            )
    if "team" in results:
        team = results["team"]
        for mode in MODES:
            for row in team[mode]["sizes"]:
                rows.append(
                    (
                        f"encircling, 1 drone + {row['vessels']} vessels ({mode}): ms per sim s",
                        f"{row['wall_per_sim_s_ms']:.1f} ({row['per_vehicle_ms']:.1f}/vehicle)",
                    )
                )
            rows.append(
                (
                    f"  cost growth against linear ({mode}; 1 = linear)",
                    f"{team[mode]['cost_growth_vs_linear']:.2f}",
                )
            )
    if "coverage" in results:
        cov = results["coverage"]
        for row in cov["sizes"]:
            full, bound = row["first_full_coverage_s"], row["bound_s"]
            ratio = row["coverage_over_bound"]
            rows.append(
                (
                    f"perimeter formation, {row['vessels']} vessels: full coverage / bound [s]",
                    f"{_s(full)} / {_s(bound)} ({'-' if ratio is None else f'{ratio:.2f}x'}); "
                    f"closest {_s(row['min_vessel_separation_m'], 1)} m; "
                    f"{row['wall_per_sim_s_ms']:.1f} ms per sim s",
                )
            )
        rows.append(
            ("  cost growth against linear (1 = linear)", f"{cov['cost_growth_vs_linear']:.2f}")
        )
    if "evaluate" in results:
        e = results["evaluate"]
        rows.append(
            (
                f"evaluate ({e['missions']} missions, geometry, {e['workers']} workers)",
                f"{e['missions_per_minute']:.2f} missions/min; 40 x 3 corpus "
                f"~{e['corpus_40x3_projected_min']:.0f} min",
            )
        )
    return rows


def _s(value, digits: int = 0) -> str:
    return "-" if value is None or value == float("inf") else f"{value:.{digits}f}"
