"""The ``encircle`` command line: run missions, list and show scenarios, validate files."""

from __future__ import annotations

import datetime as _dt
import logging
import sys
from pathlib import Path as FsPath
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table
from rich.text import Text

from encircle.config.builtins import BUILTINS
from encircle.config.loading import ScenarioError, load_scenario
from encircle.errors import EncircleError

app = typer.Typer(
    help="A quadrotor and a team of ASVs find the boundary of a chemical spill and encircle it.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts hold units in brackets, e.g. [s], not markup
)
scenarios_app = typer.Typer(
    help="List the built-in scenarios, or show one as complete YAML.", rich_markup_mode=None
)
app.add_typer(scenarios_app, name="scenarios")

# no markup: messages and tables hold units and names in brackets ("[m]", "encircle[ray]",
# a file called "[/x.csv") that rich would otherwise read as style tags
err_console = Console(stderr=True, markup=False, highlight=False)
out_console = Console(markup=False, highlight=False)
log = logging.getLogger("encircle")


def _fail(message: str) -> None:
    """Invalid input: one line on stderr, exit code 2, no traceback."""
    err_console.print(f"error: {message}", style="red", highlight=False, soft_wrap=True)
    raise typer.Exit(code=2)


def _fmt(value, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _summary_table(metrics: dict) -> Table:
    """The end-of-run table: one row per vehicle, then the team's figures in the caption."""
    encircling = "encircling" in metrics
    table = Table(title=f"{metrics['scenario']} (seed {metrics['seed']})")
    columns = [
        "vehicle",
        "converged at [s]",
        "cross-track p95 [m]",
        "along-track p95 [m]",
        "speed error p95 [m/s]",
    ]
    if encircling:
        columns += ["boundary distance p95 [m]", "boundary offset error p95 [m]"]
    for col in columns:
        table.add_column(col, justify="right" if col != "vehicle" else "left")
    for name, v in metrics["vehicles"].items():
        conv = v["convergence_time_s"]
        row = [
            f"{name} ({v['kind']})",
            "never" if conv is None else f"{conv:.1f}",
            _fmt(v["cross_track_error_m"]["p95"], 3),
            _fmt(v["along_track_error_m"]["p95"], 3),
            _fmt(v["speed_error"]["p95"], 3),
        ]
        if encircling:
            row += [
                _fmt(v["boundary_distance_m"]["p95"]),
                _fmt(v["boundary_offset_error_m"]["p95"]),
            ]
        table.add_row(*row)
    lines = []
    if "coordination" in metrics:
        c = metrics["coordination"]
        rate = c["broadcast_rate_hz"]
        lines.append(
            f"team converged at {_fmt(c['convergence_time_s'], 1)} s; "
            f"{sum(c['broadcasts'].values())} broadcasts ({_fmt(rate['first_third'])} Hz per "
            f"vehicle in the first third, {_fmt(rate['last_third'])} Hz in the last), "
            f"{c['bytes_sent']} bytes"
        )
    if encircling:
        e, p = metrics["encircling"], metrics["planner"]
        lines.append(
            f"spill first seen at {_fmt(e['boundary_detected_at_s'], 0)} s; {e['laps']:.2f} laps, "
            f"{100 * e['perimeter_covered_fraction']:.0f} % of the perimeter; {p['replans']} "
            f"re-plans, planner {_fmt(p['latency_ms']['median'])} ms median, fit RMS "
            f"{_fmt(p['fit_rms_m'], 3)} m"
        )
        team, spray = e.get("team"), e.get("dispersant")
        if team is not None:
            lines.append(
                f"boundary closed at {_fmt(team['closed_at_s'], 0)} s ({team['refits']} refits); "
                f"closest vessels {_fmt(e.get('min_vessel_separation_m'), 1)} m"
            )
        if spray is not None:
            lines.append(
                f"edge sprayed {100 * spray['sprayed_share']:.1f} %, all of it at "
                f"{_fmt(spray['first_full_coverage_s'], 0)} s (bound {_fmt(spray['bound_s'], 0)}"
                f" s), {spray['dispersant_l']:.0f} l of dispersant"
            )
    rtf = metrics["real_time_factor"]
    lines.append(
        f"{metrics['sim_time_s']:.0f} s simulated in {metrics['wall_time_s']:.1f} s"
        + (f" ({rtf:.0f}x real time)" if rtf else "")
    )
    table.caption = "\n".join(lines)
    return table


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(help="built-in scenario name or a YAML file")],
    out: Annotated[
        FsPath | None,
        typer.Option("--out", help="output folder [default: runs/<scenario>-<timestamp>/]"),
    ] = None,
    seed: Annotated[int | None, typer.Option(help="random seed (overrides the file's)")] = None,
    duration: Annotated[
        float | None, typer.Option("--duration", help="simulated time [s] (overrides the file's)")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="override a field: path.to.field=VALUE (VALUE is YAML); repeatable, e.g. "
            "--set vehicles[0].gains.k_gamma=0.4 --set world.current=[0.1,0]",
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar or table")] = False,
    faults: Annotated[
        list[str] | None,
        typer.Option("--faults", help="inject faults: a preset name or a YAML file; repeatable"),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="replace a previous run's files in --out")
    ] = False,
    no_figures: Annotated[
        bool, typer.Option("--no-figures", help="no PNG figures, GIF or video after the run")
    ] = False,
    no_gif: Annotated[bool, typer.Option("--no-gif", help="no GIF or video after the run")] = False,
    live: Annotated[
        bool, typer.Option("--live", help="stream the run to Foxglove/Lichtblick as it goes")
    ] = False,
    host: Annotated[str, typer.Option(help="live view: address to bind")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="live view: port (0: any free port)")] = 8765,
    speed: Annotated[
        str, typer.Option(help="live view: simulated seconds per second, or max")
    ] = "1",
) -> None:
    """Run a mission and write metrics.json, the scenario, time series (CSV) and figures."""
    from encircle import rundir, signals
    from encircle.config.feasibility import check_feasibility

    logging.basicConfig(level=logging.WARNING if quiet else logging.INFO, format="%(message)s")
    for noisy_library in ("matplotlib", "PIL"):
        logging.getLogger(noisy_library).setLevel(logging.WARNING)
    overrides = list(set_ or [])
    if no_figures:
        overrides += ["outputs.figures=false", "outputs.animation=false"]
    elif no_gif:
        overrides += ["outputs.animation=false"]
    try:
        sc = load_scenario(scenario, overrides, seed=seed, duration_s=duration, faults=faults)
        for warning in check_feasibility(sc):
            err_console.print(f"warning: {warning}", style="yellow", soft_wrap=True)
        signals.check()
        folder = rundir.claim(out, sc.name, force)
    except EncircleError as exc:
        _fail(str(exc))
    except KeyboardInterrupt as exc:
        err_console.print(f"interrupted ({signals.name(exc)}) before the run; nothing was written")
        raise typer.Exit(code=signals.exit_code(exc)) from None
    live_options = _live_options(live, host, port, speed, quiet)
    try:
        signals.check()
        metrics = _run_with_progress(sc, folder.path, quiet, folder.run_id, live_options)
    except EncircleError as exc:  # e.g. a plug-in that fails to build
        _fail(str(exc))
    except KeyboardInterrupt as exc:
        log_file = folder.path / "run.mcap"
        said = f"{log_file} holds the run so far" if log_file.exists() else "no log was written"
        err_console.print(
            f"interrupted ({signals.name(exc)}): {said}; no metrics were written", soft_wrap=True
        )
        raise typer.Exit(code=signals.exit_code(exc)) from None
    finally:
        folder.release()
    if not quiet:
        out_console.print(_summary_table(metrics))
        log.info("outputs in %s", folder.path)


