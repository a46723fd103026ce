"""Run a built-in scenario over seeds (two at a time) and print one JSON row per seed.

    python scripts/seed_table.py [--scenario NAME] [--set KEY=VALUE ...] SEED...

Each row: time to first sight, laps, time without the boundary, and the p95 figures of the
acceptance (the drone's boundary distance, each vessel's offset error), from the same
``run_scenario`` the CLI uses, with the output files turned off.
"""

import argparse
import json
import tempfile
from multiprocessing import Pool
from pathlib import Path


def run(job):
    scenario, sets, seed = job
    from encircle.config.loading import load_scenario
    from encircle.runner import run_scenario

    off = ["outputs.animation=false", "outputs.figures=false", "outputs.mcap=false"]
    sc = load_scenario(scenario, [*off, *sets], seed=seed)
    with tempfile.TemporaryDirectory() as out:
        _, m = run_scenario(sc, Path(out))
    e, v = m["encircling"], m["vehicles"]
    names = list(v)
    row = {
        "seed": seed,
        "first_sight_s": e.get("boundary_detected_at_s"),
        "laps": e.get("laps"),
        "lost_s": e.get("lost_boundary_s"),
        "drone_p95_m": v[names[0]]["boundary_distance_m"]["p95"],
    }
    for n in names[1:]:
        row[f"{n}_offset_p95_m"] = v[n].get("boundary_offset_error_m", {}).get("p95")
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper-encircle")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("seeds", type=int, nargs="+")
    args = ap.parse_args()
    with Pool(2) as pool:
        for row in pool.imap(run, [(args.scenario, args.sets, s) for s in args.seeds]):
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
