"""``encircle world``, ``encircle agent`` and ``encircle launch``: the team as processes
(issue 18). ``cli.py`` registers them on the main command line; they take its helpers when
called (``python -m encircle.cli`` runs that module as ``__main__``: importing it here would
load a second copy)."""

from __future__ import annotations

import logging
from pathlib import Path as FsPath
from typing import Annotated

import typer

from encircle.config.loading import load_scenario
from encircle.errors import EncircleError

log = logging.getLogger(__name__)

Seed = Annotated[int | None, typer.Option(help="random seed (overrides the file's)")]
Duration = Annotated[
    float | None, typer.Option("--duration", help="simulated time [s] (overrides the file's)")
]
Sets = Annotated[
    list[str] | None,
    typer.Option("--set", help="override a field: path.to.field=VALUE (VALUE is YAML)"),
]
Faults = Annotated[
    list[str] | None, typer.Option("--faults", help="inject faults: a preset name or a YAML file")
]
Clock = Annotated[
    str,
    typer.Option(
        help="lockstep: the world waits for every vehicle each tick (deterministic); realtime: "
        "it keeps the wall clock (times --speed) and uses the latest command"
    ),
]
Speed = Annotated[float, typer.Option(help="realtime clock: simulated seconds per second")]
Timeout = Annotated[
    float,
    typer.Option("--agent-timeout", help="a vehicle silent this long [s] is lost (held still)"),
]


def _fail(message: str) -> None:
    from encircle.cli import _fail as fail

    fail(message)


def _say(text: str, style: str | None = None) -> None:
    from encircle.cli import err_console

    err_console.print(text, style=style, soft_wrap=True)


def _scenario(scenario: str, seed, duration, set_, faults):
    try:
        sc = load_scenario(
            scenario, list(set_ or []), seed=seed, duration_s=duration, faults=faults
        )
        from encircle.distributed.world import check_distributable
        from encircle.transport import require_dds

        check_distributable(sc)
        require_dds("the team as processes (encircle world | agent | launch)")
    except EncircleError as exc:
        _fail(str(exc))
    return sc


def _check_clock(clock: str, speed: float) -> None:
    if clock not in ("lockstep", "realtime"):
        _fail(f"--clock: expected lockstep or realtime, got {clock!r}")
    if not speed > 0:
        _fail(f"--speed: expected a positive number of simulated seconds per second, got {speed}")


def _passthrough(scenario: str, seed, duration, set_, faults) -> list[str]:
    args = [scenario]
    if seed is not None:
        args += ["--seed", str(seed)]
    if duration is not None:
        args += ["--duration", repr(float(duration))]
    for s in set_ or []:
        args += ["--set", s]
    for f in faults or []:
        args += ["--faults", f]
    return args


def world(
    scenario: Annotated[str, typer.Argument(help="built-in scenario name or a YAML file")],
    out: Annotated[FsPath | None, typer.Option("--out", help="output folder")] = None,
    seed: Seed = None,
    duration: Duration = None,
    set_: Sets = None,
    faults: Faults = None,
    clock: Clock = "lockstep",
    speed: Speed = 1.0,
    agent_timeout: Timeout = 10.0,
    force: Annotated[bool, typer.Option("--force", help="replace a previous run in --out")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no table")] = False,
) -> None:
    """The world process: physics, sensors and records; the vehicles run as `encircle agent`."""
    from encircle import rundir
    from encircle.distributed.launch import run_world

    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    _check_clock(clock, speed)
    sc = _scenario(scenario, seed, duration, set_, faults)
    try:
        folder = rundir.claim(out, sc.name, force)
    except EncircleError as exc:
        _fail(str(exc))
    try:
        metrics = run_world(sc, folder.path, folder.run_id, clock, speed, agent_timeout)
    except TimeoutError as exc:
        _say(f"error: {exc}", "red")
        raise typer.Exit(code=1) from None
    finally:
        folder.release()
    lost = metrics["distributed"]["lost_vehicles"]
    for name, t in lost.items():
        _say(f"{name} was lost at t = {t:.2f} s and held still", "yellow")
    if not quiet:
        from encircle.cli import _summary_table, out_console

        out_console.print(_summary_table(metrics))
        out_console.print(f"outputs in {folder.path}")


def agent(
    scenario: Annotated[str, typer.Argument(help="built-in scenario name or a YAML file")],
    vehicle: Annotated[str, typer.Option("--vehicle", help="the vehicle this process runs")],
    seed: Seed = None,
    duration: Duration = None,
    set_: Sets = None,
    faults: Faults = None,
) -> None:
    """One vehicle's onboard stack (navigation, law, coordination) as a process of its own."""
    from encircle.distributed.launch import run_agent

    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    sc = _scenario(scenario, seed, duration, set_, faults)
    if vehicle not in {v.name for v in sc.vehicles}:
        _fail(f"--vehicle: no vehicle {vehicle!r} in {sc.name}")
    try:
        run_agent(sc, vehicle)
    except TimeoutError as exc:
        _say(f"error: {exc}", "red")
        raise typer.Exit(code=1) from None


def launch(
    scenario: Annotated[str, typer.Argument(help="built-in scenario name or a YAML file")],
    out: Annotated[FsPath | None, typer.Option("--out", help="output folder")] = None,
    seed: Seed = None,
    duration: Duration = None,
    set_: Sets = None,
    faults: Faults = None,
    clock: Clock = "lockstep",
    speed: Speed = 1.0,
    agent_timeout: Timeout = 10.0,
    force: Annotated[bool, typer.Option("--force", help="replace a previous run in --out")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no table")] = False,
) -> None:
    """Start the world and one onboard process per vehicle here, over DDS on localhost; the
    same outputs as `encircle run`."""
    from encircle import rundir
    from encircle.distributed.launch import launch as start

    _check_clock(clock, speed)
    sc = _scenario(scenario, seed, duration, set_, faults)
    try:
        folder = rundir.claim(out, sc.name, force)
    except EncircleError as exc:
        _fail(str(exc))
    folder.release()  # the world process writes there (it takes the folder with --force)
    world_args = [
        "--out",
        str(folder.path),
        "--force",
        "--clock",
        clock,
        "--speed",
        repr(speed),
        "--agent-timeout",
        repr(agent_timeout),
    ]
    if quiet:
        world_args.append("-q")
    args = _passthrough(scenario, seed, duration, set_, faults)
    code = start(sc, args, world_args, lambda text: _say(f"launch: {text}"))
    if code != 0:
        raise typer.Exit(code=code)