def _live_options(live: bool, host: str, port: int, speed: str, quiet: bool):
    """``--live`` as runner options (or None); an invalid --speed or --port is refused."""
    from encircle.runner import LiveOptions

    if not live:
        return None
    if speed == "max":
        rate = None
    else:
        try:
            rate = float(speed)
        except ValueError:
            rate = -1.0
        if not (rate > 0 and rate < 1e6):
            _fail(f"--speed: expected a positive number or max, got {speed!r}")
    if not 0 <= port <= 65535:
        _fail(f"--port: expected 0-65535, got {port}")

    def ready(url: str) -> None:
        # always said (also with --quiet): a viewer needs the address
        err_console.print(
            f"live view on {url}: in Foxglove or Lichtblick, Open connection -> Foxglove "
            f"WebSocket -> {url}",
            soft_wrap=True,
        )

    return LiveOptions(host, port, rate, ready)


def _run_with_progress(sc, out: FsPath, quiet: bool, run_id: str, live=None) -> dict:
    from encircle.runner import run_scenario

    if quiet:
        return run_scenario(sc, out, run_id=run_id, live=live)[1]
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f} %  t = {task.fields[t]:.0f} s"),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
    ) as bar:
        task = bar.add_task(sc.name, total=1.0, t=0.0)

        def status(phase: str, done: float, t: float) -> None:
            bar.update(task, completed=done, description=f"{sc.name}: {phase}", t=t)

        return run_scenario(sc, out, run_id=run_id, live=live, status=status)[1]


