"""Run a scenario and write its outputs: metrics.json, the scenario, time series and figures.

Files are written to a temporary name and renamed, so an interrupted run never leaves a
half-written metrics file behind.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np

from encircle import signals
from encircle.analysis.coordination_plots import plot_coordination
from encircle.analysis.metrics import mission_metrics
from encircle.analysis.plots import plot_errors, plot_xy
from encircle.background import Background
from encircle.config.feasibility import check_feasibility
from encircle.config.loading import scenario_to_yaml
from encircle.config.scenario import Scenario
from encircle.contracts import Recorder
from encircle.errors import EncircleError
from encircle.io.mcap_log import McapLog
from encircle.records import RECORD_FIELDS, SimulationResult
from encircle.sim.engine import Simulation


def _atomic_write(path: FsPath, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def replayable(scenario: Scenario, out: FsPath) -> Scenario:
    """The scenario as the run folder keeps it: its outline file copied beside it (and named
    relative to it) and the geographic origin actually used written out, so that
    ``encircle run DIR/scenario.yaml`` replays the run from anywhere."""
    if scenario.spill is None or scenario.spill.outline is None:
        return scenario
    from encircle.config.scenario import OriginSpec, spill_outline

    source = FsPath(scenario.spill.outline)
    copy = out / f"outline{source.suffix.lower()}"
    if source.resolve() != copy.resolve():
        tmp = copy.with_name(copy.name + ".tmp")
        shutil.copyfile(source, tmp)
        os.replace(tmp, copy)
    kept = scenario.model_copy(deep=True)
    assert kept.spill is not None
    origin = spill_outline(scenario)[1]
    kept.spill.outline = copy.name
    if origin is not None:
        kept.world.origin = OriginSpec(lat=origin[0], lon=origin[1])
    return kept


def _figures(result: SimulationResult, out: FsPath) -> list[FsPath]:
    """The PNG figures the run has data for (no coordination figure without a team, no
    encircling figures without a spill)."""
    written = [plot_xy(result, out / "xy.png"), plot_errors(result, out / "errors.png")]
    if result.coordination is not None:
        written.append(plot_coordination(result, out / "coordination.png"))
    if result.encircling is not None:
        from encircle.analysis import encircling_plots as ep

        written.append(ep.plot_encircling_xy(result, out / "encircling_xy.png"))
        written.append(ep.plot_boundary_distances(result, out / "boundary_distances.png"))
        written.append(ep.plot_point_clouds(result, out / "point_clouds.png"))
        altitude = ep.plot_altitude(result, out / "altitude.png")
        if altitude is not None:
            written.append(altitude)
        written.append(ep.plot_curvature(result, out / "curvature.png"))
        from encircle.analysis.coverage_plots import plot_coverage

        coverage = plot_coverage(result, out / "coverage.png")
        if coverage is not None:
            written.append(coverage)
        frame = ep.save_camera_frame(result, out / "camera_frame.png")
        if frame is not None:
            written.append(frame)
    return written


def write_outputs(
    result: SimulationResult,
    metrics: dict,
    out: FsPath,
    run_id: str | None = None,
    step: Callable[[str], None] | None = None,
) -> list[FsPath]:
    """Every output file; ``step`` is told what is being written (for a progress display).
    The wall time of each part is added to ``metrics["timing_s"]["post_run"]`` when the
    metrics carry timings (the metrics file is written last, so it holds them all)."""
    post = metrics.get("timing_s", {}).setdefault("post_run", {}) if "timing_s" in metrics else {}
    clock = {"what": "tables", "t": time.perf_counter()}

    def say(what: str) -> None:
        now = time.perf_counter()
        post[clock["what"]] = post.get(clock["what"], 0.0) + now - clock["t"]
        clock.update(what=what, t=now)
        signals.check()
        if step is not None:
            step(what)

    out.mkdir(parents=True, exist_ok=True)
    outputs = result.scenario.outputs
    animation = None
    if result.encircling is not None and outputs.animation:
        from encircle.analysis import encircling_plots as ep

        # drawn in a child beside the tables and figures (it needs only the result)
        animation = Background(
            ep.save_animation,
            result,
            out / "mission.gif",
            outputs.animation_frames,
            out / "mission.mp4" if outputs.video else None,
            leftovers=[out / "mission.gif.tmp", out / "mission.tmp.mp4"],
        )
    try:
        return _write_files(result, metrics, out, run_id, say, post, animation)
    finally:
        if animation is not None:
            animation.cancel()  # only if it is still running (an error, a signal)


def _write_files(
    result: SimulationResult,
    metrics: dict,
    out: FsPath,
    run_id: str | None,
    say: Callable[[str], None],
    post: dict,
    animation: Background | None,
) -> list[FsPath]:
    written = []
    scenario_file = out / "scenario.yaml"
    header = f"# encircle run {run_id}\n" if run_id else ""
    _atomic_write(scenario_file, header + scenario_to_yaml(replayable(result.scenario, out)))
    written.append(scenario_file)
    for name, series in result.series.items():
        csv = out / f"timeseries_{name}.csv"
        table = np.column_stack([series[f] for f in RECORD_FIELDS])
        tmp = csv.with_name(csv.name + ".tmp")
        np.savetxt(
            tmp, table, delimiter=",", header=",".join(RECORD_FIELDS), comments="", fmt="%.9g"
        )
        os.replace(tmp, csv)
        written.append(csv)
    outputs = result.scenario.outputs
    if outputs.figures:
        say("figures")
        written += _figures(result, out)
    if animation is not None:
        say("animation")  # the wait for it, after the figures
        paths, took = animation.result()
        written += paths
        if "timing_s" in metrics:  # what drawing it took, beside the rest (not in the sum)
            metrics["timing_s"]["post_run_beside"] = {"animation": took}
    say("metrics")  # an interrupted run leaves no metrics
    metrics_file = out / "metrics.json"
    _atomic_write(metrics_file, json.dumps(metrics, indent=2, allow_nan=False) + "\n")
    written.append(metrics_file)
    return written


def _live_view(recorders: list, live: LiveOptions) -> Recorder:
    from encircle.io.live import LiveView

    logs = [r for r in recorders if isinstance(r, McapLog)]
    if not logs:
        for r in recorders:
            r.close()
        raise EncircleError("--live streams the log's channels: it needs --out and outputs.mcap")
    try:
        view = LiveView(logs[0].context, live.host, live.port, live.speed)
    except Exception as exc:  # the port is taken, the host is not ours
        for r in recorders:
            r.close()
        raise EncircleError(f"--live: cannot serve on {live.host}:{live.port} ({exc})") from None
    if live.ready is not None:
        live.ready(view.url)
    return view


def _mcap_log(
    scenario: Scenario, path: FsPath, names: list[str], metadata: dict[str, str]
) -> McapLog:
    """The log with what it needs of the scenario: the drone's camera, the geographic origin."""
    from encircle.config.scenario import QuadrotorSpec, spill_outline
    from encircle.io.mcap_log import CameraModel

    drone = next((v for v in scenario.vehicles if isinstance(v, QuadrotorSpec)), None)
    camera = None
    if drone is not None:
        from encircle.perception.camera import drone_camera

        lens = drone_camera(drone.camera, scenario.simulation.navigation).distortion
        d = tuple(float(c) for c in lens.coefficients()) if lens is not None else (0.0,) * 5
        camera = CameraModel(drone.name, drone.camera.intrinsics, drone.camera.mount, d)
    origin = scenario.world.origin
    latlon = (origin.lat, origin.lon) if origin is not None else None
    if scenario.spill is not None:
        latlon = spill_outline(scenario)[1] or latlon
    offset = time.time_ns() if scenario.outputs.time_base == "wall" else 0
    return McapLog(
        path, names, scenario.outputs.log_image_every_s, metadata, camera, latlon, offset
    )


