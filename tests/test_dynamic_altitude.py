"""The drone's dynamic altitude (issue 16): the altitude reference's ramp against finite
differences and its climb-rate bound by hand, the governor's decisions on synthetic frames, and
the quadrotor law of eqs. 23-38 following a commanded climb."""

from __future__ import annotations

import math

import numpy as np
import pytest

from encircle.config.loading import load_scenario
from encircle.errors import ScenarioError
from encircle.perception.camera import Camera
from encircle.planning.altitude import AltitudeConfig, AltitudeGovernor, AltitudeProfile, ramp
from encircle.sim.engine import Simulation


def test_the_profile_starts_with_the_given_slope_and_curvature_and_ends_level():
    p = AltitudeProfile(2.0, 5.0, 30.0, 40.0, d0=1.5, dd0=-0.7)
    assert p.at(2.0) == pytest.approx((30.0, 1.5, -0.7), abs=1e-12)
    assert p.at(5.0) == pytest.approx((40.0, 0.0, 0.0), abs=1e-9)
    assert p.at(1.0) == (30.0, 0.0, 0.0) and p.at(9.0) == (40.0, 0.0, 0.0)
    g, e = np.linspace(2.1, 4.9, 15), 1e-5
    _, d, dd = p.evaluate(g, 2)
    fd1 = (p.evaluate(g + e, 0)[0] - p.evaluate(g - e, 0)[0]) / (2 * e)
    fd2 = (p.evaluate(g + e, 1)[1] - p.evaluate(g - e, 1)[1]) / (2 * e)
    np.testing.assert_allclose(d, fd1, atol=1e-7)
    np.testing.assert_allclose(dd, fd2, atol=1e-6)


def test_a_rebased_profile_is_the_same_altitude_at_the_mapped_gamma():
    p = AltitudeProfile(2.0, 5.0, 30.0, 40.0, d0=0.5)
    q = p.shifted(2.0, 10.0, 2.0)  # gamma' = 10 + (gamma - 2) * 2
    for g in (1.0, 2.0, 3.3, 4.0, 5.0, 6.0):
        h, d, _ = p.at(g)
        h2, d2, _ = q.at(10.0 + (g - 2.0) * 2.0)
        assert h2 == pytest.approx(h, abs=1e-12)
        assert d2 == pytest.approx(d / 2.0, abs=1e-12)  # per unit of the new gamma


@pytest.mark.parametrize("rise, speed, rate, norm", [(10.0, 0.5, 1.0, 4.0), (-15.0, 2.0, 0.5, 1.0)])
def test_a_ramps_steepest_climb_is_the_climb_rate(rise, speed, rate, norm):
    """From level flight: the quintic's peak slope is 15/8 of its mean, so the ramp is 15/8
    |rise| speed / rate metres long, and the vertical speed peaks at exactly the rate."""
    p = ramp(None, 3.0, 30.0, 30.0 + rise, speed, norm, rate)
    assert (p.g1 - p.g0) * norm == pytest.approx(15 / 8 * abs(rise) * speed / rate)
    g = np.linspace(p.g0, p.g1, 2001)
    vertical = np.abs(p.evaluate(g, 1)[1]) * speed / norm  # dh/dgamma * dgamma/dt
    assert vertical.max() == pytest.approx(rate, rel=1e-5)


def _governor(**kw) -> AltitudeGovernor:
    return AltitudeGovernor(AltitudeConfig(mode="dynamic", **kw), 30.0, Camera())


def _line(x0: float, x1: float, y: float = 0.0, n: int = 200) -> np.ndarray:
    x = np.linspace(x0, x1, n)
    return np.column_stack((x, np.full(n, y)))


def test_the_aim_is_the_nominal_altitudes_resolution_at_the_bottom_row():
    # the paper's camera: pitch -45 deg, bottom row atan(239.5 / 381.4) = 32.1 deg below axis
    slant = 30.0 / math.sin(math.radians(45.0) + math.atan2(480 - 240.5, 381.4))
    assert _governor().resolution_m_per_px == pytest.approx(slant / 381.4)


def test_the_governor_climbs_when_the_boundary_is_lost_short_or_gone_and_stops_at_max():
    gov = _governor(step_m=5.0, max_m=45.0)
    here = (0.0, 0.0, 30.0)
    assert gov.decide(0.0, _line(7.0, 80.0), here, lost=True) == 35.0
    assert gov.decide(1.0, _line(7.0, 20.0), here, lost=False) == 40.0  # 13 m in view
    assert gov.decide(2.0, np.zeros((0, 2)), here, lost=False) == 45.0
    assert gov.decide(3.0, np.full((5, 2), np.nan), here, lost=False) == 45.0  # at max


def test_the_governor_descends_only_after_the_boundary_is_well_in_view_for_hold_s():
    gov = _governor(step_m=5.0, hold_s=5.0, min_m=20.0)
    gov.target_m = 40.0
    near = _line(9.0, 80.0)  # well in view, from 9 m ahead
    at = (0.0, 0.0, 40.0)
    assert [gov.decide(t, near, at, lost=False) for t in range(5)] == [40.0] * 5
    assert gov.decide(5.0, near, at, lost=False) == 35.0  # 40 m up: coarser than the aim
    assert gov.decide(6.0, near, at, lost=False) == 35.0  # in view for hold_s again first
    # at the nominal altitude the same view is within 15 % of the aim: hold
    gov.target_m = 30.0
    assert {gov.decide(t, near, (0.0, 0.0, 30.0), lost=False) for t in range(20, 40)} == {30.0}
    # a boundary 45 m away at 30 m: coarse, so down to min_m and no further
    far = _line(-30.0, 40.0, y=45.0)
    assert [gov.decide(t, far, (0.0, 0.0, 30.0), lost=False) for t in range(40, 71, 5)][-1] == 20.0