@scenarios_app.callback(invoke_without_command=True)
def scenarios(ctx: typer.Context) -> None:
    """List the built-in scenarios."""
    if ctx.invoked_subcommand is not None:
        return
    table = Table(title="built-in scenarios")
    table.add_column("name")
    table.add_column("description")
    for name, factory in BUILTINS.items():
        table.add_row(name, factory().description)
    out_console.print(table)


@scenarios_app.command("show")
def scenarios_show(
    name: Annotated[str, typer.Argument(help="built-in scenario name")],
) -> None:
    """Print the complete YAML of a built-in scenario, every default explicit."""
    if name not in BUILTINS:
        _fail(f"{name}: no such built-in scenario (built-ins: {', '.join(sorted(BUILTINS))})")
    from encircle.config.loading import scenario_to_commented_yaml

    sys.stdout.write(scenario_to_commented_yaml(BUILTINS[name]()))


@app.command()
def validate(
    scenario: Annotated[str, typer.Argument(help="a YAML scenario file or built-in name")],
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="override a field: path.to.field=VALUE")
    ] = None,
    faults: Annotated[
        list[str] | None, typer.Option("--faults", help="a fault preset or YAML file; repeatable")
    ] = None,
) -> None:
    """Check a scenario file; print 'ok' or the first problem (exit code 2)."""
    from encircle.config.feasibility import check_feasibility

    try:
        sc = load_scenario(scenario, set_ or [], faults=faults)
        warnings = check_feasibility(sc)
    except ScenarioError as exc:
        _fail(str(exc))
    for warning in warnings:
        err_console.print(f"warning: {warning}", style="yellow", soft_wrap=True)
    out_console.print(f"ok: {sc.name} ({len(sc.vehicles)} vehicle(s), {sc.duration_s:g} s)")


@app.command("faults")
def faults_command(
    scenario: Annotated[
        str | None, typer.Argument(help="also say which presets apply to this scenario")
    ] = None,
) -> None:
    """List the fault presets and what each does (for a scenario: whether it applies, and why)."""
    from encircle.config.faults import PRESET_HELP, PRESETS

    table = Table(title="fault presets (--faults NAME)" + (f" for {scenario}" if scenario else ""))
    table.add_column("preset")
    table.add_column("what it does")
    if scenario is not None:
        table.add_column(f"on {scenario}")
    for name in PRESETS:
        row = [name, PRESET_HELP[name]]
        if scenario is not None:
            try:
                load_scenario(scenario, faults=[name])
                row.append("applies")
            except ScenarioError as exc:
                row.append(str(exc).split(": ", 1)[-1])
        table.add_row(*row)
    out_console.print(table)


@app.command()
def report(
    folder: Annotated[FsPath, typer.Argument(help="a run folder (holding metrics.json)")],
) -> None:
    """Write FOLDER/report.html: one self-contained page with the metrics, figures, scenario."""
    from encircle.analysis.report import ReportError, write_report

    try:
        out = write_report(folder)
    except ReportError as exc:
        _fail(str(exc))
    out_console.print(f"wrote {out}")


