"""Mission metrics (``metrics.json``) from the recorded time series.

Per vehicle: the convergence time (first time after which its path-following error, the one its
law drives to zero, stays below the threshold until the end), then the cross-track, along-track
and speed errors over the converged part: ``{"mean", "p95", "max"}`` of their magnitudes.
The ASV's errors are those of its control point, ``|delta|`` behind the virtual target along its
heading (eq. 18); the quadrotor's are those of its position against the virtual target.
"""

from __future__ import annotations

import numpy as np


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
    series: dict[str, np.ndarray], kind: str, threshold: float, truth_estimate=None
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
        name = "current_estimate" if kind == "asv" else "disturbance_estimate"
        final = est[-1, : len(truth_estimate)]
        err = float(np.linalg.norm(est[-1] - truth))
        norm = float(np.linalg.norm(truth))
        out[name] = {
            "final": [float(x) for x in final],
            "true": [float(x) for x in truth_estimate],
            "final_error": err,
            "final_relative_error": err / norm if norm > 0 else None,
        }
    return out


def coordination_metrics(result, pf_threshold: float) -> dict:
    """The ``coordination`` section: team convergence, final error, broadcasts, bytes.

    Convergence is the first time after which, to the end, every vehicle's path-following error
    stays below ``pf_threshold`` and every linked pair's along-path separation error below the
    scenario's ``separation_threshold_m``.
    """
    rec = result.coordination
    scenario = result.scenario
    names = list(result.series)
    t = result.series[names[0]]["t"]
    worst_pf = np.max([result.series[n]["pf_error"] / pf_threshold for n in names], axis=0)
    sep = np.abs(np.column_stack(list(rec.separation_m.values())))
    worst_sep = np.max(sep, axis=1) / scenario.coordination.separation_threshold_m
    t_conv = convergence_time(t, np.maximum(worst_pf, worst_sep), 1.0)
    duration = float(result.sim_time_s)
    third = duration / 3.0

    def rate(lo, hi):
        count = sum(((np.asarray(v) >= lo) & (np.asarray(v) < hi)).sum()
                    for v in rec.broadcast_times.values())  # fmt: skip
        return float(count) / len(names) / (hi - lo) if hi > lo else None

    return {
        "mode": scenario.coordination.mode,
        "convergence_time_s": t_conv,
        "final_error_m": float(np.max(sep[-1])) if len(sep) else None,
        "separation_error_m": summary(sep[t >= (t_conv if t_conv is not None else t[0])].ravel()),
        "broadcasts": {n: len(v) for n, v in rec.broadcast_times.items()},
        "broadcast_rate_hz": {"first_third": rate(0.0, third),
                              "last_third": rate(duration - third, duration + 1e-9)},
        "messages_sent": int(sum(s["sent"] for s in rec.link_stats.values())),
        "messages_delivered": int(sum(s["delivered"] for s in rec.link_stats.values())),
        "bytes_sent": int(sum(s["bytes_sent"] for s in rec.link_stats.values())),
        "links": rec.link_stats,
    }  # fmt: skip


def mission_metrics(result, wall_time_s: float) -> dict:
    scenario = result.scenario
    threshold = scenario.simulation.convergence_threshold_m
    vehicles = {}
    for spec in scenario.vehicles:
        truth = scenario.world.current if spec.kind == "asv" else spec.disturbance_mps2
        vehicles[spec.name] = vehicle_metrics(result.series[spec.name], spec.kind, threshold, truth)
        if spec.kind == "asv":
            vehicles[spec.name]["model"] = spec.model
    sim_time = float(result.sim_time_s)
    out = {
        "scenario": scenario.name,
        "seed": scenario.seed,
        "sim_time_s": sim_time,
        "wall_time_s": float(wall_time_s),
        "real_time_factor": sim_time / wall_time_s if wall_time_s > 0 else None,
        "vehicles": vehicles,
    }
    if result.coordination is not None:
        out["coordination"] = coordination_metrics(result, threshold)
    return out
