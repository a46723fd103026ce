"""The CLI contract: run, scenarios, show/run round trip, --set, exit code 2 on bad input."""

import json
import subprocess
import sys

import pytest
import yaml
from typer.testing import CliRunner

from encircle.cli import app
from encircle.config.builtins import BUILTINS
from encircle.config.loading import ScenarioError, load_scenario

runner = CliRunner()

STATS = {"mean", "p95", "max"}


def test_run_writes_metrics_and_figures(tmp_path):
    out = tmp_path / "run"
    res = runner.invoke(app, ["run", "paper-pf-asv", "--duration", "5", "--out", str(out), "-q"])
    assert res.exit_code == 0, res.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["scenario"] == "paper-pf-asv"
    assert m["seed"] == 0
    assert m["sim_time_s"] == pytest.approx(5.0)
    assert m["wall_time_s"] > 0 and m["real_time_factor"] > 0
    v = m["vehicles"]["medusa"]
    assert v["kind"] == "asv"
    for key in ("cross_track_error_m", "along_track_error_m", "speed_error"):
        assert set(v[key]) == STATS
    for name in ("xy.png", "errors.png", "scenario.yaml", "timeseries_medusa.csv"):
        assert (out / name).stat().st_size > 0
    assert not list(out.glob("*.tmp"))


def test_default_output_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["run", "paper-pf-quad", "--duration", "2", "-q"])
    assert res.exit_code == 0, res.output
    folders = list((tmp_path / "runs").glob("paper-pf-quad-*"))
    assert len(folders) == 1 and (folders[0] / "metrics.json").exists()


def test_scenarios_lists_builtins():
    res = runner.invoke(app, ["scenarios"])
    assert res.exit_code == 0
    for name in BUILTINS:
        assert name in res.output


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_show_round_trips_through_run(name, tmp_path):
    res = runner.invoke(app, ["scenarios", "show", name])
    assert res.exit_code == 0
    data = yaml.safe_load(res.output)
    assert data["name"] == name
    assert "gains" in data["vehicles"][0] and "sensors" in data["vehicles"][0]
    # every field comes with its unit and meaning
    assert "duration_s: " in res.output and "  # simulated time [s]" in res.output
    assert "  # ocean current [east, north] [m/s]" in res.output
    path = tmp_path / f"{name}.yaml"
    path.write_text(res.output)
    assert load_scenario(str(path)) == load_scenario(name)
    run = runner.invoke(app, ["run", str(path), "--duration", "2", "--out", str(tmp_path / "o")])
    assert run.exit_code == 0, run.output
    assert runner.invoke(app, ["validate", str(path)]).exit_code == 0


def test_set_overrides_fields_by_index_and_by_name():
    sc = load_scenario(
        "paper-pf-asv",
        [
            "vehicles[0].gains.k_gamma=0.4",
            "vehicles.medusa.model=kinematic",
            "world.current=[0.1, -0.05]",
            "mission.path={type: circle, center: [0, 0], radius_m: 20}",
        ],
        seed=7,
        duration_s=12,
    )
    assert sc.vehicles[0].gains.k_gamma == 0.4
    assert sc.vehicles[0].model.type == "kinematic"
    assert sc.world.current == (0.1, -0.05)
    assert sc.mission.path.type == "circle"
    assert sc.seed == 7 and sc.duration_s == 12


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("vehicles[0].gains.k_gamma=-1", "vehicles[0].gains.k_gamma: must be > 0, got -1"),
        ("vehicles[0].gains.kp.x=-2", "vehicles[0].gains.kp.x: must be >= 0, got -2"),
        ("vehicles[0].model=boat", "vehicles[0].model: 'boat' is not a known vessel model"),
        ("vehicles[3].model=dynamic", "has no item '3'"),
        ("world.currents=[0,0]", "world has no field 'currents'"),
        ("simulation.record_hz=7", "simulation.record_hz: must divide simulation.physics_hz"),
        ("mission.path.type=spiral", "mission.path.type: must be one of"),
        ("duration_s", "expected path.to.field=VALUE"),
    ],
)
def test_bad_overrides_name_the_field(override, expected):
    with pytest.raises(ScenarioError, match=None) as info:
        load_scenario("paper-pf-asv", [override])
    assert expected in str(info.value)
    assert "\n" not in str(info.value)