@app.command()
def compare(
    folders: Annotated[list[FsPath], typer.Argument(help="two or more run folders")],
    csv_file: Annotated[
        FsPath | None, typer.Option("--csv", help="also write the table as CSV")
    ] = None,
    metric: Annotated[
        list[str] | None,
        typer.Option("--metric", help="only metrics matching this glob, e.g. 'vehicles.*.p95'"),
    ] = None,
) -> None:
    """Tabulate the metrics of several runs side by side: the headline first, differences in
    yellow. Two evaluation folders (``encircle evaluate``): B against A on the missions both
    ran, each change with its 95 % paired bootstrap interval."""
    import csv

    from encircle.analysis.report import ReportError
    from encircle.analysis.report import compare as compare_runs

    evaluations = [(f / "evaluation.csv").is_file() for f in folders]
    if any(evaluations):
        if len(folders) != 2 or not all(evaluations):
            _fail(
                "compare: two evaluation folders (each with evaluation.csv), or run folders; "
                f"got {', '.join(str(f) for f in folders)}"
            )
        _compare_evaluations(*folders)
        return

    if csv_file is not None and (csv_file.is_dir() or not csv_file.parent.is_dir()):
        _fail(f"--csv {csv_file}: expected a file in an existing folder")
    try:
        header, rows = compare_runs(folders, metric)
    except ReportError as exc:
        _fail(str(exc))
    table = Table(width=min(out_console.width, 80) if not out_console.is_terminal else None)
    for h in header:
        table.add_column(
            h, justify="left" if h == "metric" else "right", overflow="fold", ratio=None
        )
    for row in rows:
        differ = len({v for v in row[1:] if v != "-"}) > 1
        table.add_row(*row, style="yellow" if differ else None)
    out_console.print(table)
    if csv_file is not None:
        try:
            with csv_file.open("w", newline="") as fh:
                csv.writer(fh).writerows([header, *rows])
        except OSError as exc:
            _fail(f"--csv {csv_file}: cannot write ({exc.strerror})")


@app.command()
def sweep(
    scenario: Annotated[str, typer.Argument(help="built-in scenario name or a YAML file")],
    param: Annotated[
        list[str] | None,
        typer.Option("--param", help="path.to.field=v1,v2,... (YAML values); repeat for a grid"),
    ] = None,
    seeds: Annotated[int, typer.Option(help="Monte-Carlo seeds per grid point")] = 1,
    first_seed: Annotated[int, typer.Option(help="the first seed")] = 0,
    backend: Annotated[str, typer.Option(help="local (process pool), dask or ray")] = "local",
    address: Annotated[
        str | None, typer.Option(help="Dask scheduler or Ray cluster address (default: local)")
    ] = None,
    workers: Annotated[int | None, typer.Option(help="local processes (default: cores)")] = None,
    duration: Annotated[
        float | None, typer.Option(help="simulated time of each mission [s]")
    ] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="an override for every mission")
    ] = None,
    out: Annotated[
        FsPath | None, typer.Option(help="output folder [default: runs/sweep-<ts>]")
    ] = None,
    fmt: Annotated[str, typer.Option("--format", help="csv or parquet")] = "csv",
) -> None:
    """Run a grid (and seeds) of missions in parallel; write one table and summary plots."""
    from encircle import signals
    from encircle import sweep as sw

    signals.immediate()  # these mostly wait on workers: stop at the signal

    if seeds < 1:
        _fail("--seeds: must be >= 1")
    if fmt not in ("csv", "parquet"):
        _fail(f"--format: expected csv or parquet, got {fmt!r}")
    try:
        jobs = sw.make_jobs(scenario, param or [], seeds, set_ or [], duration, first_seed)
        _validate_jobs(scenario, jobs, duration)
    except (sw.SweepError, ScenarioError) as exc:
        _fail(str(exc))
    if out is None:
        out = FsPath("runs") / f"sweep-{_dt.datetime.now().strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)
    try:
        rows = _sweep_with_progress(sw, jobs, backend, address, workers)
    except sw.SweepError as exc:
        _fail(str(exc))
    try:
        table_path = sw.write_table(rows, out, fmt)
    except sw.SweepError as exc:
        _fail(str(exc))
    plots = sw.plot_summary(rows, out)
    failed = sum(r["status"] != "ok" for r in rows)
    out_console.print(
        f"{len(rows)} missions ({failed} failed) -> {table_path}"
        + (f", {len(plots)} plot(s)" if plots else "")
    )


