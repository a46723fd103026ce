"""Mission metrics (``metrics.json``) from the recorded time series.

Per vehicle: the convergence time (first time after which its path-following error, the one its
law drives to zero, stays below the threshold until the end), then the cross-track, along-track
and speed errors over the converged part: ``{"mean", "p95", "max"}`` of their magnitudes.
The ASV's errors are those of its control point, ``|delta|`` behind the virtual target along its
heading (eq. 18); the quadrotor's are those of its position against the virtual target.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from encircle.planning.planner import REFUSAL_KINDS, refusal_kind
from encircle.records import SimulationResult


def summary(values: np.ndarray) -> dict[str, float | None]:
    """``{"mean", "p95", "max"}`` of ``|values|`` (finite samples only; None when empty)."""
    v = np.abs(np.asarray(values, dtype=float))
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"mean": None, "p95": None, "max": None}
    return {
        "mean": float(np.mean(v)),
        "p95": float(np.percentile(v, 95)),
        "max": float(np.max(v)),
    }


def convergence_time(t: np.ndarray, error: np.ndarray, threshold: float) -> float | None:
    """First time after which ``error < threshold`` until the end; None if it never settles."""
    bad = ~(np.asarray(error) < threshold)  # NaN counts as not converged
    if not bad.any():
        return float(t[0])
    last_bad = int(np.flatnonzero(bad)[-1])
    if last_bad == len(t) - 1:
        return None
    return float(t[last_bad + 1])


def vehicle_metrics(
    series: dict[str, np.ndarray],
    kind: str,
    threshold: float,
    truth_estimate: tuple[float, ...] | None = None,
    estimate_name: str = "estimate",
) -> dict:
    t = series["t"]
    t_conv = convergence_time(t, series["pf_error"], threshold)
    window = t >= (t_conv if t_conv is not None else t[0])
    out = {
        "kind": kind,
        "converged": t_conv is not None,
        "convergence_time_s": t_conv,
        "cross_track_error_m": summary(series["cross_track"][window]),
        "along_track_error_m": summary(series["along_track"][window]),
        "speed_error": summary(series["speed_error"][window]),
        "path_following_error_m": summary(series["pf_error"][window]),
        "final_gamma": float(series["gamma"][-1]),
    }
    if truth_estimate is not None:
        est = np.column_stack([series["est_x"], series["est_y"], series["est_z"]])
        truth = np.zeros(3)
        truth[: len(truth_estimate)] = truth_estimate
        final = est[-1, : len(truth_estimate)]
        err = float(np.linalg.norm(est[-1] - truth))
        norm = float(np.linalg.norm(truth))
        out[estimate_name] = {
            "final": [float(x) for x in final],
            "true": [float(x) for x in truth_estimate],
            "final_error": err,
            "final_relative_error": err / norm if norm > 0 else None,
        }
    return out


def coordination_metrics(result: SimulationResult, pf_threshold: float) -> dict:
    """The ``coordination`` section: team convergence, final error, broadcasts, bytes.

    Convergence is the first time after which, to the end, every vehicle's path-following error
    stays below ``pf_threshold`` and every linked pair's along-path separation error below the
    scenario's ``separation_threshold_m``.
    """
    rec = result.coordination
    assert rec is not None
    scenario = result.scenario
    names = list(result.series)
    t = result.series[names[0]]["t"]
    worst_pf = np.max([result.series[n]["pf_error"] / pf_threshold for n in names], axis=0)
    sep = np.abs(np.column_stack(list(rec.separation_m.values())))
    worst_sep = np.max(sep, axis=1) / scenario.coordination.separation_threshold_m
    t_conv = convergence_time(t, np.maximum(worst_pf, worst_sep), 1.0)
    duration = float(result.sim_time_s)
    third = duration / 3.0

    def rate(lo: float, hi: float) -> float | None:
        count = sum(
            ((np.asarray(v) >= lo) & (np.asarray(v) < hi)).sum()
            for v in rec.broadcast_times.values()
        )
        return float(count) / len(names) / (hi - lo) if hi > lo else None

    return {
        "mode": scenario.coordination.mode,
        "convergence_time_s": t_conv,
        "final_error_m": float(np.max(sep[-1])) if len(sep) else None,
        "separation_error_m": summary(sep[t >= (t_conv if t_conv is not None else t[0])].ravel()),
        "broadcasts": {n: len(v) for n, v in rec.broadcast_times.items()},
        "broadcast_rate_hz": {
            "first_third": rate(0.0, third),
            "last_third": rate(duration - third, duration + 1e-9),
        },
        "messages_sent": int(sum(s["sent"] for s in rec.link_stats.values())),
        "messages_delivered": int(sum(s["delivered"] for s in rec.link_stats.values())),
        "bytes_sent": int(sum(s["bytes_sent"] for s in rec.link_stats.values())),
        "links": rec.link_stats,
    }


def refused_by_kind(replans: list[dict]) -> dict[str, int]:
    """How many plans each stage refused (every kind present, so the columns are stable)."""
    kinds = dict.fromkeys([k for _, k in REFUSAL_KINDS] + ["other"], 0)
    for r in replans:
        if r.get("refused"):
            kinds[refusal_kind(str(r["refused"]))] += 1
    return kinds


def encircling_metrics(result: SimulationResult, settle_s: float = 60.0) -> tuple[dict, dict, dict]:
    """``(encircling, planner, per-vehicle boundary figures)`` of an encircling run.

    Boundary distances are horizontal distances to the true boundary (the iso-contour of the
    spill field at the detection threshold), taken from first detection + ``settle_s``.
    """
    rec = result.encircling
    assert rec is not None
    t = next(iter(result.series.values()))["t"]
    detected = rec.detected_at_s
    window = t >= (detected + settle_s) if detected is not None else np.zeros(len(t), bool)
    per_vehicle = {}
    for name, distances in rec.signed_distance.items():
        d = np.asarray(distances, dtype=float)
        per_vehicle[name] = {
            "boundary_distance_m": summary(d[window]),
            "boundary_offset_error_m": summary((d - rec.desired_offset_m[name])[window]),
            "desired_boundary_offset_m": rec.desired_offset_m[name],
        }
    done = [r for r in rec.replans if r.get("updated") and r.get("kind", "boundary") == "boundary"]

    def stat(key: str) -> dict[str, float | None]:
        x = np.array([r[key] for r in done], dtype=float)
        return (
            {"median": float(np.median(x)), "p95": float(np.percentile(x, 95))}
            if len(x)
            else {"median": None, "p95": None}
        )

    encircling: dict[str, Any] = {
        "boundary_detected_at_s": detected,
        "laps": float(rec.laps),
        "perimeter_covered_fraction": float(rec.covered_bins.mean()),
        "path_messages": rec.path_messages,
        "path_bytes": rec.path_bytes,
        "path_gaps": rec.path_gaps,
        "lost_boundary_episodes": len(rec.lost_episodes),
        "lost_boundary_s": float(sum(b - a for a, b in rec.lost_episodes)),
        "longest_lost_s": float(max((b - a for a, b in rec.lost_episodes), default=0.0)),
        "continuations": rec.continuations,
        "boundary_out_of_view_s": float(rec.out_of_view_s),
        "operating_area_excursions": rec.operating_area_excursions,
        "started_outside_operating_area": list(rec.started_outside),
    }
    if rec.altitudes:
        z = np.array([a for _, a in rec.altitudes])
        encircling["drone_altitude_m"] = {
            "min": float(z.min()),
            "mean": float(z.mean()),
            "max": float(z.max()),
        }
    if rec.camera_tilts:
        t_frames, tilt = np.array(rec.camera_tilts).T
        encircling["camera_tilt_deg"] = {
            "min": float(tilt.min()),
            "mean": float(tilt.mean()),
            "max": float(tilt.max()),
            # from each frame taken tilted to the next
            "tilted_s": float(np.sum(np.diff(t_frames)[tilt[:-1] != 0.0])),
        }
    if rec.path_curvature_ratio:
        encircling["vessel_path_curvature_over_limit"] = dict(rec.path_curvature_ratio)
        encircling["vessel_offset_paths_refused"] = dict(rec.offset_paths_refused)
    if rec.obstacles:
        encircling["obstacle_clearance_m"] = dict(rec.obstacle_clearance_m)
        encircling["keep_out_violations"] = rec.keep_out_violations
    if rec.min_vessel_separation_m is not None:
        encircling["min_vessel_separation_m"] = float(rec.min_vessel_separation_m)
    if rec.team is not None:
        encircling["team"] = dict(rec.team)
    if rec.dispersant is not None:
        keep = ("history", "points", "last_sprayed_s", "snapshots")  # figures, not the table
        encircling["dispersant"] = {k: v for k, v in rec.dispersant.items() if k not in keep}
    planner = {
        "replans": len(done),
        # frames after first sight whose own plan was refused (an approach or a search plan
        # flown instead counts too; approach plans before first sight do not)
        "refused": sum(1 for r in rec.replans if r.get("refused")),
        "refused_by_kind": refused_by_kind(rec.replans),
        "latency_ms": stat("latency_ms"),
        # each vessel's offset-path builds (planning/offset.py): wall time, like latency_ms,
        # of the whole build and of its fit alone (fit_*: issue 16 bounds the fit's latency)
        "offset_build_ms": {
            name: {
                "builds": len(ms),
                **_median_p95(ms),
                **_median_p95(rec.offset_fit_ms.get(name, []), "fit_"),
            }
            for name, ms in rec.offset_build_ms.items()
        },
        "detection_ms": stat("detection_ms"),
        "render_ms": stat("render_ms"),
        "fit_rms_m": float(np.median([r["fit_rms_m"] for r in done])) if done else None,
        "control_points_max": int(max(r["control_points"] for r in done)) if done else 0,
    }
    return encircling, planner, per_vehicle


def _median_p95(ms: list[float], prefix: str = "") -> dict:
    """The median and 95th percentile of wall times (None for none)."""
    return {
        f"{prefix}median": float(np.median(ms)) if ms else None,
        f"{prefix}p95": float(np.percentile(ms, 95)) if ms else None,
    }


def mission_metrics(result: SimulationResult, wall_time_s: float) -> dict:
    scenario = result.scenario
    threshold = scenario.simulation.convergence_threshold_m
    vehicles = {}
    for spec in scenario.vehicles:
        label, truth = result.estimates[spec.name]
        vehicles[spec.name] = vehicle_metrics(
            result.series[spec.name], spec.kind, threshold, truth, label
        )
        vehicles[spec.name]["model"] = spec.model.type
    sim_time = float(result.sim_time_s)
    out = {
        "scenario": scenario.name,
        "seed": scenario.seed,
        "sim_time_s": sim_time,
        "wall_time_s": float(wall_time_s),
        "real_time_factor": sim_time / wall_time_s if wall_time_s > 0 else None,
        "timing_s": {k: float(v) for k, v in result.timing_s.items()},
        "vehicles": vehicles,
    }
    if result.coordination is not None:
        out["coordination"] = coordination_metrics(result, threshold)
    if getattr(result, "faults", None) is not None:
        out["faults"] = result.faults
    if result.encircling is not None:
        encircling, planner, per_vehicle = encircling_metrics(result)
        out["encircling"], out["planner"] = encircling, planner
        for name, figures in per_vehicle.items():
            vehicles[name].update(figures)
    nulled: list[str] = []
    out = finite(out, nulled=nulled)
    out["warnings"] = mission_warnings(out) + [
        f"{path}: not a finite number, written as null" for path in nulled
    ]
    return out


def mission_warnings(metrics: dict) -> list[str]:
    """What a reader of the metrics must not miss: a mission that never saw its spill."""
    out = []
    encircling = metrics.get("encircling")
    if encircling is not None and encircling.get("boundary_detected_at_s") is None:
        out.append("the spill was never detected: the encircling figures describe a search only")
    return out


def finite(value: Any, path: str = "", nulled: list[str] | None = None) -> Any:
    """``value`` with every NaN or infinity (at any depth) replaced by None; their paths are
    appended to ``nulled``. JSON has no NaN, and a reader must not meet one."""
    if isinstance(value, dict):
        return {k: finite(v, f"{path}.{k}" if path else str(k), nulled) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v, f"{path}[{i}]", nulled) for i, v in enumerate(value)]
    if isinstance(value, float | np.floating) and not math.isfinite(float(value)):
        if nulled is not None:
            nulled.append(path)
        return None
    return value
