"""One mission of the corpus evaluation, run alone, with its lost-boundary episodes and the
refusals in its longest one: for tracing a row of an ``encircle evaluate`` table.

It also prints each vehicle's lag behind the drifting edge: its signed boundary distance
``d`` (offset removed) regressed on ``n . v`` (``v``: the slick's true drift, current plus
``spill.wind_drift_factor`` x wind turned by its deflection; ``n``: the outward normal, the
left of the vehicle's track, since the spill is on its right), ``d = -tau n . v + bias``. A vehicle
that is where the edge was ``tau`` seconds ago has ``tau > 0``: the planner's drift
prediction falls short by that much (negative: it overshoots). A diagnostic from the
truth, for the analysis only.

    python scripts/trace_job.py JOB [--shapes 40] [--seeds 3] [--set KEY=VALUE ...]

``JOB`` is the table's ``job`` column; ``--shapes``, ``--seeds`` and the ``--set``s must be
those of the evaluation (the wind and current are drawn from the job's index). The camera
runs in ``geometry`` mode, as ``encircle evaluate`` runs it.
"""

from __future__ import annotations

import argparse
import collections
import tempfile
from pathlib import Path

import numpy as np

from encircle.config.loading import load_scenario
from encircle.evaluate import (
    Conditions,
    Evaluation,
    camera_mode_override,
    corpus_outlines,
    make_jobs,
)
from encircle.sim.engine import Simulation
from encircle.world.wind import wind_drift


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("job", type=int)
    parser.add_argument("--shapes", type=int, default=40)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--set", dest="sets", action="append", default=[])
    args = parser.parse_args()
    base = load_scenario("paper-encircle")
    overrides = (*args.sets, camera_mode_override(base, "geometry"))
    ev = Evaluation(
        "paper-encircle",
        corpus_outlines(args.shapes, 0),
        range(args.seeds),
        Conditions(),
        overrides,
        laps=1.0,
        speed_mps=base.mission.speed_mps,
    )
    with tempfile.TemporaryDirectory() as folder:
        job = make_jobs(ev, Path(folder))[args.job]
        scenario = load_scenario(
            job.scenario, list(job.overrides), seed=job.seed, duration_s=job.duration_s
        )
        result = Simulation(scenario).run()
    rec = result.encircling
    print(dict(job.params), "seed", job.seed)
    spill = scenario.spill
    drift = np.asarray(scenario.world.current, dtype=float)[:2] + wind_drift(
        scenario.world.wind, spill.wind_drift_factor, spill.wind_drift_deflection_deg
    )
    for name, distances in rec.signed_distance.items():
        since = (rec.detected_at_s or 0.0) + 60.0  # the metrics' window
        offset = rec.desired_offset_m[name]
        tau, bias = drift_lag(result.series[name], distances, offset, drift, since)
        print(f"{name}: behind the drifting edge by {tau:+.1f} s, bias {bias:+.2f} m")
    print(f"laps {rec.laps:.3f}, first sight {rec.detected_at_s} s")
    print("lost episodes [s]:", [(round(a, 1), round(b, 1)) for a, b in rec.lost_episodes])
    refused = collections.Counter(r["refused"] for r in rec.replans if not r["updated"])
    print("refusals after first sight:", refused.most_common(8))
    if not rec.lost_episodes:
        return
    a, b = max(rec.lost_episodes, key=lambda e: e[1] - e[0])
    print(f"the longest loss, {a:.1f}-{b:.1f} s (plan kind, updated, refusal):")
    last = None
    for r in rec.replans:
        if a - 5.0 <= r["t"] <= b + 2.0:
            line = f"{r.get('kind')} {r['updated']} {r.get('refused') or ''}"
            if line != last:
                print(f"  t={r['t']:.1f}", line)
                last = line


def drift_lag(
    series, distances, offset_m: float, drift: np.ndarray, since: float
) -> tuple[float, float]:
    """``(tau, bias)`` of ``d = -tau n . v + bias`` over the samples from ``since`` where the
    vehicle moves (see the module's docstring)."""
    t = np.asarray(series["t"], dtype=float)
    x, y = np.asarray(series["x"], dtype=float), np.asarray(series["y"], dtype=float)
    vx, vy = np.gradient(x, t), np.gradient(y, t)
    speed = np.hypot(vx, vy)
    moving = (speed > 0.2) & (t >= since)
    normal = np.column_stack((-vy, vx))[moving] / speed[moving, None]
    d = np.asarray(distances, dtype=float)[moving] - offset_m
    design = np.column_stack((normal @ drift, np.ones(moving.sum())))
    (slope, bias), *_ = np.linalg.lstsq(design, d, rcond=None)
    return -float(slope), float(bias)


if __name__ == "__main__":
    main()
