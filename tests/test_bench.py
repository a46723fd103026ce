"""The benchmark code computes what it reports (figures are never asserted: machines are noisy)."""

import pytest
from typer.testing import CliRunner

from encircle import bench
from encircle.cli import app


def test_fit_benchmark_compares_equal_solutions():
    res = bench.bench_fit(n_control=20, n_points=200, slsqp_repeat=1)
    assert res["max_control_point_difference_m"] < 1e-4
    assert abs(res["cost_closed_form"] - res["cost_slsqp"]) <= 1e-6 * res["cost_slsqp"]
    assert res["speedup"] > 0


def test_planner_step_benchmark_updates_on_rendered_frames():
    res = bench.bench_planner_step(frames=4)
    assert res["updated"] == 4
    assert res["boundary_pixels_median"] > 100


def test_bench_rejects_unknown_names():
    assert CliRunner().invoke(app, ["bench", "nonsense"]).exit_code == 2


def test_ordering_benchmark_and_convoy_scenario_run():
    res = bench.bench_ordering(repeat=2)
    assert res["points"] == 1500 and res["sparse_ms"] > 0 and res["dense_ms"] > 0
    sc = bench.convoy_scenario(3, 2.0)
    assert len(sc.vehicles) == 4 and len(sc.coordination.edges) == 3
    scaling = bench.bench_scaling(sizes=(1, 2), duration_s=1.0)
    assert [r["asvs"] for r in scaling["sizes"]] == [1, 2]


def test_mission_benchmarks_report_what_they_measured():
    from encircle import bench_mission as bm

    modes = bm.bench_mission_modes(duration_s=15.0)
    for mode in bm.MODES:
        m = modes[mode]
        parts = m["components_ms_per_sim_s"]
        assert set(parts) == set(bm.COMPONENTS)
        # the components are the simulation loop's wall time, per simulated second
        assert sum(parts.values()) == pytest.approx(1e3 * m["sim_wall_s"] / m["sim_time_s"])
        assert m["real_time_factor"] == pytest.approx(m["sim_time_s"] / m["sim_wall_s"])
        assert m["real_time_factor_without_log"] > m["real_time_factor"]
        assert {"close_logs", "tables", "figures", "animation"} <= set(m["post_run_s"])
    assert modes["geometry"]["components_ms_per_sim_s"]["camera"] > 0
    team = bm.bench_team(sizes=(1, 3), duration_s=3.0)
    for mode in bm.MODES:
        rows = team[mode]["sizes"]
        assert [r["vehicles"] for r in rows] == [2, 4]
        ratio = (rows[1]["wall_per_sim_s_ms"] / rows[0]["wall_per_sim_s_ms"]) / 2.0
        assert team[mode]["cost_growth_vs_linear"] == pytest.approx(ratio)
    sc = bm.team_scenario(5, "geometry", 1.0)
    assert len(sc.vehicles) == 6 and len(sc.coordination.edges) == 5
    ev = bm.bench_evaluation(shapes=1, workers=1, extra=("mission.laps=0.05",))
    assert ev["missions"] == 1 and ev["success_rate"] is not None
    assert ev["corpus_40x3_projected_min"] == pytest.approx(120 / ev["missions_per_minute"])
    assert any("evaluate" in measure for measure, _ in bm.table_rows({"evaluate": ev}))
