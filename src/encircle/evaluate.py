"""``encircle evaluate``: a scenario over a corpus of spills times seeds, as a reviewer would.

Each mission is the scenario on one outline (the seeded corpus of ``world/corpus.py``, the
outlines in ``encircle/data/outlines``, or the user's files) with one seed, under conditions
drawn from that seed: wind up to ``max_wind_mps`` and current up to ``max_current_mps`` from
any direction, a wind drift factor and deflection (``wind_drift_factor``,
``wind_drift_deflection_deg``) drawn within the field figures, so that the slick does not drift
exactly as the planner's prior assumes (3 % of the wind, straight downwind), and
(``deforming``) a random linear current field that shears the slick. Missions
run in parallel on the sweep back-ends (a process pool, Dask or Ray); a mission that fails is a
row, not a crash. Results: ``evaluation.csv`` (one row per mission), ``summary.json`` (success
rate and the distributions over missions), a histogram figure and the worst missions' figures.

A mission succeeds when the drone completes ``laps`` laps of the spill within its time limit
(``limit_factor`` times the time the laps take at the mission's speed, plus the search).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely

from encircle.errors import SweepError
from encircle.sweep import Job, run_sweep, write_table

DATA_OUTLINES = Path(__file__).parent / "data" / "outlines"

#: the figures of merit of a mission (flattened metric names)
DRONE_P95 = "vehicles.{drone}.boundary_distance_m.p95"
VESSEL_P95 = "vehicles.{vessel}.boundary_offset_error_m.p95"


@dataclass(frozen=True)
class Outline:
    name: str
    family: str
    points: np.ndarray

    @property
    def perimeter_m(self) -> float:
        return float(shapely.LinearRing(self.points).length)


@dataclass
class Conditions:
    """What a mission's world is like, drawn from its seed."""

    max_wind_mps: float = 6.0
    max_current_mps: float = 0.1
    deforming: bool = True
    max_shear_per_s: float = 5e-4  # |current gradient| [1/s]: 0.05 m/s across 100 m
    spreading_mps: float = 0.001
    #: the range the slick's wind drift factor is drawn from (world/wind.py's wind_drift:
    #: 3-3.5 % is the usual figure, 2.5-4.5 % spans most field fits); the planner assumes
    #: ``planner.assumed_wind_drift_factor`` (0.03) whatever is drawn
    wind_drift_factor: tuple[float, float] = (0.025, 0.045)
    #: the range of its clockwise deflection from downwind [deg] (0: Smith 1974's slicks;
    #: 15-20: the rule of thumb and the USGS model's, northern hemisphere)
    wind_drift_deflection_deg: tuple[float, float] = (0.0, 20.0)

    def __post_init__(self) -> None:
        lo, hi = self.wind_drift_factor
        if not 0.0 <= lo <= hi <= 0.2:
            raise SweepError(
                f"wind_drift_factor: expected 0 <= low <= high <= 0.2, got {lo:g}, {hi:g}"
            )
        lo, hi = self.wind_drift_deflection_deg
        if not -45.0 <= lo <= hi <= 45.0:
            raise SweepError(
                "wind_drift_deflection_deg: expected -45 <= low <= high <= 45 [deg], "
                f"got {lo:g}, {hi:g}"
            )

    def draw(self, seed: int) -> dict[str, object]:
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0xE7A1]))
        wind = rng.uniform(0.0, self.max_wind_mps)
        current = rng.uniform(0.0, self.max_current_mps)
        a, b = rng.uniform(0.0, 2.0 * math.pi, 2)
        out: dict[str, object] = {
            "world.wind": [round(wind * math.cos(a), 4), round(wind * math.sin(a), 4)],
            "world.current": [round(current * math.cos(b), 4), round(current * math.sin(b), 4)],
        }
        if self.deforming:
            g = rng.uniform(-1.0, 1.0, (2, 2)) * self.max_shear_per_s / math.sqrt(2.0)
            out["world.current_gradient"] = np.round(g, 6).tolist()
            out["spill.spreading_mps"] = self.spreading_mps
        # drawn last, so that the wind, the current and the shear of a seed are those drawn
        # before these existed (tables from earlier sessions pair with new ones on them)
        factor = rng.uniform(*self.wind_drift_factor)
        deflection = rng.uniform(*self.wind_drift_deflection_deg)
        out["spill.wind_drift_factor"] = round(float(factor), 4)
        out["spill.wind_drift_deflection_deg"] = round(float(deflection), 2)
        return out


