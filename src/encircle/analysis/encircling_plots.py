"""Figures of an encircling run, like the paper's 20-22, and an animated GIF of the mission."""

from __future__ import annotations

import bisect
from pathlib import Path as FsPath
from typing import Any

import matplotlib

matplotlib.use("Agg")
import cv2
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from encircle.analysis.plots import COLOURS, run_label, save_figure
from encircle.records import EncirclingRecord, SimulationResult


def _boundaries(ax: Axes, rec: EncirclingRecord, every: int = 1) -> None:
    n = len(rec.boundaries)
    for i, b in enumerate(rec.boundaries):
        if len(b) and (i % every == 0 or i == n - 1):
            shade = 0.75 - 0.6 * i / max(n - 1, 1)
            ax.plot(
                b[:, 0],
                b[:, 1],
                color=str(shade),
                lw=0.8,
                label="true boundary (every 60 s)" if i == 0 else None,
            )


def draw_obstacles(ax: Axes, rec: EncirclingRecord) -> None:
    """The charted obstacles (quays, ships, buoys), filled grey."""
    for i, ring in enumerate(rec.obstacles):
        ax.fill(
            ring[:, 0],
            ring[:, 1],
            color="0.55",
            alpha=0.5,
            lw=0.6,
            label="charted obstacles" if i == 0 else None,
        )


def plot_encircling_xy(result: SimulationResult, path: FsPath) -> FsPath:
    rec = result.encircling
    assert rec is not None
    fig, ax = plt.subplots(figsize=(8, 7))
    draw_obstacles(ax, rec)
    _boundaries(ax, rec)
    ref = result.reference_samples
    ax.plot(ref[:, 0], ref[:, 1], color="0.7", ls=":", lw=1.0, label="search pattern")
    if rec.final_path is not None:
        ax.plot(
            rec.final_path[:, 0],
            rec.final_path[:, 1],
            color="tab:red",
            lw=0.8,
            alpha=0.7,
            label="planned path (kept part)",
        )
    t = next(iter(result.series.values()))["t"]
    for i, (name, s) in enumerate(result.series.items()):
        ax.plot(s["x"], s["y"], color=COLOURS[i % len(COLOURS)], lw=1.4, label=name)
        if rec.detected_at_s is not None:
            k = int(np.searchsorted(t, rec.detected_at_s))
            ax.plot(s["x"][k], s["y"][k], "*", color=COLOURS[i % len(COLOURS)], ms=10)
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(f"{run_label(result)}: XY view (* first detection)")
    return save_figure(fig, path)


