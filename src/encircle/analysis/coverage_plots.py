"""The dispersant figure (issue 17): the spill's edge coloured by the time since it was last
sprayed, the vessels' tracks, and the share of the perimeter sprayed against time with the
switch to the closed boundary and the physical bound."""

from __future__ import annotations

from pathlib import Path as FsPath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from encircle.analysis.plots import COLOURS, run_label
from encircle.records import SimulationResult


def plot_coverage(result: SimulationResult, path: FsPath) -> FsPath | None:
    rec = result.encircling
    if rec is None or rec.dispersant is None:
        return None
    d = rec.dispersant
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5.2), gridspec_kw={"width_ratios": [1.2, 1]})
    t_end = float(result.sim_time_s)
    pts, last = np.asarray(d["points"]), np.asarray(d["last_sprayed_s"])
    sprayed = np.isfinite(last)
    from encircle.analysis.encircling_plots import draw_obstacles

    draw_obstacles(ax, rec)
    for i, (name, s) in enumerate(result.series.items()):
        if s["z"].max() < 1.0:  # the vessels
            ax.plot(s["x"], s["y"], color=COLOURS[i % len(COLOURS)], lw=0.6, alpha=0.6, label=name)
    sc = ax.scatter(
        pts[sprayed, 0], pts[sprayed, 1], c=t_end - last[sprayed], s=6, cmap="viridis_r"
    )
    if (~sprayed).any():
        ax.scatter(pts[~sprayed, 0], pts[~sprayed, 1], c="tab:red", s=8, label="never sprayed")
    fig.colorbar(sc, ax=ax, label="time since last sprayed [s]", shrink=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"the edge at t = {t_end:.0f} s", fontsize=9)
    hist = np.asarray(d["history"], dtype=float).reshape(-1, 2)
    ax2.plot(hist[:, 0], 100 * hist[:, 1], color="tab:green", label="perimeter sprayed")
    for key, style, text in (
        ("switch_s", ":", "boundary closed"),
        ("bound_s", "--", "bound: switch + P / (N v)"),
        ("first_full_coverage_s", "-", f"{100 * d['full_share']:.0f} % sprayed"),
    ):
        if d.get(key) is not None:
            ax2.axvline(d[key], color="0.3", ls=style, lw=1.0, label=f"{text} ({d[key]:.0f} s)")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("perimeter sprayed [%]")
    ax2.set_ylim(0, 102)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{run_label(result)}: dispersant along the edge", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
