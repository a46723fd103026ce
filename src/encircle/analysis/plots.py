"""Figures of a run: XY view with the tracks, and errors against time (PNG, matplotlib Agg)."""

from __future__ import annotations

from pathlib import Path as FsPath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from encircle.records import SimulationResult

COLOURS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]


def run_label(result: SimulationResult) -> str:
    """What a figure's title names: the scenario, its outline file (if any) and the seed."""
    sc = result.scenario
    outline = sc.spill.outline if sc.spill is not None else None
    label = sc.name + (f", outline {FsPath(outline).name}" if outline else "")
    return f"{label}, seed {sc.seed}"


def save_figure(fig: Figure, path: FsPath, dpi: int = 120) -> FsPath:
    """Lay out, write and close a figure; its path."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def plot_xy(result: SimulationResult, path: FsPath) -> FsPath:
    fig, ax = plt.subplots(figsize=(7, 6))
    ref = result.reference_samples
    ax.plot(ref[:, 0], ref[:, 1], color="0.6", lw=1.0, ls="--", label="reference path")
    for i, (name, s) in enumerate(result.series.items()):
        c = COLOURS[i % len(COLOURS)]
        ax.plot(s["pd_x"], s["pd_y"], color=c, lw=0.8, alpha=0.5)
        ax.plot(s["x"], s["y"], color=c, lw=1.6, label=f"{name} track")
        ax.plot(s["x"][0], s["y"][0], "o", color=c, ms=6)
        ax.plot(s["x"][-1], s["y"][-1], "s", color=c, ms=6)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{run_label(result)}: XY view (o start, s end; thin: desired paths)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_errors(result: SimulationResult, path: FsPath) -> FsPath:
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for i, (name, s) in enumerate(result.series.items()):
        c = COLOURS[i % len(COLOURS)]
        axes[0].plot(s["t"], s["cross_track"], color=c, label=name)
        axes[1].plot(s["t"], s["along_track"], color=c, label=name)
        axes[2].plot(s["t"], s["speed_error"], color=c, label=name)
        axes[3].plot(
            s["t"], np.hypot(s["est_x"], np.hypot(s["est_y"], s["est_z"])), color=c, label=name
        )
    labels = [
        "cross-track [m]",
        "along-track [m]",
        "speed error [m/s]",
        "|estimate| (current [m/s], disturbance [m/s²])",
    ]
    for ax, label in zip(axes, labels, strict=True):
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{run_label(result)}: path-following errors")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