def plot_altitude(result: SimulationResult, path: FsPath) -> FsPath | None:
    """The drone's altitude at each frame (issue 16's dynamic altitude) and its camera's tilt
    (a gimbal), with the frames in which the boundary was out of view; None when the altitude
    stayed within a metre and the camera never tilted."""
    rec = result.encircling
    if rec is None or not rec.altitudes:
        return None
    t, z = np.array(rec.altitudes).T
    tilts = np.array(rec.camera_tilts or [(0.0, 0.0)])
    if np.ptp(z) < 1.0 and not np.any(tilts[:, 1]):
        return None
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(t, z, color="tab:blue", lw=1.2, label="drone altitude (true)")
    if rec.camera_tilts:
        tilt_ax = ax.twinx()
        tilt_ax.step(*tilts.T, where="post", color="tab:green", lw=1.0)
        tilt_ax.set_ylabel("camera tilt below the mount [deg]", color="tab:green", fontsize=8)
        ax.plot([], [], color="tab:green", lw=1.0, label="camera tilt (gimbal)")
    if rec.detected_at_s is not None:
        ax.axvline(rec.detected_at_s, color="0.4", ls=":", lw=1.0, label="first sight")
    for a, b in rec.lost_episodes:
        ax.axvspan(a, b, color="tab:red", alpha=0.15, lw=0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("altitude [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(
        f"{run_label(result)}: altitude (shaded: boundary lost; out of view "
        f"{rec.out_of_view_s:.0f} s)",
        fontsize=9,
    )
    return save_figure(fig, path)


def plot_curvature(result: SimulationResult, path: FsPath) -> FsPath:
    """How tightly each vessel's path bends where the vessel is, against its turning limit,
    from first sight (issue 16: above 1 it would have to turn tighter than it can), and the
    drone's refused plans (a kink: a fit bending tighter than planner.max_curvature_per_m)."""
    rec = result.encircling
    assert rec is not None
    fig, ax = plt.subplots(figsize=(8, 3.6))
    worst = 0.0
    for name, series in rec.path_curvature.items():
        t, ratio = np.array(series).T
        worst = max(worst, float(ratio.max()))
        ax.plot(t, ratio, lw=0.9, label=f"{name}: |kappa| x its tightest bend")
    ax.axhline(1.0, color="tab:red", ls="--", lw=1.0, label="turning limit")
    refused = [r for r in rec.replans if r.get("refused")]
    kinks = [r["t"] for r in refused if r["refused"] == "kink"]
    others = [r["t"] for r in refused if r["refused"] != "kink"]
    rug = ax.get_xaxis_transform()
    ax.plot(others, np.full(len(others), 0.02), "|", color="0.5", ms=8, transform=rug)
    ax.plot(kinks, np.full(len(kinks), 0.02), "|", color="tab:red", ms=8, transform=rug)
    ax.plot([], [], "|", color="tab:red", label=f"refused plans: kink ({len(kinks)})")
    ax.plot([], [], "|", color="0.5", label=f"refused plans: other ({len(others)})")
    if worst > 3.0:  # bends far over the limit (the smoothing rule's): on a log scale
        ax.set_yscale("log")
        ax.set_ylim(1e-2, 2.0 * worst)
    else:
        ax.set_ylim(0.0, max(1.3, 1.1 * worst))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("path curvature / limit")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", ncol=2)
    ax.set_title(
        f"{run_label(result)}: vessel path curvature (max {worst:.2f} x the limit), "
        f"refused plans {len(refused)}",
        fontsize=9,
    )
    return save_figure(fig, path)


def plot_boundary_distances(result: SimulationResult, path: FsPath) -> FsPath:
    rec = result.encircling
    assert rec is not None
    t = next(iter(result.series.values()))["t"]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for i, (name, d) in enumerate(rec.signed_distance.items()):
        c = COLOURS[i % len(COLOURS)]
        axes[0].plot(t, d, color=c, label=f"{name} (desired {rec.desired_offset_m[name]:g} m)")
        axes[0].axhline(rec.desired_offset_m[name], color=c, lw=0.6, ls="--")
        axes[1].plot(t, result.series[name]["pf_error"], color=c, label=name)
        axes[2].plot(t, result.series[name]["along_track"], color=c, label=name)
    for ax in axes:
        if rec.detected_at_s is not None:
            ax.axvline(rec.detected_at_s, color="k", lw=0.6)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("signed distance to the\ntrue boundary [m] (> 0 outside)", fontsize=8)
    axes[0].set_ylim(-10, 20)
    axes[0].legend(fontsize=8)
    axes[1].set_ylabel("path-following error [m]", fontsize=8)
    axes[1].set_yscale("log")
    axes[2].set_ylabel("along-track error [m]", fontsize=8)
    axes[2].set_xlabel("time [s] (vertical line: first detection)")
    fig.suptitle(f"{run_label(result)}: errors and boundary distances")
    return save_figure(fig, path)


def plot_point_clouds(result: SimulationResult, path: FsPath) -> FsPath:
    rec = result.encircling
    assert rec is not None
    shots = rec.snapshots or []
    fig, axes = plt.subplots(1, max(len(shots), 1), figsize=(6 * max(len(shots), 1), 5.5))
    axes = np.atleast_1d(axes)
    for ax, shot in zip(axes, shots, strict=False):
        i = int(np.argmin(np.abs(np.asarray(rec.boundary_times) - shot["t"])))
        b = rec.boundaries[i]
        ax.plot(b[:, 0], b[:, 1], color="0.5", lw=0.8, label="true boundary")
        ax.plot(
            shot["points"][:, 0],
            shot["points"][:, 1],
            ".",
            color="tab:green",
            ms=2,
            label="point cloud",
        )
        ax.plot(
            shot["ordered"][:, 0],
            shot["ordered"][:, 1],
            "-",
            color="tab:olive",
            lw=0.6,
            label="ordered chain (Alg. 3)",
        )
        ax.plot(
            shot["path"][:, 0],
            shot["path"][:, 1],
            color="tab:blue",
            lw=1.6,
            label="planned B-spline",
        )
        ax.set_aspect("equal")
        ax.set_title(f"t = {shot['t']:.0f} s")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{run_label(result)}: point cloud and planned spline")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def save_camera_frame(result: SimulationResult, path: FsPath) -> FsPath | None:
    assert result.encircling is not None
    frame = result.encircling.frame
    if frame is None:
        return None
    img = frame["image"].copy()
    for x, y in np.round(frame["pixels"]).astype(int):
        cv2.circle(img, (int(x), int(y)), 1, (0, 255, 255), -1)
    cv2.putText(
        img,
        f"t = {frame['t']:.0f} s, {len(frame['pixels'])} boundary pixels",
        (8, 22),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.6,
        (255, 255, 255),
        1,
        cv2.LINE_AA,
    )
    cv2.imwrite(str(path), img)
    return path


def _footprint(
    scenario: Any, x: float, y: float, z: float, yaw: float, tilt: float = 0.0
) -> np.ndarray | None:
    """The camera's view on the sea from a recorded pose (level attitude: the series holds
    position and yaw only) and the gimbal's tilt, as a polygon of the image border's ground
    points."""
    from encircle.config.scenario import QuadrotorSpec
    from encircle.perception.camera import CameraPose, drone_camera

    drone = next((v for v in scenario.vehicles if isinstance(v, QuadrotorSpec)), None)
    if drone is None:
        return None
    camera = drone_camera(drone.camera, scenario.simulation.navigation)
    pts = camera.ground_footprint(CameraPose((x, y, z), 0.0, 0.0, yaw, tilt))
    return pts if len(pts) >= 3 else None


def _tilt_at(tilts: list[tuple[float, float]] | None, t: float) -> float:
    """The camera's tilt at the last frame by ``t`` (0 without a gimbal or before)."""
    if not tilts:
        return 0.0
    k = bisect.bisect_right([a for a, _ in tilts], t) - 1
    return tilts[k][1] if k >= 0 else 0.0


def save_animation(
    result: SimulationResult, path: FsPath, frames: int = 60, video: FsPath | None = None
) -> list[FsPath]:
    """The mission as a GIF (and an MP4 when ffmpeg is available from imageio-ffmpeg): true
    boundary, planned path, tracks and the camera's footprint; frames drawn once, tight."""
    rec = result.encircling
    assert rec is not None
    names = list(result.series)
    t = result.series[names[0]]["t"]
    idx = np.linspace(0, len(t) - 1, frames).astype(int)
    allx = np.concatenate(
        [result.series[n]["x"] for n in names] + [b[:, 0] for b in rec.boundaries]
    )
    ally = np.concatenate(
        [result.series[n]["y"] for n in names] + [b[:, 1] for b in rec.boundaries]
    )
    lo, hi = np.array([allx.min(), ally.min()]) - 10, np.array([allx.max(), ally.max()]) + 10
    # the figure takes the shape of the view, so the GIF has no empty margins
    aspect = float(np.clip((hi[1] - lo[1]) / (hi[0] - lo[0]), 0.5, 1.6))
    fig, ax = plt.subplots(figsize=(5.6, 5.6 * aspect + 0.4), dpi=100)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    (boundary,) = ax.plot([], [], color="0.4", lw=1.0, label="true boundary")
    (planned,) = ax.plot([], [], color="tab:red", lw=0.9, ls="--", label="planned path")
    (view,) = ax.fill([], [], color="tab:blue", alpha=0.12, lw=0, label="camera view")
    tracks = [
        ax.plot([], [], color=COLOURS[i % len(COLOURS)], lw=1.2, label=n)[0]
        for i, n in enumerate(names)
    ]
    heads = [ax.plot([], [], "o", color=COLOURS[i % len(COLOURS)])[0] for i in range(len(names))]
    # the dispersant model: the edge sprayed so far (green) and not yet (red)
    snapshots = (rec.dispersant or {}).get("snapshots") or []
    edge = ax.scatter(
        np.zeros(0), np.zeros(0), s=3, label="edge sprayed / not" if snapshots else None
    )
    label = run_label(result)
    title = ax.set_title(f"{label}  t = {t[-1]:.0f} s", fontsize=9)  # sized for the layout
    legend = ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout(pad=0.4)
    # blitting: the axes, grid and ticks are drawn once; each frame redraws only what moves
    # (then the legend, so that it stays on top, and the title)
    moving = [boundary, planned, view, edge, *tracks, *heads, legend, title]
    snap_times = np.asarray([s[0] for s in snapshots])
    for artist in moving:
        artist.set_animated(True)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)  # type: ignore[attr-defined]
    times = np.asarray(rec.boundary_times)
    path_times = np.asarray([h[0] for h in rec.path_history])
    drone = next((n for n in names if result.series[n]["z"].max() > 1.0), None)
    images = []
    for j in idx:
        b = rec.boundaries[max(int(np.searchsorted(times, t[j], side="right")) - 1, 0)]
        boundary.set_data(b[:, 0], b[:, 1])
        k = int(np.searchsorted(path_times, t[j], side="right")) - 1
        pts = rec.path_history[k][1] if k >= 0 else np.zeros((0, 2))
        planned.set_data(pts[:, 0], pts[:, 1])
        if drone is not None:
            s = result.series[drone]
            tilt = _tilt_at(rec.camera_tilts, t[j])
            fp = _footprint(result.scenario, s["x"][j], s["y"][j], s["z"][j], s["yaw"][j], tilt)
            view.set_xy(fp if fp is not None else np.zeros((1, 2)))
        for line, head, n in zip(tracks, heads, names, strict=True):
            s = result.series[n]
            line.set_data(s["x"][: j + 1], s["y"][: j + 1])
            head.set_data([s["x"][j]], [s["y"][j]])
        k = int(np.searchsorted(snap_times, t[j], side="right")) - 1
        if k >= 0:
            _, where, done = snapshots[k]
            edge.set_offsets(where)
            colours = np.where(done[:, None], (0.1, 0.6, 0.2, 1.0), (0.85, 0.1, 0.1, 1.0))
            edge.set_color(colours.tolist())
        title.set_text(f"{label}  t = {t[j]:.0f} s")
        fig.canvas.restore_region(background)  # type: ignore[attr-defined]
        for artist in moving:
            ax.draw_artist(artist)
        images.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())  # type: ignore[attr-defined]
    plt.close(fig)
    from PIL import Image

    # one palette for every frame, from the last (it holds every track and colour): a third
    # of the time of a palette per frame, and a smaller file
    palette = Image.fromarray(images[-1]).quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    gif = [Image.fromarray(im).quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    tmp = path.with_name(path.name + ".tmp")
    gif[0].save(tmp, format="GIF", save_all=True, append_images=gif[1:], duration=100, loop=0)
    tmp.replace(path)
    written = [path]
    if video is not None:
        written += _write_video(images, video)
    return written


def _write_video(images: list[np.ndarray], path: FsPath) -> list[FsPath]:
    """H.264 MP4 through imageio-ffmpeg's bundled ffmpeg; nothing (and no error) without it."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return []
    h, w = images[0].shape[:2]
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    writer = imageio_ffmpeg.write_frames(
        str(tmp), (w - w % 2, h - h % 2), fps=10, quality=7, macro_block_size=2
    )
    writer.send(None)
    for im in images:
        writer.send(np.ascontiguousarray(im[: h - h % 2, : w - w % 2]).tobytes())
    writer.close()
    tmp.replace(path)
    return [path]
