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


def run(what: str) -> dict:
    if what not in ("planner", "all"):
        raise ValueError(f"unknown benchmark {what!r} (known: planner, all)")
    return {
        "machine": _machine(),
        "planner": {"fit": bench_fit(), "step": bench_planner_step()},
    }
