"""A self-contained HTML report of a run folder, and a side-by-side comparison of runs."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from encircle.errors import ReportError

FIGURE_ORDER = [
    "encircling_xy.png",
    "xy.png",
    "boundary_distances.png",
    "coordination.png",
    "errors.png",
    "point_clouds.png",
    "camera_frame.png",
    "mission.gif",
]


def flatten(metrics: dict, prefix: str = "") -> dict[str, object]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (lists are kept as text)."""
    out: dict[str, object] = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def load_metrics(folder: Path) -> dict:
    folder = Path(folder)
    if not folder.is_dir():
        raise ReportError(f"{folder}: not a run folder")
    path = folder / "metrics.json"
    if not path.is_file():
        raise ReportError(f"{folder}: no metrics.json (not a finished run folder)")
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ReportError(f"{path}: not valid JSON ({type(exc).__name__})") from None
    if not isinstance(data, dict) or not isinstance(data.get("vehicles", {}), dict):
        raise ReportError(f"{path}: expected the metrics of one run (a JSON object)")
    return data


def run_ids(folder: Path) -> dict[str, str]:
    """The run id each of the folder's outputs names (metrics, scenario, MCAP metadata)."""
    folder = Path(folder)
    ids: dict[str, str] = {}
    metrics = folder / "metrics.json"
    if metrics.is_file():
        try:
            data = json.loads(metrics.read_text())
            if isinstance(data, dict) and data.get("run_id"):
                ids["metrics.json"] = str(data["run_id"])
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            pass
    scenario = folder / "scenario.yaml"
    if scenario.is_file():
        first = scenario.read_text(errors="replace").split("\n", 1)[0]
        if first.startswith("# encircle run "):
            ids["scenario.yaml"] = first.removeprefix("# encircle run ").strip()
    log = folder / "run.mcap"
    if log.is_file():
        try:
            from mcap.reader import make_reader

            with log.open("rb") as fh:
                for record in make_reader(fh).iter_metadata():
                    if record.name == "run" and record.metadata.get("run_id"):
                        ids["run.mcap"] = record.metadata["run_id"]
        except Exception:  # an unreadable log names no run
            pass
    return ids


def check_one_run(folder: Path) -> None:
    """Refuse a folder whose outputs come from different runs."""
    ids = run_ids(folder)
    if len(set(ids.values())) > 1:
        listed = ", ".join(f"{name} is run {rid}" for name, rid in ids.items())
        raise ReportError(f"{folder}: its files belong to different runs ({listed})")


