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


def write_report(folder: Path) -> Path:
    """``folder/report.html``: metrics, every figure embedded (base64), the scenario."""
    folder = Path(folder)
    metrics = load_metrics(folder)
    check_one_run(folder)
    scenario = (folder / "scenario.yaml").read_text() if (folder / "scenario.yaml").exists() else ""
    figures = [folder / n for n in FIGURE_ORDER if (folder / n).exists()]
    figures += sorted(p for p in folder.glob("*.png") if p not in figures)
    rows = "\n".join(
        f"<tr><td>{html.escape(k)}</td><td>{_value(v)}</td></tr>"
        for k, v in flatten(metrics).items()
        if not k.startswith("coordination.links")
    )
    images = []
    for fig in figures:
        mime = "image/gif" if fig.suffix == ".gif" else "image/png"
        data = base64.b64encode(fig.read_bytes()).decode("ascii")
        images.append(
            f'<figure><img alt="{fig.stem}" src="data:{mime};base64,{data}">'
            f"<figcaption>{html.escape(fig.name)}</figcaption></figure>"
        )
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>encircle report: {html.escape(metrics.get("scenario", ""))}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }}
table {{ border-collapse: collapse; font-size: 0.9em; }}
td {{ border-bottom: 1px solid #ddd; padding: 2px 10px; }}
figure {{ margin: 1.5em 0; }} img {{ max-width: 100%; }}
pre {{ background: #f6f6f6; padding: 1em; overflow-x: auto; font-size: 0.8em; }}
</style></head><body>
<h1>{html.escape(metrics.get("scenario", "run"))} (seed {_value(metrics.get("seed"))})</h1>
<p>{_value(metrics.get("sim_time_s"))} s simulated in {_value(metrics.get("wall_time_s"))} s.
Folder: {html.escape(str(folder.resolve()))}</p>
<h2>Metrics</h2><table>{rows}</table>
<h2>Figures</h2>{"".join(images)}
<h2>Scenario</h2><pre>{html.escape(scenario)}</pre>
</body></html>
"""
    out = folder / "report.html"
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(page)
    tmp.replace(out)
    return out


def compare(folders: list[Path]) -> tuple[list[str], list[list[str]]]:
    """Header (one column per run) and rows (one per metric present in any run)."""
    flat = [flatten(load_metrics(f)) for f in folders]
    keys: list[str] = []
    for f in flat:
        keys += [k for k in f if k not in keys and not k.startswith("coordination.links")]
    rows = [[k] + [_text(f.get(k, "-")) for f in flat] for k in keys]
    return ["metric"] + [str(Path(f).name) for f in folders], rows
