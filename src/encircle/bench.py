"""Benchmarks (``encircle bench``): speed measured side by side in one run, medians and ratios.

Never asserted in tests: the machines are shared and noisy. ``planner`` compares the closed-form
fit with the SLSQP reference (the paper's solver) on the same problem, and times the planner step
(pixels of one 640 x 480 frame to a new path) over rendered frames.
"""

from __future__ import annotations

import math
import os
import platform
import time

import numpy as np

from encircle import bench_mission


def _machine() -> dict:
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
    }


def _median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def fit_problem(n_control: int = 100, n_points: int = 1500, seed: int = 0):
    """A boundary-like chain of ``n_points`` points for a fit with ``n_control`` control points."""
    rng = np.random.default_rng(seed)
    length = 4.0 * (n_control - 3)
    s = np.linspace(0.0, 1.0, n_points)
    pts = np.column_stack((length * s, 6.0 * np.sin(9.0 * s) + 2.0 * np.cos(23.0 * s)))
    pts += rng.normal(scale=0.15, size=pts.shape)
    fixed = np.array([[-4.0, 0.0], [0.0, 0.0], [4.0, 0.0]])
    return pts, fixed


def bench_fit(n_control: int = 100, n_points: int = 1500, slsqp_repeat: int = 3) -> dict:
    from encircle.planning.fitting import chord_parameters, fit_bspline
    from encircle.planning.reference_solver import fit_bspline_slsqp

    pts, fixed = fit_problem(n_control, n_points)
    gamma = chord_parameters(pts, n_control)
    ours = fit_bspline(pts, n_control, fixed=fixed, gamma=gamma)
    t_closed = _median_time(lambda: fit_bspline(pts, n_control, fixed=fixed, gamma=gamma), 200)
    ref = fit_bspline_slsqp(pts, gamma, n_control, fixed=fixed)
    t_slsqp = _median_time(
        lambda: fit_bspline_slsqp(pts, gamma, n_control, fixed=fixed), slsqp_repeat
    )
    return {
        "n_control": n_control,
        "n_points": n_points,
        "closed_form_ms": 1e3 * t_closed,
        "slsqp_ms": 1e3 * t_slsqp,
        "speedup": t_slsqp / t_closed,
        "cost_closed_form": ours.cost,
        "cost_slsqp": ref[1],
        "max_control_point_difference_m": float(np.max(np.abs(ours.control_points - ref[0]))),
    }


def bench_planner_step(frames: int = 40, seed: int = 0) -> dict:
    from encircle.geometry.paths import Line
    from encircle.perception.camera import Camera, CameraPose
    from encircle.perception.detection import RedThresholdCanny
    from encircle.perception.rendering import render_polygons
    from encircle.planning.planner import BoundaryPlanner
    from encircle.world.shapes import irregular_spill

    spill = irregular_spill()
    cam, detector = Camera(), RedThresholdCanny()
    rng = np.random.default_rng(seed)
    step, detect, render, pixels = [], [], [], []
    updated = 0
    for _ in range(frames):
        i = int(rng.integers(len(spill)))
        p = spill[i]
        t = spill[i - 1] - spill[(i + 1) % len(spill)]
        yaw = math.atan2(t[1], t[0])
        pose = CameraPose(position=(p[0], p[1], 30.0), yaw=yaw)
        t0 = time.perf_counter()
        img = render_polygons(cam, pose, [spill], rng)
        t1 = time.perf_counter()
        det = detector.detect(img)
        t2 = time.perf_counter()
        current = Line(p, p + 10.0 * np.array([math.cos(yaw), math.sin(yaw)]))
        res = BoundaryPlanner(camera=cam).update(det, pose, current, 0.0)
        t3 = time.perf_counter()
        render.append(t1 - t0)
        detect.append(t2 - t1)
        step.append(t3 - t2)
        pixels.append(len(det.pixels))
        updated += res.updated

    def stats(x):
        return {"median": 1e3 * float(np.median(x)), "p95": 1e3 * float(np.percentile(x, 95))}

    return {
        "frames": frames,
        "updated": updated,
        "boundary_pixels_median": float(np.median(pixels)),
        "planner_step_ms": stats(step),
        "detection_ms": stats(detect),
        "render_ms": stats(render),
    }


BENCHMARKS = ("planner", "sim", "team", "coverage", "scaling", "evaluate", "laps", "all")


def run(what: str) -> dict:
    if what not in BENCHMARKS:
        raise ValueError(f"unknown benchmark {what!r} (known: {', '.join(BENCHMARKS)})")
    out: dict = {"machine": _machine()}
    if what in ("planner", "all"):
        out["planner"] = {
            "fit": bench_fit(),
            "ordering": bench_ordering(),
            "step": bench_planner_step(),
        }
    if what in ("sim", "all"):
        out["sim"] = bench_mission.bench_mission_modes()
    if what in ("team", "all"):
        out["team"] = bench_mission.bench_team()
    if what in ("coverage", "all"):
        out["coverage"] = bench_mission.bench_coverage()
    if what in ("evaluate", "all"):
        out["evaluate"] = bench_mission.bench_evaluation()
    if what in ("scaling", "all"):
        out["scaling"] = bench_scaling()
    if what in ("laps", "all"):
        out["laps"] = bench_laps()
    return out


