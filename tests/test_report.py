"""The HTML report is one file with its images embedded; compare tabulates runs side by side."""

import re

from typer.testing import CliRunner

from encircle.cli import app

runner = CliRunner()


def test_report_and_compare(tmp_path):
    for seed in (1, 2):
        res = runner.invoke(
            app,
            [
                "run",
                "paper-lawnmower-2asv",
                "--duration",
                "15",
                "--seed",
                str(seed),
                "--out",
                str(tmp_path / f"r{seed}"),
                "-q",
                "--set",
                "simulation.navigation=ideal",  # so the team converges (a headline row)
            ],
        )
        assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["report", str(tmp_path / "r1")])
    assert res.exit_code == 0, res.output
    page = (tmp_path / "r1" / "report.html").read_text()
    sources = re.findall(r'src="([^"]+)"', page)
    assert len(sources) >= 3 and all(s.startswith("data:image/") for s in sources)
    assert "coordination.convergence_time_s" in page and "paper-lawnmower-2asv" in page
    assert "<pre>" in page and "k_eps" in page  # the scenario is in the page
    csv_path = tmp_path / "cmp.csv"
    res = runner.invoke(
        app, ["compare", str(tmp_path / "r1"), str(tmp_path / "r2"), "--csv", str(csv_path)]
    )
    assert res.exit_code == 0, res.output
    lines = csv_path.read_text().splitlines()
    assert lines[0] == "metric,r1,r2"
    seed_row = next(line for line in lines if line.startswith("seed,"))
    assert seed_row == "seed,1,2"
    # the headline first (labels with units), then the rest
    assert lines[1].startswith("simulated time [s],15")
    assert lines[2].startswith("team converged at [s],")
    assert any(line.startswith("medusa1: cross-track p95 [m],") for line in lines[:8])
    # the report: headline, captions that say what a figure shows, collapsible sections
    assert "<td>team converged at [s]</td>" in page
    assert "<figcaption>Cooperative path following:" in page
    assert "<details><summary>vehicle medusa1" in page
    # --metric GLOB, in 80 columns, names folded (never cut)
    res = runner.invoke(
        app,
        ["compare", str(tmp_path / "r1"), str(tmp_path / "r2"), "--metric", "vehicles.*.p95"],
        terminal_width=80,
    )
    assert res.exit_code == 0, res.output
    assert max(len(line) for line in res.output.splitlines()) <= 80
    text = res.output.replace("│", " ").replace("\n", " ")
    assert "…" not in res.output and "seed" not in text
    assert len(re.findall(r"\bp95\b", text)) >= 8  # 4 per vessel, folded but whole
    res = runner.invoke(
        app, ["compare", str(tmp_path / "r1"), str(tmp_path / "r2"), "--metric", "nope*"]
    )
    assert res.exit_code == 2 and "no metric matches" in res.output


def test_report_of_a_folder_without_metrics_exits_2(tmp_path):
    res = runner.invoke(app, ["report", str(tmp_path)])
    assert res.exit_code == 2
    res = runner.invoke(app, ["compare", str(tmp_path), str(tmp_path)])
    assert res.exit_code == 2


def test_every_command_has_help():
    for args in (
        ["--help"],
        ["run", "--help"],
        ["scenarios", "--help"],
        ["scenarios", "show", "--help"],
        ["validate", "--help"],
        ["report", "--help"],
        ["compare", "--help"],
        ["bench", "--help"],
    ):
        res = runner.invoke(app, args)
        assert res.exit_code == 0 and "Usage" in res.output, args
    top = runner.invoke(app, ["--help"]).output
    for command in ("run", "scenarios", "validate", "report", "compare", "bench"):
        assert command in top