@dataclass
class Evaluation:
    """What to evaluate: the scenario, the outlines, the seeds and the conditions."""

    scenario: str = "paper-encircle"
    outlines: list[Outline] = field(default_factory=list)
    seeds: Sequence[int] = (0, 1, 2)
    conditions: Conditions = field(default_factory=Conditions)
    overrides: Sequence[str] = ()
    laps: float = 1.0
    speed_mps: float = 0.5
    limit_factor: float = 1.6
    search_allowance_s: float = 400.0


def camera_mode_override(scenario, mode: str) -> str:
    """The ``--set`` that puts the drone's camera of ``scenario`` in ``mode`` (image or
    geometry); StopIteration when it has no drone."""
    drone = next(i for i, v in enumerate(scenario.vehicles) if v.kind == "quadrotor")
    return f"vehicles[{drone}].camera.render.mode={mode}"


def corpus_outlines(n: int, seed: int = 0, families: Sequence[str] | None = None) -> list[Outline]:
    from encircle.world.corpus import FAMILIES, corpus

    shapes = corpus(n, seed, tuple(families) if families else tuple(FAMILIES))
    return [Outline(s.name, s.family, s.outline) for s in shapes]


def file_outlines(paths: Sequence[Path]) -> list[Outline]:
    """Outlines from files (GeoJSON in lon/lat or CSV in metres), each about its centroid."""
    from encircle.io.outline import read_outline

    out = []
    for path in paths:
        pts, _ = read_outline(path)
        out.append(Outline(Path(path).stem, "file", pts - pts.mean(axis=0)))
    return out


def repository_outlines() -> list[Outline]:
    """The outlines shipped in ``encircle/data/outlines`` (not generated)."""
    return file_outlines(sorted(DATA_OUTLINES.glob("*.*")))