def bench_ordering(repeat: int = 20) -> dict:
    """Algorithm 3 (KD-tree radius graph, sparse MST) against a dense O(K^2) baseline."""
    from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree
    from scipy.spatial import distance_matrix

    from encircle.planning.pointcloud import order_points

    rng = np.random.default_rng(1)
    k = 1500
    s = np.linspace(0.0, 60.0, k)
    pts = np.column_stack((10 + s, 8 * np.sin(s / 15))) + rng.normal(scale=0.05, size=(k, 2))

    def dense():
        nodes = np.vstack(([0.0, 0.0], pts))
        d = distance_matrix(nodes, nodes)
        d[d > 0.6] = 0.0
        d[0, 1 + int(np.argmin(np.hypot(*pts.T)))] = 10.0
        mst = minimum_spanning_tree(d)
        return breadth_first_order(mst, 0, directed=False)

    t_sparse = _median_time(lambda: order_points(pts, (0.0, 0.0), 0.6), repeat)
    t_dense = _median_time(dense, max(3, repeat // 4))
    return {
        "points": k,
        "sparse_ms": 1e3 * t_sparse,
        "dense_ms": 1e3 * t_dense,
        "speedup": t_dense / t_sparse,
    }


def convoy_scenario(n_asv: int, duration_s: float):
    """A quadrotor leading ``n_asv`` Medusa vessels (8 m apart, 5 m outside) round a 200 m
    circle, a stand-in for a large spill; a chain graph carries the coordination."""
    from encircle.config.paths import CircleSpec
    from encircle.config.scenario import (
        ASVSpec,
        CoordinationSpec,
        InitialSpec,
        MissionSpec,
        QuadrotorSpec,
        Scenario,
    )

    names = ["iris"] + [f"asv{i}" for i in range(1, n_asv + 1)]
    vehicles: list[QuadrotorSpec | ASVSpec] = [
        QuadrotorSpec(name="iris", initial=InitialSpec(gamma=0.1))
    ]
    vehicles += [
        ASVSpec(name=n, mu=(-8.0 * i, 5.0, 0.0), initial=InitialSpec(gamma=0.1))
        for i, n in enumerate(names[1:], start=1)
    ]
    edges = [(names[i], names[i + 1]) for i in range(len(names) - 1)]
    return Scenario(
        name=f"convoy-{n_asv}",
        duration_s=duration_s,
        mission=MissionSpec(path=CircleSpec(center=(0.0, 0.0), radius_m=200.0, clockwise=True)),
        vehicles=vehicles,
        coordination=CoordinationSpec(edges=edges),
    )


def bench_scaling(sizes=(1, 4, 16, 64), duration_s: float = 20.0) -> dict:
    """Cost per simulated second against the number of vessels (should be at most linear)."""
    from encircle.sim.engine import Simulation

    rows = []
    for n in sizes:
        sim = Simulation(convoy_scenario(n, duration_s))
        t0 = time.perf_counter()
        sim.run()
        wall = time.perf_counter() - t0
        rows.append(
            {
                "asvs": n,
                "vehicles": n + 1,
                "wall_per_sim_s_ms": 1e3 * wall / duration_s,
                "per_vehicle_ms": 1e3 * wall / duration_s / (n + 1),
            }
        )
    first, last = rows[0], rows[-1]
    growth = (last["wall_per_sim_s_ms"] / first["wall_per_sim_s_ms"]) / (
        last["vehicles"] / first["vehicles"]
    )
    return {"sizes": rows, "cost_growth_vs_linear": growth}


def bench_laps(laps: float = 10.0) -> dict:
    """Control points held and planner latency lap after lap on a small spill (10 laps)."""
    from encircle.config.loading import load_scenario
    from encircle.sim.engine import Simulation

    sc = load_scenario(
        "paper-encircle",
        [
            f"mission.laps={laps}",
            "spill.length_m=40",
            "spill.width_m=28",
            "world.current=[0.0,0.0]",
            "outputs.animation=false",
        ],
        duration_s=20000.0,
    )
    t0 = time.perf_counter()
    res = Simulation(sc).run()
    wall = time.perf_counter() - t0
    rec = res.encircling
    assert rec is not None
    done = [r for r in rec.replans if r.get("updated")]
    per_lap = []
    if done:
        span = (done[-1]["t"] - done[0]["t"]) / max(rec.laps, 1e-9)
        for lap in range(int(rec.laps)):
            lo, hi = done[0]["t"] + lap * span, done[0]["t"] + (lap + 1) * span
            sel = [r for r in done if lo <= r["t"] < hi]
            if sel:
                per_lap.append(
                    {
                        "lap": lap + 1,
                        "control_points_max": max(r["control_points"] for r in sel),
                        "latency_ms_median": float(np.median([r["latency_ms"] for r in sel])),
                    }
                )
    return {"laps": rec.laps, "sim_time_s": res.sim_time_s, "wall_s": wall, "per_lap": per_lap}
