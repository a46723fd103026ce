"""Fixed-step, multi-rate simulation engine.

Time advances in integer physics ticks (``dt = 1 / physics_hz``); every sensor, controller and
the recorder runs on ticks that are whole multiples of it, so the schedule has no floating-point
drift and a seeded run is identical bit for bit. Per tick: record (if due), then each agent
samples its sensors and runs its controllers (if due), then the physics of every vehicle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from encircle.geometry.formation import SpeedProfile
from encircle.sim.agents import RECORD_FIELDS, ASVAgent, QuadrotorAgent
from encircle.sim.scenario import ASVSpec, Scenario


@dataclass
class SimulationResult:
    """Recorded time series: ``series[vehicle][field]`` is a 1-D array over record times."""

    scenario: Scenario
    series: dict[str, dict[str, np.ndarray]]
    sim_time_s: float
    reference_samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


class Simulation:
    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        sim = scenario.simulation
        self.physics_hz = sim.physics_hz
        self.dt = 1.0 / sim.physics_hz
        self.reference = scenario.mission.path.build()
        self.profile = SpeedProfile(self.reference, scenario.mission.speed_mps)
        self.current = tuple(float(c) for c in scenario.world.current)
        seeds = np.random.SeedSequence(scenario.seed).spawn(len(scenario.vehicles))
        self.agents = []
        for spec, seed in zip(scenario.vehicles, seeds, strict=True):
            cls = ASVAgent if isinstance(spec, ASVSpec) else QuadrotorAgent
            self.agents.append(
                cls(spec, self.reference, self.profile, self.physics_hz,
                    np.random.default_rng(seed), sim.sensor_noise)
            )  # fmt: skip
        self.record_period = max(1, round(sim.physics_hz / sim.record_hz))

    def run(
        self, duration_s: float | None = None, progress: Callable[[float], None] | None = None
    ) -> SimulationResult:
        duration = self.scenario.duration_s if duration_s is None else duration_s
        n_steps = round(duration * self.physics_hz)
        rows: dict[str, list[tuple[float, ...]]] = {a.name: [] for a in self.agents}
        progress_every = max(1, n_steps // 200)
        for k in range(n_steps + 1):
            t = k * self.dt
            if k % self.record_period == 0:
                for agent in self.agents:
                    rows[agent.name].append(agent.record(t, self.current))
            if k == n_steps:
                break
            for agent in self.agents:
                agent.on_tick(k, t)
            for agent in self.agents:
                agent.physics(self.dt, self.current)
            if progress is not None and k % progress_every == 0:
                progress(t)
        series = {
            name: dict(zip(RECORD_FIELDS, np.array(r, dtype=float).T, strict=True))
            for name, r in rows.items()
        }
        g = np.linspace(self.reference.gamma_min, self.reference.gamma_max, 2000)
        return SimulationResult(
            self.scenario, series, n_steps * self.dt, self.reference.position(g)[:, :2]
        )