def _text(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "; ".join(_text(x) for x in v) or "-"
    return str(v)


def _value(v: object) -> str:
    return html.escape(_text(v))


#: what each figure shows (the report's captions)
CAPTIONS = {
    "encircling_xy.png": "Tracks seen from above: the true boundary every 60 s, the planned path "
    "and each vehicle's track (* first detection).",
    "xy.png": "Tracks seen from above, with the desired paths (thin): o start, s end.",
    "boundary_distances.png": "Distance of each vehicle to the true boundary, and the vessel's "
    "error against its desired offset, over time.",
    "coordination.png": "Cooperative path following: formation snapshots, path-following and "
    "separation errors, and the event-triggered broadcasts (paper figs. 18-19).",
    "errors.png": "Path-following errors over time: cross-track, along-track and speed.",
    "point_clouds.png": "The drone's point cloud, its ordered chain and the fitted spline at two "
    "instants (Algorithms 2-4).",
    "camera_frame.png": "A camera frame with the boundary pixels the detector found.",
    "mission.gif": "The mission, animated: true boundary, planned path, vehicles and camera "
    "footprint.",
}

#: the few figures that matter, with units: (label, flattened key); a {vehicle} key repeats per
#: vehicle
HEADLINE = [
    ("simulated time [s]", "sim_time_s"),
    ("laps of the spill", "encircling.laps"),
    ("spill first seen at [s]", "encircling.boundary_detected_at_s"),
    ("time without the boundary [s]", "encircling.lost_boundary_s"),
    ("team converged at [s]", "coordination.convergence_time_s"),
    ("{vehicle}: cross-track p95 [m]", "vehicles.{vehicle}.cross_track_error_m.p95"),
    ("{vehicle}: boundary distance p95 [m]", "vehicles.{vehicle}.boundary_distance_m.p95"),
    ("{vehicle}: offset error p95 [m]", "vehicles.{vehicle}.boundary_offset_error_m.p95"),
    ("real-time factor", "real_time_factor"),
]


def headline(metrics: list[dict]) -> list[tuple[str, str]]:
    """(label, key) of the headline rows present in any of ``metrics``."""
    flats = [flatten(m) for m in metrics]
    vehicles: list[str] = []
    for m in metrics:
        vehicles += [v for v in m.get("vehicles", {}) if v not in vehicles]
    rows = []
    for label, key in HEADLINE:
        for vehicle in vehicles if "{vehicle}" in key else [""]:
            k = key.format(vehicle=vehicle)
            if any(f.get(k) is not None for f in flats):
                rows.append((label.format(vehicle=vehicle), k))
    return rows


def _section(key: str) -> str:
    head = key.split(".", 1)[0]
    if head == "vehicles":
        return "vehicle " + key.split(".")[1]
    return head if "." in key else "run"


def write_report(folder: Path) -> Path:
    """``folder/report.html``: a headline table, the figures with captions, every metric grouped
    by section (collapsible), and the scenario."""
    folder = Path(folder)
    metrics = load_metrics(folder)
    check_one_run(folder)
    scenario = (folder / "scenario.yaml").read_text() if (folder / "scenario.yaml").exists() else ""
    figures = [folder / n for n in FIGURE_ORDER if (folder / n).exists()]
    figures += sorted(p for p in folder.glob("*.png") if p not in figures)
    flat = flatten(metrics)
    top = "\n".join(
        f"<tr><td>{html.escape(label)}</td><td>{_value(flat[k])}</td></tr>"
        for label, k in headline([metrics])
    )
    sections: dict[str, list[str]] = {}
    for k, v in flat.items():
        if not k.startswith("coordination.links"):
            sections.setdefault(_section(k), []).append(
                f"<tr><td>{html.escape(k)}</td><td>{_value(v)}</td></tr>"
            )
    groups = "\n".join(
        f"<details><summary>{html.escape(name)} ({len(rows)})</summary><table>"
        + "".join(rows)
        + "</table></details>"
        for name, rows in sections.items()
    )
    images = []
    for fig in figures:
        mime = "image/gif" if fig.suffix == ".gif" else "image/png"
        data = base64.b64encode(fig.read_bytes()).decode("ascii")
        caption = CAPTIONS.get(fig.name, fig.stem.replace("_", " "))
        images.append(
            f'<figure><img alt="{html.escape(caption)}" src="data:{mime};base64,{data}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
    warnings = "".join(f"<li>{html.escape(str(w))}</li>" for w in metrics.get("warnings", []))
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>encircle report: {html.escape(metrics.get("scenario", ""))}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }}
table {{ border-collapse: collapse; font-size: 0.9em; }}
td {{ border-bottom: 1px solid #ddd; padding: 2px 10px; }}
figure {{ margin: 1.5em 0; }} img {{ max-width: 100%; }} summary {{ cursor: pointer; }}
pre {{ background: #f6f6f6; padding: 1em; overflow-x: auto; font-size: 0.8em; }}
</style></head><body>
<h1>{html.escape(metrics.get("scenario", "run"))} (seed {_value(metrics.get("seed"))})</h1>
<p>{_value(metrics.get("sim_time_s"))} s simulated in {_value(metrics.get("wall_time_s"))} s.
Run {html.escape(str(metrics.get("run_id", "-")))}; folder {html.escape(str(folder.resolve()))}</p>
<table>{top}</table>
{f"<h2>Warnings</h2><ul>{warnings}</ul>" if warnings else ""}
<h2>Figures</h2>{"".join(images)}
<h2>Every metric</h2>{groups}
<h2>Scenario</h2><pre>{html.escape(scenario)}</pre>
</body></html>
"""
    out = folder / "report.html"
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(page)
    tmp.replace(out)
    return out


def compare(
    folders: list[Path], patterns: list[str] | None = None
) -> tuple[list[str], list[list[str]]]:
    """Header (one column per run) and rows: the headline first, then every metric present in
    any run (or those matching ``patterns``, shell-style globs on the dotted names)."""
    import fnmatch

    loaded = [load_metrics(f) for f in folders]
    flat = [flatten(m) for m in loaded]
    if patterns:
        keys: list[str] = []
        for f in flat:
            keys += [k for k in f if k not in keys and any(fnmatch.fnmatch(k, p) for p in patterns)]
        if not keys:
            raise ReportError(f"--metric {' '.join(patterns)}: no metric matches")
        labelled = [(k, k) for k in keys]
    else:
        labelled = headline(loaded)
        seen = {k for _, k in labelled}
        for f in flat:
            for k in f:
                if k not in seen and not k.startswith("coordination.links"):
                    labelled.append((k, k))
                    seen.add(k)
    rows = [[label] + [_text(f.get(k, "-")) for f in flat] for label, k in labelled]
    return ["metric"] + [str(Path(f).name) for f in folders], rows
