"""Closed loop, one vehicle: convergence from 10 m off and 90 deg off the path (paper sec. 4)."""

import numpy as np
import pytest

from encircle.config.builtins import paper_pf_asv, paper_pf_quad
from encircle.sim.engine import Simulation


def _asv(model: str, noise: bool, duration: float = 210.0):
    sc = paper_pf_asv()
    data = sc.model_dump()
    data["vehicles"][0]["model"] = model
    data["simulation"]["sensor_noise"] = noise
    data["simulation"]["navigation"] = "ideal"  # the paper's laws, the paper's white noise
    data["duration_s"] = duration
    return Simulation(type(sc).model_validate(data)).run()


@pytest.mark.parametrize("model", ["kinematic", "dynamic"])
def test_asv_converges_in_a_current_and_through_the_first_turn(model):
    # 210 s: the first 60 m leg, then the first half circle (120 s to 203 s) in the current
    res = _asv(model, noise=True)
    s = res.series["medusa"]
    late = s["t"] >= 60.0
    assert np.max(np.abs(s["cross_track"][late])) < 0.3
    assert s["cross_track"][0] > 9.0  # it really started 10 m off
    # the current estimate averaged over the last minute is within 5 % of the truth
    last = s["t"] >= s["t"][-1] - 60.0
    est = np.array([np.mean(s["est_x"][last]), np.mean(s["est_y"][last])])
    assert np.linalg.norm(est - (0.2, 0.0)) < 0.05 * 0.2
    # with navigation noise the virtual target's speed error stays small (RMS, in m/s: |p_d'| is
    # 60 m on a leg and 41.6 m on a half circle); noise-free it goes to 0 (next test)
    assert np.sqrt(np.mean((s["e_gamma"][late] * 60.0) ** 2)) < 0.1


@pytest.mark.parametrize("model", ["kinematic", "dynamic"])
def test_asv_noise_free_estimate_and_errors_converge(model):
    res = _asv(model, noise=False, duration=110.0)  # still on the first leg
    s = res.series["medusa"]
    est = np.array([s["est_x"][-1], s["est_y"][-1]])
    assert np.linalg.norm(est - (0.2, 0.0)) < 0.05 * 0.2
    assert abs(s["cross_track"][-1]) < 0.01
    assert abs(s["along_track"][-1]) < 0.01
    assert abs(s["e_gamma"][-1]) < 1e-4


def test_quadrotor_converges_with_a_constant_disturbance():
    # gusts off, so the disturbance is the constant d plus the drag of the drone's own motion
    sc = paper_pf_quad()
    data = sc.model_dump()
    data["duration_s"] = 60.0
    data["world"]["gusts"] = {"intensity": 0.0, "min_std_mps": 0.0}
    data["simulation"]["navigation"] = "ideal"  # the paper's laws, the paper's white noise
    sim = Simulation(type(sc).model_validate(data))
    s = sim.run().series["iris"]
    late = s["t"] >= 20.0
    assert s["pf_error"][0] > 9.0
    assert np.max(np.abs(s["cross_track"][late])) < 0.2
    assert np.max(s["pf_error"][late]) < 0.2
    # the truth by hand: d + drag, -(k1 + k2 |v|) v in still air (IRIS: k1 0.15 /s, k2 0.0245 /m)
    v = np.array(sim.by_name["iris"].model.state.velocity[:2])
    drag = -(0.15 + 0.0245 * np.hypot(*v)) * v
    truth = np.array([1.0 + drag[0], drag[1], 0.0])
    d_hat = np.array([s["est_x"][-1], s["est_y"][-1], s["est_z"][-1]])
    assert np.linalg.norm(d_hat - truth) < 0.05  # within 5 % of |d| = 1 m/s^2
    assert np.sqrt(np.mean((s["e_gamma"][s["t"] >= 40.0] * 60.0) ** 2)) < 0.05


def test_quadrotor_noise_free_speed_error_vanishes():
    sc = paper_pf_quad()
    data = sc.model_dump()
    data["duration_s"] = 60.0
    data["simulation"]["sensor_noise"] = False
    data["world"]["gusts"] = {"intensity": 0.0, "min_std_mps": 0.0}  # calm air: drag only
    s = Simulation(type(sc).model_validate(data)).run().series["iris"]
    assert abs(s["e_gamma"][-1]) < 1e-4
    assert s["pf_error"][-1] < 0.01


def test_same_seed_same_series_other_seed_other_noise():
    sc = paper_pf_asv().model_copy(update={"duration_s": 20.0})
    a = Simulation(sc).run().series["medusa"]
    b = Simulation(sc).run().series["medusa"]
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    c = Simulation(sc.model_copy(update={"seed": 1})).run().series["medusa"]
    assert not np.array_equal(a["x"], c["x"])