@dataclass(frozen=True)
class LiveOptions:
    """``--live``: where to serve the run and how fast to play it (None: as fast as it can);
    ``ready`` is told the URL once the server listens."""

    host: str = "127.0.0.1"
    port: int = 8765
    speed: float | None = 1.0
    ready: Callable[[str], None] | None = None


def _ticker(
    sim: Simulation,
    scenario: Scenario,
    progress: Callable[[float], None] | None,
    status: Callable[[str, float, float], None] | None,
) -> Callable[[float], None] | None:
    """The engine's progress callback: the plain time, and the mission's phase and share done
    (a mission that stops on laps says how far it is; others go by the duration)."""
    if status is None:
        return progress
    mission_status = getattr(sim.mission, "status", None)

    def tick(t: float) -> None:
        if progress is not None:
            progress(t)
        by_time = t / scenario.duration_s
        phase, done = mission_status(t) if mission_status is not None else ("running", by_time)
        status(phase, min(1.0, max(done, by_time)), t)

    return tick


def run_scenario(
    scenario: Scenario,
    out: FsPath | None = None,
    progress: Callable[[float], None] | None = None,
    run_id: str | None = None,
    live: LiveOptions | None = None,
    status: Callable[[str, float, float], None] | None = None,
    simulation: Simulation | None = None,
) -> tuple[SimulationResult, dict]:
    """Simulate ``scenario``; when ``out`` is given, write every output there.

    The MCAP log is written as the run goes and closed whatever happens (Ctrl-C, an error), so
    it stays a valid file; the metrics are written only for a finished run. ``simulation``: one
    built already (the world process's, whose vehicles run elsewhere).
    """
    start = time.perf_counter()
    sim = Simulation(scenario) if simulation is None else simulation
    recorders: list = [signals.Checkpoint()]
    if out is not None and scenario.outputs.mcap:
        out.mkdir(parents=True, exist_ok=True)
        from encircle import __version__

        names = [v.name for v in scenario.vehicles]
        metadata = {
            "run_id": run_id or "",
            "scenario": scenario.name,
            "seed": str(scenario.seed),
            "encircle_version": __version__,
            "scenario_yaml": scenario_to_yaml(scenario),
        }
        recorders.append(_mcap_log(scenario, out / "run.mcap", names, metadata))
    if live is not None:
        recorders.append(_live_view(recorders, live))
    try:
        result = sim.run(progress=_ticker(sim, scenario, progress, status), recorders=recorders)
    finally:
        closing = time.perf_counter()
        for recorder in recorders:
            recorder.close()
    closed = time.perf_counter()
    wall = closed - start
    metrics = mission_metrics(result, wall)
    metrics["timing_s"]["post_run"] = {"close_logs": closed - closing}
    metrics["warnings"] = check_feasibility(scenario) + metrics["warnings"]
    metrics.update(getattr(sim, "extra_metrics", dict)())
    if run_id is not None:
        metrics = {"run_id": run_id, **metrics}
    if out is not None:
        t_end = float(result.sim_time_s)
        step = None if status is None else (lambda what: status(f"writing {what}", 1.0, t_end))
        write_outputs(result, metrics, out, run_id, step)
    return result, metrics
