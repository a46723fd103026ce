"""Metrics of every built-in scenario (and a few variants), for "behaviour unchanged" checks.

    python scripts/fingerprint.py OUT.json [--jobs 2]
    python scripts/fingerprint.py --compare A.json B.json

Each case runs through the command line (``encircle run ... -q``), as a user runs it; the
metrics that measure the machine rather than the mission (wall time, real-time factor, the
planner's timings) are left out, so two fingerprints of the same code are equal bit for bit.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

CASES: dict[str, list[str]] = {
    "paper-pf-asv": ["paper-pf-asv"],
    "paper-pf-quad": ["paper-pf-quad"],
    "paper-lawnmower-2asv": ["paper-lawnmower-2asv"],
    "paper-lawnmower-quad-2asv": ["paper-lawnmower-quad-2asv"],
    "paper-encircle": ["paper-encircle"],
    "2asv-kinematic-continuous": [
        "paper-lawnmower-2asv",
        "--set",
        "vehicles[0].model=kinematic",
        "--set",
        "vehicles[1].model=kinematic",
        "--set",
        "coordination.mode=continuous",
        "--duration",
        "200",
    ],
    "quad-2asv-lossy-dropout": [
        "paper-lawnmower-quad-2asv",
        "--faults",
        "lossy-30-bursty",
        "--faults",
        "dropout",
        "--duration",
        "200",
    ],
    "encircle-faults": [
        "paper-encircle",
        "--faults",
        "false-blobs",
        "--faults",
        "gnss-jump-5m",
        "--faults",
        "link-cut-30s",
        "--duration",
        "300",
    ],
    "encircle-gradient": [
        "paper-encircle",
        "--set",
        "world.current_gradient=[[0,-0.001],[0.001,0]]",
        "--set",
        "world.wind=[3,1]",
        "--duration",
        "300",
    ],
    # a closed (periodic) boundary path, the perimeter team and the keep-out
    "encircle-harbour": ["encircle-harbour", "--duration", "450"],
}

TIMING_KEYS = {
    "run_id",
    "wall_time_s",
    "real_time_factor",
    "timing_s",
    "latency_ms",
    "detection_ms",
    "render_ms",
    "offset_build_ms",
}


def _strip(node):
    if isinstance(node, dict):
        return {k: _strip(v) for k, v in node.items() if k not in TIMING_KEYS}
    if isinstance(node, list):
        return [_strip(v) for v in node]
    return node


def run_case(label: str, args: list[str]) -> tuple[str, dict]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = [sys.executable, "-m", "encircle.cli", "run", *args, "--out", str(out), "-q"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            return label, {"error": proc.stderr.strip().splitlines()[-1:]}
        return label, _strip(json.loads((out / "metrics.json").read_text()))


def _diff(a, b, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            yield from _diff(a.get(k), b.get(k), f"{path}.{k}" if path else k)
    elif a != b:
        yield f"{path}: {a!r} != {b!r}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", type=Path)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--compare", nargs=2, type=Path)
    ap.add_argument("--only", nargs="*", help="run only these cases")
    args = ap.parse_args()
    if args.compare:
        a, b = (json.loads(p.read_text()) for p in args.compare)
        diffs = list(_diff(a, b))
        print("\n".join(diffs[:50]) if diffs else "identical")
        return 1 if diffs else 0
    cases = {k: v for k, v in CASES.items() if not args.only or k in args.only}
    with ThreadPoolExecutor(args.jobs) as pool:
        results = dict(pool.map(lambda kv: run_case(*kv), cases.items()))
    args.out.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    bad = [k for k, v in results.items() if "error" in v]
    print(f"{len(results)} cases -> {args.out}" + (f"; failed: {bad}" if bad else ""))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
