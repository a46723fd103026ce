"""The benchmark code computes what it reports (figures are never asserted: machines are noisy)."""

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