def test_bad_files_are_refused_with_the_file_named(tmp_path):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(ScenarioError, match="no such built-in scenario or file"):
        load_scenario(str(missing))
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match=r"broken.yaml: not valid YAML at line"):
        load_scenario(str(broken))
    listy = tmp_path / "list.yaml"
    listy.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="expected a mapping"):
        load_scenario(str(listy))
    extra = tmp_path / "extra.yaml"
    data = BUILTINS["paper-pf-asv"]().model_dump(mode="json")
    data["vehicles"][0]["gains"]["kq"] = 1
    extra.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError, match=r"vehicles\[0\].gains.kq: is not a known field"):
        load_scenario(str(extra))


def test_invalid_input_exits_2_with_one_line_and_no_traceback(tmp_path):
    out = tmp_path / "never"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "encircle.cli",
            "run",
            "paper-pf-asv",
            "--out",
            str(out),
            "--set",
            "vehicles[0].gains.k_gamma=-1",
        ],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        check=False,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "vehicles[0].gains.k_gamma: must be > 0, got -1" in lines[0]
    assert "Traceback" not in proc.stderr
    assert not out.exists()
    res = runner.invoke(app, ["scenarios", "show", "no-such"])
    assert res.exit_code == 2


def test_same_seed_same_metrics(tmp_path):
    metrics = []
    for k in range(2):
        out = tmp_path / f"r{k}"
        res = runner.invoke(
            app, ["run", "paper-pf-asv", "--duration", "8", "--out", str(out), "--seed", "3", "-q"]
        )
        assert res.exit_code == 0
        m = json.loads((out / "metrics.json").read_text())
        for volatile in ("run_id", "wall_time_s", "real_time_factor", "timing_s"):
            m.pop(volatile)
        metrics.append(m)
    assert metrics[0] == metrics[1]


def test_no_figures_and_no_gif(tmp_path):
    base = ["run", "paper-encircle", "--duration", "25", "-q"]
    res = runner.invoke(app, [*base, "--out", str(tmp_path / "a"), "--no-figures"])
    assert res.exit_code == 0, res.output
    assert (
        not list((tmp_path / "a").glob("*.png")) and not (tmp_path / "a" / "mission.gif").exists()
    )
    assert (tmp_path / "a" / "metrics.json").exists() and (tmp_path / "a" / "run.mcap").exists()
    res = runner.invoke(app, [*base, "--out", str(tmp_path / "b"), "--no-gif"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "b" / "encircling_xy.png").exists()
    assert not (tmp_path / "b" / "mission.gif").exists()
    assert not (tmp_path / "b" / "mission.mp4").exists()


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["launch", "encircle-team"], "mission.team.spread: the perimeter team does not run"),
        (["agent", "paper-pf-asv", "--vehicle", "nobody"], "--vehicle: no vehicle 'nobody'"),
        (["launch", "paper-pf-asv", "--clock", "sundial"], "--clock: expected lockstep"),
        (["world", "paper-pf-asv", "--speed", "0"], "--speed: expected a positive"),
    ],
)
def test_distributed_commands_refuse_what_they_cannot_run(tmp_path, args, says):
    """Refused before any process starts or any socket opens: exit 2, one line, nothing
    written."""
    res = runner.invoke(app, [*args, "--duration", "5"])
    assert res.exit_code == 2, res.output
    assert says in " ".join(res.output.split())
    assert "Traceback" not in res.output


@pytest.mark.parametrize(
    "args",
    [
        ["launch", "paper-pf-asv", "--out", "o"],
        ["world", "paper-pf-asv", "--out", "o"],
        ["agent", "paper-pf-asv", "--vehicle", "medusa"],
        [
            "run",
            "paper-lawnmower-2asv",
            "-q",
            "--out",
            "o",
            "--set",
            "network.transport=cyclonedds",
        ],
    ],
)
def test_without_the_dds_extra_the_error_names_it(tmp_path, monkeypatch, args):
    """As on a machine without ``pip install 'encircle[dds]'``: exit 2 naming the extra, no
    ModuleNotFoundError traceback."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name in ("cyclonedds", "rosbags") else real(name, *a),
    )
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, [*args, "--duration", "2"])
    assert res.exit_code == 2, res.output
    text = " ".join(res.output.split())
    assert "pip install 'encircle[dds]'" in text
    assert "Traceback" not in res.output
