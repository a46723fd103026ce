"""The processes of a distributed run: what ``encircle world``, ``encircle agent`` and
``encircle launch`` do.

``launch`` starts the world and one onboard process per vehicle on this machine, all with the
same scenario arguments (so each builds the same scenario), with the localhost DDS
configuration unless ``CYCLONEDDS_URI`` says otherwise; it watches them, says when one dies
(the world then holds that vehicle still, as under the dropout fault, and the others go on),
and stops every process it started when the world is done, when the world dies, or on Ctrl-C.
"""

from __future__ import annotations

import logging
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from encircle.config.scenario import Scenario

log = logging.getLogger(__name__)


def run_world(
    scenario: Scenario,
    out: Path,
    run_id: str,
    clock: str,
    speed: float,
    agent_timeout_s: float,
    connect_timeout_s: float = 120.0,
) -> dict:
    """The world process: wait for the vehicles, run, write every output; the metrics."""
    from encircle.distributed.world import WorldSimulation
    from encircle.runner import run_scenario
    from encircle.transport.cyclone import CycloneTransport

    transport = CycloneTransport(scenario.network.dds_domain)
    try:
        world = WorldSimulation(scenario, transport, clock, speed, agent_timeout_s)
        world.connect_agents(connect_timeout_s)
        _, metrics = run_scenario(scenario, out, run_id=run_id, simulation=world)
    finally:
        transport.close()
    return metrics


def run_agent(scenario: Scenario, vehicle: str, timeout_s: float = 120.0) -> int:
    """One vehicle's onboard process; the ticks it served."""
    from encircle.distributed.agent import OnboardProcess
    from encircle.transport.cyclone import CycloneTransport

    transport = CycloneTransport(scenario.network.dds_domain)
    try:
        return OnboardProcess(scenario, vehicle, transport).run(timeout_s)
    finally:
        transport.close()


def launch(
    scenario: Scenario,
    scenario_args: list[str],
    world_args: list[str],
    say: Callable[[str], None],
    poll_s: float = 0.1,
) -> int:
    """Start the world and the vehicles' processes, watch them, stop them all; the world's
    exit code (130 on Ctrl-C)."""
    encircle = [sys.executable, "-m", "encircle.cli"]
    procs: dict[str, subprocess.Popen] = {}
    procs["world"] = subprocess.Popen([*encircle, "world", *scenario_args, *world_args])
    for spec in scenario.vehicles:
        procs[spec.name] = subprocess.Popen(
            [*encircle, "agent", *scenario_args, "--vehicle", spec.name],
            stdin=subprocess.DEVNULL,
        )
    say(f"started the world and {len(scenario.vehicles)} onboard processes")
    start = time.monotonic()
    reported: set[str] = set()
    try:
        while procs["world"].poll() is None:
            for name, proc in procs.items():
                code = proc.poll()
                if name != "world" and code is not None and name not in reported:
                    reported.add(name)
                    if code != 0:
                        say(
                            f"{name}'s onboard process ended with code {code} after"
                            f" {time.monotonic() - start:.1f} s: the world holds it still"
                            " and the others go on"
                        )
            time.sleep(poll_s)
        code = procs["world"].returncode
        if code != 0:
            say(f"the world process ended with code {code}: stopping the vehicles")
        return int(code)
    except KeyboardInterrupt:
        say("interrupted: stopping every process")
        return 130
    finally:
        _stop_all(procs)


def _stop_all(procs: dict[str, subprocess.Popen], grace_s: float = 5.0) -> None:
    """SIGINT, then SIGTERM, then SIGKILL, to whatever is still running."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        running = [p for p in procs.values() if p.poll() is None]
        if not running:
            return
        for proc in running:
            proc.send_signal(sig)
        deadline = time.monotonic() + grace_s
        while time.monotonic() < deadline and any(p.poll() is None for p in running):
            time.sleep(0.05)