@app.command()
def evaluate(
    scenario: Annotated[
        str, typer.Argument(help="built-in scenario name or a YAML file (an encircling one)")
    ] = "paper-encircle",
    shapes: Annotated[int, typer.Option(help="generated outlines from the corpus")] = 40,
    corpus_seed: Annotated[int, typer.Option(help="seed of the generated corpus")] = 0,
    family: Annotated[
        list[str] | None, typer.Option(help="only these corpus families (repeatable)")
    ] = None,
    outline: Annotated[
        list[FsPath] | None, typer.Option(help="add an outline file (repeatable)")
    ] = None,
    repository: Annotated[
        bool, typer.Option(help="add the outlines shipped with encircle (data/outlines)")
    ] = True,
    seeds: Annotated[int, typer.Option(help="seeds per outline")] = 3,
    first_seed: Annotated[int, typer.Option(help="the first seed")] = 0,
    camera: Annotated[str, typer.Option(help="image or geometry (faster)")] = "geometry",
    calm: Annotated[bool, typer.Option(help="no wind, no current, no deformation")] = False,
    max_wind: Annotated[float, typer.Option(help="largest wind drawn [m/s]")] = 6.0,
    max_current: Annotated[float, typer.Option(help="largest current drawn [m/s]")] = 0.1,
    wind_drift_factor: Annotated[
        tuple[float, float],
        typer.Option(help="range the slick's wind drift factor is drawn from (low high)"),
    ] = (0.025, 0.045),
    wind_drift_deflection: Annotated[
        tuple[float, float],
        typer.Option(help="range of its clockwise deflection from downwind [deg] (low high)"),
    ] = (0.0, 20.0),
    laps: Annotated[float, typer.Option(help="laps a mission must complete")] = 1.0,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="an override for every mission")
    ] = None,
    backend: Annotated[str, typer.Option(help="local (process pool), dask or ray")] = "local",
    address: Annotated[str | None, typer.Option(help="Dask or Ray address")] = None,
    workers: Annotated[int | None, typer.Option(help="local processes (default: cores)")] = None,
    worst_figures: Annotated[int, typer.Option(help="re-run the worst N with figures")] = 3,
    out: Annotated[
        FsPath | None, typer.Option(help="output folder [default: runs/evaluate-<ts>]")
    ] = None,
) -> None:
    """Run a scenario over a corpus of spill outlines times seeds; one table and a summary."""
    from encircle import evaluate as ev
    from encircle import signals

    signals.immediate()  # these mostly wait on workers: stop at the signal

    if camera not in ("image", "geometry"):
        _fail(f"--camera: expected image or geometry, got {camera!r}")
    if seeds < 1 or shapes < 0:
        _fail("--seeds must be >= 1 and --shapes >= 0")
    try:
        conditions = ev.Conditions(
            max_wind_mps=0.0 if calm else max_wind,
            max_current_mps=0.0 if calm else max_current,
            deforming=not calm,
            wind_drift_factor=wind_drift_factor,
            wind_drift_deflection_deg=wind_drift_deflection,
        )
    except EncircleError as exc:
        _fail(f"evaluate: {exc}")
    try:
        base = load_scenario(scenario, set_ or [])
        camera_set = ev.camera_mode_override(base, camera)
        outlines = ev.corpus_outlines(shapes, corpus_seed, family) if shapes else []
        if repository:
            outlines += ev.repository_outlines()
        outlines += ev.file_outlines(outline or [])
    except StopIteration:
        _fail(f"{scenario}: an evaluation needs an encircling scenario with a quadrotor")
    except EncircleError as exc:
        _fail(str(exc))
    evaluation = ev.Evaluation(
        scenario,
        outlines,
        range(first_seed, first_seed + seeds),
        conditions,
        (*(set_ or []), camera_set),
        laps=laps,
        speed_mps=base.mission.speed_mps,
    )
    if out is None:
        out = FsPath("runs") / f"evaluate-{_dt.datetime.now().strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)
    total = len(outlines) * seeds
    with Progress(
        TextColumn("[bold]evaluate"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} missions"),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
    ) as bar:
        task = bar.add_task("evaluate", total=total)
        try:
            rows, summary = ev.run_evaluation(
                evaluation, out, backend, address, workers, lambda: bar.advance(task)
            )
        except EncircleError as exc:
            _fail(str(exc))
    ev.plot_distributions(rows, summary, out / "distributions.png")
    if worst_figures:
        _worst_figures(ev, rows, summary, evaluation, out, worst_figures)
    out_console.print(_evaluation_table(summary))
    log.info("table and summary in %s", out)


