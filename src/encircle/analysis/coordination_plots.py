"""Figures of a cooperative run, like the paper's 18-19: formation snapshots, separation errors,
broadcast events per vehicle (raster and rate)."""

from __future__ import annotations

from pathlib import Path as FsPath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from encircle.analysis.plots import COLOURS, run_label
from encircle.records import SimulationResult


def plot_coordination(result: SimulationResult, path: FsPath, snapshots: int = 8) -> FsPath:
    rec = result.coordination
    assert rec is not None
    names = list(result.series)
    t = result.series[names[0]]["t"]
    fig = plt.figure(figsize=(12, 8))
    ax_xy = fig.add_subplot(1, 2, 1)
    ref = result.reference_samples
    ax_xy.plot(ref[:, 0], ref[:, 1], color="0.6", lw=1.0, ls="--", label="reference path")
    for i, name in enumerate(names):
        s = result.series[name]
        ax_xy.plot(s["x"], s["y"], color=COLOURS[i % len(COLOURS)], lw=1.2, label=name)
    for idx in np.linspace(0, len(t) - 1, snapshots).astype(int):
        xs = [result.series[n]["x"][idx] for n in names]
        ys = [result.series[n]["y"][idx] for n in names]
        for a, b in rec.edges:
            ia, ib = names.index(a), names.index(b)
            ax_xy.plot([xs[ia], xs[ib]], [ys[ia], ys[ib]], color="k", lw=0.8, alpha=0.6)
        ax_xy.scatter(
            xs, ys, c=[COLOURS[i % len(COLOURS)] for i in range(len(names))], s=14, zorder=3
        )
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("east [m]")
    ax_xy.set_ylabel("north [m]")
    ax_xy.grid(alpha=0.3)
    ax_xy.legend(fontsize=8)
    ax_xy.set_title("tracks and formation snapshots (links in black)")

    ax_pf = fig.add_subplot(4, 2, 2)
    for i, name in enumerate(names):
        ax_pf.plot(t, result.series[name]["pf_error"], color=COLOURS[i % len(COLOURS)], label=name)
    ax_pf.set_ylabel("PF error [m]", fontsize=8)
    ax_pf.set_yscale("log")
    ax_pf.grid(alpha=0.3)
    ax_sep = fig.add_subplot(4, 2, 4, sharex=ax_pf)
    for label, sep in rec.separation_m.items():
        ax_sep.plot(t, sep, label=label)
    ax_sep.set_ylabel("separation error [m]", fontsize=8)
    ax_sep.grid(alpha=0.3)
    ax_sep.legend(fontsize=7)
    ax_raster = fig.add_subplot(4, 2, 6, sharex=ax_pf)
    for i, name in enumerate(names):
        times = rec.broadcast_times[name]
        ax_raster.vlines(times, i + 0.6, i + 1.4, color=COLOURS[i % len(COLOURS)], lw=0.6)
    ax_raster.set_yticks(range(1, len(names) + 1), names, fontsize=7)
    ax_raster.set_ylabel("broadcasts", fontsize=8)
    ax_rate = fig.add_subplot(4, 2, 8, sharex=ax_pf)
    window = 10.0
    edges = np.arange(0.0, t[-1] + window, window)
    for i, name in enumerate(names):
        counts, _ = np.histogram(rec.broadcast_times[name], bins=edges)
        ax_rate.step(edges[:-1], counts / window, where="post", color=COLOURS[i % len(COLOURS)])
    ax_rate.set_ylabel(f"rate [Hz] ({window:g} s bins)", fontsize=8)
    ax_rate.set_xlabel("time [s]")
    ax_rate.grid(alpha=0.3)
    fig.suptitle(f"{run_label(result)}: cooperative path following")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
