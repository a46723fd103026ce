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