def test_a_dynamic_altitude_outside_its_limits_is_refused_naming_the_field():
    with pytest.raises(ScenarioError, match=r"vehicles\[0\]\.altitude_control.*\[15, 25\]"):
        load_scenario(
            "paper-encircle",
            ["vehicles[0].altitude_control.mode=dynamic", "vehicles[0].altitude_control.max_m=25"],
        )


def test_a_new_target_waits_for_the_ramp_under_way_and_none_overshoots():
    """paper-pf-quad: told to climb to 40 m at 40 s, then to 45 m at 45 s (mid-ramp) and to
    35 m at 70 s: it levels at 40 m, then ramps to the latest target it was given while
    climbing (45 m), and then to 35 m; never above 45 m nor faster than 1 m/s vertically."""
    sc = load_scenario("paper-pf-quad", ["simulation.navigation=ideal"], duration_s=140)
    sim = Simulation(sc)
    drone = sim.agents[0]
    rows = []
    orders = {40.0: 40.0, 45.0: 45.0, 70.0: 35.0}

    class Orders:
        def on_record(self, event):
            for t, h in orders.items():
                if abs(event.t - t) < 1e-6:
                    drone.set_altitude(h, 1.0)
            if event.t > 60.0 and drone.altitude_profile.h1 == 40.0:
                drone.set_altitude(45.0, 1.0)  # the governor repeats its target every frame
            s = drone.model.state
            rows.append((event.t, s.position[2], s.velocity[2]))

    sim.run(recorders=[Orders()])
    t, z, vz = np.array(rows).T
    assert z.max() < 45.1 and np.abs(vz).max() < 1.05
    assert z[np.searchsorted(t, 60.0)] == pytest.approx(40.0, abs=0.1)  # 40 s + 18.75 s
    assert z[-1] == pytest.approx(35.0, abs=0.1)


def test_a_ceiling_from_which_the_camera_sees_nothing_in_range_is_refused():
    from typer.testing import CliRunner

    from encircle.cli import app

    res = CliRunner().invoke(
        app,
        ["run", "encircle-dynamic-altitude", "--set", "vehicles[0].altitude_control.max_m=1000"],
    )
    assert res.exit_code == 2
    assert "vehicles.iris.altitude_control.max_m: from 1000 m" in res.output


@pytest.mark.parametrize("seed", [0, 1])
def test_the_quadrotor_law_follows_a_commanded_climb_within_the_rate(seed):
    """paper-pf-quad: at 60 s the drone is told to climb to 40 m at 1 m/s; the quintic takes
    15/8 * 10 m / 1 m/s = 18.75 s. Measured (seeds 0-2): 40.00 +- 0.012 m at 160 s, vertical
    speed at most 0.997-1.003 m/s, altitude within 0.061-0.068 m of the reference, 99 % of the
    climb at 76.6-77.1 s."""
    sc = load_scenario("paper-pf-quad", ["simulation.navigation=ideal"], seed=seed, duration_s=160)
    sim = Simulation(sc)
    drone = sim.agents[0]
    rows = []

    class Climb:
        def on_record(self, event):
            if abs(event.t - 60.0) < 1e-6:
                drone.set_altitude(40.0, 1.0)
            s = drone.model.state
            ref = float(drone.path.position(drone.law.gamma)[2])
            rows.append((event.t, s.position[2], s.velocity[2], ref))

    sim.run(recorders=[Climb()])
    t, z, vz, ref = np.array(rows).T
    after = t > 60.0
    assert z[-1] == pytest.approx(40.0, abs=0.05)
    assert np.abs(vz[after]).max() < 1.05
    assert np.abs(z[after] - ref[after]).max() < 0.1
    # 99 % of the rise where the smoothstep 10u^3 - 15u^4 + 6u^5 is 0.99: u = 0.8944 (brentq)
    assert t[after][np.argmax(z[after] > 39.9)] == pytest.approx(60.0 + 18.75 * 0.8944, abs=0.5)


# the second seed runs with `make test-slow` (26-53 s each; CI's time, NOTES.md session 14)
@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_a_dynamic_altitude_mission_stays_within_its_limits_and_on_the_edge(seed):
    """encircle-dynamic-altitude (the deep crescent), 400 s: the drone's true altitude moves
    (measured 15.4-45.6 m and 19.1-49.9 m on seeds 0 and 1) within 15-60 m but for its
    navigation's height error, and it keeps to the edge (boundary distance p95 0.62 / 0.64 m)."""
    from encircle.runner import run_scenario

    sc = load_scenario("encircle-dynamic-altitude", seed=seed, duration_s=400.0)
    metrics = run_scenario(sc)[1]
    z = metrics["encircling"]["drone_altitude_m"]
    assert 14.0 < z["min"] < 22.0 and 40.0 < z["max"] < 61.5
    assert metrics["vehicles"]["iris"]["boundary_distance_m"]["p95"] < 0.8