def _write_outline(outline: Outline, folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{outline.name}.csv"
    rows = "\n".join(f"{x:.4f},{y:.4f}" for x, y in outline.points)
    path.write_text("x,y\n" + rows + "\n")
    return path


def make_jobs(ev: Evaluation, out: Path) -> list[Job]:
    """One job per outline and seed, each with its conditions and time limit."""
    if not ev.outlines:
        raise SweepError("evaluate: no outlines to evaluate")
    jobs: list[Job] = []
    for outline in ev.outlines:
        path = _write_outline(outline, out / "outlines")
        lap_s = outline.perimeter_m / ev.speed_mps
        duration = ev.limit_factor * ev.laps * lap_s + ev.search_allowance_s
        for seed in ev.seeds:
            drawn = ev.conditions.draw(seed * 1_000_003 + len(jobs))
            wind, current = drawn["world.wind"], drawn["world.current"]
            assert isinstance(wind, list) and isinstance(current, list)
            sets = [
                f"spill.outline={path}",
                f"mission.laps={ev.laps}",
                f"mission.speed_mps={ev.speed_mps}",
                *(f"{k}={json.dumps(v)}" for k, v in drawn.items()),
                *ev.overrides,
            ]
            params = (
                ("outline", outline.name),
                ("family", outline.family),
                ("perimeter_m", round(outline.perimeter_m, 1)),
                ("wind_mps", round(float(np.hypot(*wind)), 3)),
                ("current_mps", round(float(np.hypot(*current)), 3)),
                ("duration_s", round(duration)),
                *((k, json.dumps(v)) for k, v in drawn.items()),
            )
            jobs.append(Job(len(jobs), ev.scenario, tuple(sets), params, seed, round(duration)))
    return jobs


def _names(rows: list[dict]) -> tuple[str, str]:
    """The drone's and the first vessel's names, from the metric columns."""
    drones = {
        k.split(".")[1]
        for r in rows
        for k, v in r.items()
        if k.endswith(".kind") and v == "quadrotor"
    }
    vessels = {
        k.split(".")[1] for r in rows for k, v in r.items() if k.endswith(".kind") and v == "asv"
    }
    return (sorted(drones) or ["iris"])[0], (sorted(vessels) or ["medusa"])[0]


#: resamples of the bootstrap intervals (a fixed seed: the same rows give the same summary)
BOOTSTRAP_RESAMPLES = 2000


def _bootstrap(samples: tuple[np.ndarray, ...], statistic: Callable[..., np.ndarray]) -> list:
    """The 95 % percentile-bootstrap interval of ``statistic`` over missions (how far the
    figure could move with another draw of as many missions); two samples are paired (their
    missions resampled together). A statistic that no resample can move is its own interval
    (scipy refuses degenerate data)."""
    value = float(statistic(*samples))
    if all(np.ptp(s) == 0.0 for s in samples) or (
        len(samples) == 2 and np.ptp(samples[1] - samples[0]) == 0.0
    ):
        return [value, value]
    from scipy.stats import bootstrap

    res = bootstrap(
        samples,
        statistic,
        paired=len(samples) > 1,
        n_resamples=BOOTSTRAP_RESAMPLES,
        confidence_level=0.95,
        method="percentile",
        rng=np.random.default_rng(0),
    )
    return [float(res.confidence_interval.low), float(res.confidence_interval.high)]


def _interval(x: np.ndarray, statistic: Callable[..., np.ndarray]) -> list[float] | None:
    """The bootstrap interval of one evaluation's ``statistic``; None with fewer than 5."""
    return None if x.size < 5 else _bootstrap((x,), statistic)


def _median(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.median(x, axis=axis)


def _p90(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.percentile(x, 90, axis=axis)


def _stats(values: list[float]) -> dict[str, float | list[float] | None]:
    """Median, 90th percentile and largest over missions, with the median's and the 90th
    percentile's 95 % bootstrap intervals (the 90th percentile of 120 missions moves by
    several metres with another draw: compare two evaluations by their intervals)."""
    x = np.array([v for v in values if _finite(v)], dtype=float)
    if x.size == 0:
        return {
            "median": None,
            "p90": None,
            "max": None,
            "n": 0,
            "median_ci95": None,
            "p90_ci95": None,
        }
    return {
        "median": float(np.median(x)),
        "p90": float(np.percentile(x, 90)),
        "max": float(np.max(x)),
        "n": int(x.size),
        "median_ci95": _interval(x, _median),
        "p90_ci95": _interval(x, _p90),
    }


def summarise(rows: list[dict], laps: float) -> dict:
    """Success rate and the distributions over missions of the figures of merit."""
    drone, vessel = _names(rows)
    ok = [r for r in rows if r.get("status") == "ok"]
    for r in rows:
        r["success"] = bool(
            r.get("status") == "ok"
            and (r.get("encircling.laps") or 0.0) >= laps - 1e-6
            and not r.get("encircling.operating_area_excursions")
        )
    successes = [r for r in rows if r["success"]]

    def column(key: str, among: list[dict]) -> list:
        return [r.get(key) for r in among]

    return {
        "missions": len(rows),
        "failed_to_run": len(rows) - len(ok),
        "success_rate": len(successes) / len(rows) if rows else None,
        "operating_area_excursions": int(
            sum(r.get("encircling.operating_area_excursions") or 0 for r in ok)
        ),
        # missions with a vehicle launched outside the area (its transit in is no excursion)
        "started_outside_operating_area": sum(
            1
            for r in ok
            if r.get("encircling.started_outside_operating_area") not in (None, "", "[]", [])
        ),
        "drone_boundary_distance_p95_m": _stats(column(DRONE_P95.format(drone=drone), ok)),
        "vessel_offset_error_p95_m": _stats(column(VESSEL_P95.format(vessel=vessel), ok)),
        "time_to_first_sight_s": _stats(column("encircling.boundary_detected_at_s", ok)),
        "lost_boundary_s": _stats(column("encircling.lost_boundary_s", ok)),
        "boundary_out_of_view_s": _stats(column("encircling.boundary_out_of_view_s", ok)),
        "refused_plans": _stats(column("planner.refused", ok)),
        "real_time_factor": _stats(column("real_time_factor", ok)),
        "vehicles": {"drone": drone, "vessel": vessel},
    }


def worst(rows: list[dict], key: str, n: int = 3) -> list[dict]:
    ok = [r for r in rows if r.get("status") == "ok" and r.get(key) is not None]
    failed = [r for r in rows if not r.get("success")]
    ranked = sorted(ok, key=lambda r: -float(r[key]))
    picked = [*failed, *ranked]
    seen, out = set(), []
    for r in picked:
        if r["job"] not in seen:
            seen.add(r["job"])
            out.append(r)
    return out[:n]


def run_evaluation(
    ev: Evaluation,
    out: Path,
    backend: str = "local",
    address: str | None = None,
    workers: int | None = None,
    done: Callable[[], None] = lambda: None,
) -> tuple[list[dict], dict]:
    jobs = make_jobs(ev, out)
    rows = run_sweep(jobs, backend, address, workers, done)
    summary = summarise(rows, ev.laps)
    write_table(rows, out, "csv", name="evaluation.csv")
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    return rows, summary


def plot_distributions(rows: list[dict], summary: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    drone, vessel = summary["vehicles"]["drone"], summary["vehicles"]["vessel"]
    keys = [
        (DRONE_P95.format(drone=drone), "drone boundary distance p95 [m]"),
        (VESSEL_P95.format(vessel=vessel), "vessel offset error p95 [m]"),
        ("encircling.boundary_detected_at_s", "time to first sight [s]"),
        ("planner.refused", "refused plans"),
    ]
    fig, axes = plt.subplots(1, len(keys), figsize=(4 * len(keys), 3.2))
    for ax, (key, label) in zip(axes, keys, strict=True):
        x = [r.get(key) for r in rows if r.get("status") == "ok" and r.get(key) is not None]
        ax.hist(x, bins=20, color="tab:blue", alpha=0.8)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    rate = summary["success_rate"]
    fig.suptitle(f"{summary['missions']} missions, success {100 * (rate or 0):.0f} %", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


#: what ``compare_evaluations`` compares: (summary key, label, the column's name pattern)
PAIRED = (
    ("drone_boundary_distance_p95_m", "drone boundary distance p95 [m]", DRONE_P95),
    ("vessel_offset_error_p95_m", "vessel offset error p95 [m]", VESSEL_P95),
    ("time_to_first_sight_s", "time to first sight [s]", "encircling.boundary_detected_at_s"),
    ("lost_boundary_s", "time without the boundary [s]", "encircling.lost_boundary_s"),
    (
        "boundary_out_of_view_s",
        "time with the boundary out of view [s]",
        "encircling.boundary_out_of_view_s",
    ),
    ("refused_plans", "refused plans", "planner.refused"),
)


def read_evaluation(folder: Path) -> list[dict]:
    """The rows of an evaluation folder's ``evaluation.csv``, numbers as floats."""
    import csv

    table = Path(folder) / "evaluation.csv"
    if not table.is_file():
        raise SweepError(f"{folder}: no evaluation.csv (not an evaluation folder)")
    rows = []
    with table.open(newline="") as fh:
        for raw in csv.DictReader(fh):
            row: dict = {}
            for k, v in raw.items():
                try:
                    row[k] = float(v)
                except (TypeError, ValueError):
                    row[k] = None if v in ("", None) else v
            rows.append(row)
    return rows


def _mission(row: dict) -> tuple:
    return (row.get("param.outline"), row.get("seed"))


def _p90_difference(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.percentile(b, 90, axis=axis) - np.percentile(a, 90, axis=axis)


def _median_difference(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.median(b - a, axis=axis)


def compare_evaluations(a_rows: list[dict], b_rows: list[dict]) -> dict:
    """Evaluation B against A on the missions both ran (the same outline and seed; the same
    drawn conditions when both came from the same corpus and seeds): for each figure of
    merit, the median over missions of B - A and the change of the 90th percentile, each with
    its 95 % paired bootstrap interval (missions resampled together: far tighter than two
    evaluations' own intervals, as a mission's difficulty cancels)."""
    a_by = {_mission(r): r for r in a_rows if r.get("status") == "ok"}
    b_by = {_mission(r): r for r in b_rows if r.get("status") == "ok"}
    both = [m for m in a_by if m in b_by]
    out: dict = {"missions": len(both), "only_a": len(a_by) - len(both)}
    out["only_b"] = len(b_by) - len(both)
    drone, vessel = _names(a_rows + b_rows)
    for key, label, column in PAIRED:
        col = column.format(drone=drone, vessel=vessel)
        pairs = [(a_by[m].get(col), b_by[m].get(col)) for m in both]
        pairs = [(x, y) for x, y in pairs if _finite(x) and _finite(y)]
        a = np.array([x for x, _ in pairs], dtype=float)
        b = np.array([y for _, y in pairs], dtype=float)
        entry: dict = {"label": label, "n": len(pairs)}
        if len(pairs) >= 5:
            entry["median_a"], entry["median_b"] = float(np.median(a)), float(np.median(b))
            entry["p90_a"], entry["p90_b"] = (float(np.percentile(v, 90)) for v in (a, b))
            for name, statistic in (
                ("median_change", _median_difference),
                ("p90_change", _p90_difference),
            ):
                entry[name] = float(statistic(a, b))
                entry[f"{name}_ci95"] = _bootstrap((a, b), statistic)
        out[key] = entry
    return out


def _finite(v) -> bool:
    return isinstance(v, int | float) and math.isfinite(v)