def _worst_figures(ev, rows, summary, evaluation, out: FsPath, n: int) -> None:
    """Re-run the worst missions (deterministic) with every output, for their figures."""
    from encircle.runner import run_scenario

    key = ev.VESSEL_P95.format(vessel=summary["vehicles"]["vessel"])
    jobs = {j.index: j for j in ev.make_jobs(evaluation, out)}
    for r in ev.worst(rows, key, n):
        job = jobs[r["job"]]
        folder = out / "worst" / f"{job.index:03d}-{dict(job.params)['outline']}-seed{job.seed}"
        try:
            sc = load_scenario(
                job.scenario,
                [*job.overrides, "outputs.animation=false"],
                seed=job.seed,
                duration_s=job.duration_s,
            )
            run_scenario(sc, folder)
        except EncircleError as exc:
            log.warning("worst case %s: %s", folder.name, exc)


def _compare_evaluations(a: FsPath, b: FsPath) -> None:
    from encircle.errors import SweepError
    from encircle.evaluate import PAIRED, compare_evaluations, read_evaluation

    try:
        cmp = compare_evaluations(read_evaluation(a), read_evaluation(b))
    except (SweepError, OSError) as exc:
        _fail(str(exc))
    if cmp["missions"] < 5:
        _fail(f"{a} and {b}: {cmp['missions']} missions in common, at least 5 needed")
    table = Table(title=f"{b.name} against {a.name}: {cmp['missions']} missions in common")
    for col in ("measure", "median A / B", "median change", "p90 A / B", "p90 change"):
        table.add_column(col, justify="left" if col == "measure" else "right")
    for key, label, _ in PAIRED:
        e = cmp[key]
        if "median_change" not in e:
            continue
        table.add_row(
            Text(label),
            f"{_fmt(e['median_a'])} / {_fmt(e['median_b'])}",
            _fmt(e["median_change"]) + _ci(e["median_change_ci95"]),
            f"{_fmt(e['p90_a'])} / {_fmt(e['p90_b'])}",
            _fmt(e["p90_change"]) + _ci(e["p90_change_ci95"]),
        )
    table.caption = (
        "median change: the median over missions of B - A; p90 change: p90(B) - p90(A); "
        f"[95 % paired bootstrap intervals]; only in A {cmp['only_a']}, only in B {cmp['only_b']}"
    )
    out_console.print(table)


def _ci(interval: list[float] | None) -> str:
    return "" if not interval else f" [{_fmt(interval[0])}, {_fmt(interval[1])}]"


def _evaluation_table(summary: dict) -> Table:
    table = Table(title=f"evaluation: {summary['missions']} missions")
    for col in ("measure", "median", "p90", "max"):
        table.add_column(col, justify="left" if col == "measure" else "right")
    rate = summary["success_rate"]
    table.add_row("success rate (a lap within the limit)", f"{100 * (rate or 0):.1f} %", "", "")
    for key, label in (
        ("drone_boundary_distance_p95_m", "drone boundary distance p95 [m]"),
        ("vessel_offset_error_p95_m", "vessel offset error p95 [m]"),
        ("time_to_first_sight_s", "time to first sight [s]"),
        ("lost_boundary_s", "time without the boundary [s]"),
        ("boundary_out_of_view_s", "time with the boundary out of view [s]"),
        ("refused_plans", "refused plans"),
        ("real_time_factor", "real-time factor"),
    ):
        s = summary[key]
        table.add_row(
            Text(label),
            _fmt(s["median"]) + _ci(s.get("median_ci95")),
            _fmt(s["p90"]) + _ci(s.get("p90_ci95")),
            _fmt(s["max"]),
        )
    table.caption = (
        f"{summary['failed_to_run']} failed to run; "
        f"{summary['operating_area_excursions']} operating-area excursions "
        f"({summary.get('started_outside_operating_area', 0)} missions launched a vehicle "
        "outside the area); [95 % bootstrap "
        "intervals over missions]"
    )
    return table


def _validate_jobs(scenario: str, jobs: list, duration: float | None) -> None:
    """A typo in --param or --set makes every job invalid: that is input, refused up front. A
    value that only some grid points make invalid (a NaN, a bound) is a failed row instead."""
    first: ScenarioError | None = None
    for job in {tuple(j.overrides): j for j in jobs}.values():
        try:
            load_scenario(scenario, list(job.overrides), duration_s=duration)
            return
        except ScenarioError as exc:
            first = first or exc
    if first is not None:
        raise first


