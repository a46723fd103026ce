"""One mission of the corpus evaluation, run alone, with its lost-boundary episodes and the
refusals in its longest one: for tracing a row of an ``encircle evaluate`` table.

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

from encircle.config.loading import load_scenario
from encircle.evaluate import (
    Conditions,
    Evaluation,
    camera_mode_override,
    corpus_outlines,
    make_jobs,
)
from encircle.sim.engine import Simulation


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


if __name__ == "__main__":
    main()