def _sweep_with_progress(sw, jobs, backend, address, workers) -> list[dict]:
    with Progress(
        TextColumn("[bold]sweep"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
    ) as bar:
        task = bar.add_task("sweep", total=len(jobs))
        return sw.run_sweep(jobs, backend, address, workers, lambda: bar.advance(task))


@app.command()
def bench(
    what: Annotated[
        str,
        typer.Argument(
            help="planner, sim (paper-encircle in both camera modes, by component, post-run), "
            "team (1-64 vessels, both modes), coverage (perimeter formation, 1-16 vessels), "
            "scaling (convoy without camera), evaluate "
            "(missions per minute), laps, or all (sim, evaluate and laps take minutes)"
        ),
    ] = "all",
    json_file: Annotated[
        FsPath | None, typer.Option("--json", help="also write the figures to this JSON file")
    ] = None,
) -> None:
    """Measure speed side by side in one run (ratios and medians; never asserted in tests)."""
    import json

    from encircle import bench as benchmarks
    from encircle import signals

    signals.immediate()  # these mostly wait on workers: stop at the signal

    if what not in benchmarks.BENCHMARKS:
        _fail(f"bench: unknown benchmark {what!r} (known: {', '.join(benchmarks.BENCHMARKS)})")
    results = benchmarks.run(what)
    out_console.print(_bench_table(what, results))
    if json_file is not None:
        json_file.write_text(json.dumps(results, indent=2) + "\n")


def _bench_table(what: str, results: dict) -> Table:
    table = Table(title=f"encircle bench {what}")
    table.add_column("measure")
    table.add_column("value", justify="right")
    if "planner" in results:
        _bench_planner_rows(table, results["planner"])
    from encircle.bench_mission import table_rows

    for measure, value in table_rows(results):
        table.add_row(measure, value)
    if "scaling" in results:
        for row in results["scaling"]["sizes"]:
            table.add_row(
                f"{row['asvs']} ASVs + 1 quadrotor: wall per simulated s [ms]",
                f"{row['wall_per_sim_s_ms']:.1f} ({row['per_vehicle_ms']:.1f}/vehicle)",
            )
        table.add_row(
            "cost growth against linear (1 = linear)",
            f"{results['scaling']['cost_growth_vs_linear']:.2f}",
        )
    if "laps" in results:
        for row in results["laps"]["per_lap"]:
            table.add_row(
                f"lap {row['lap']}: control points held (max) / planner median [ms]",
                f"{row['control_points_max']} / {row['latency_ms_median']:.2f}",
            )
    m = results["machine"]
    table.caption = f"{m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy {m['numpy']}"
    return table


def _bench_planner_rows(table: Table, planner: dict) -> None:
    fit, step, order = planner["fit"], planner["step"], planner["ordering"]
    table.add_row(
        f"fit N_C={fit['n_control']}, K={fit['n_points']}: closed form / SLSQP [ms]",
        f"{fit['closed_form_ms']:.3f} / {fit['slsqp_ms']:.1f}",
    )
    table.add_row("fit: speed-up (SLSQP / closed form)", f"{fit['speedup']:.0f}x")
    table.add_row(
        "fit: max control-point difference [m]", f"{fit['max_control_point_difference_m']:.1e}"
    )
    table.add_row(
        f"ordering K={order['points']}: sparse / dense O(K^2) [ms]",
        f"{order['sparse_ms']:.2f} / {order['dense_ms']:.1f} ({order['speedup']:.0f}x)",
    )
    ms = step["planner_step_ms"]
    table.add_row(
        "planner step, pixels to path: median / p95 [ms]",
        f"{ms['median']:.2f} / {ms['p95']:.2f}",
    )
    table.add_row(
        "detection (threshold + Canny): median [ms]", f"{step['detection_ms']['median']:.2f}"
    )


def _register_distributed() -> None:
    from encircle import cli_distributed as commands

    for command in (commands.world, commands.agent, commands.launch):
        app.command()(command)


_register_distributed()


def main() -> int:
    """The command line; returns its exit code. A signal outside a run (while parsing, or in a
    command that has no clean-up of its own) ends it with 128 + the signal."""
    from encircle import signals

    try:
        app()
    except SystemExit as exc:
        first = signals.first_received()
        if first is not None:
            return 128 + first
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
