"""The drone's estimate of the spill's drift (planning/drift.py) on synthetic edges with a
known drift: a straight edge (one component observed), a circle (both), a circle seen
through a heading bias (the bias estimated with the drift), and the first frames before any
prior is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from encircle.planning.drift import DriftEstimator

UNKNOWN = (math.nan, math.nan)


def _straight(seed: int) -> np.ndarray:
    """An edge along x moving north at 0.05 m/s, seen 20 m at a time by a drone flying
    along it at 1 m/s, 0.3 m of noise per point; no prior."""
    rng = np.random.default_rng(seed)
    estimator = DriftEstimator()
    for k in range(60):
        t = float(k)
        x = np.linspace(-10.0, 10.0, 60) + t
        pts = np.column_stack((x, np.full(60, 0.05 * t))) + rng.normal(0.0, 0.3, (60, 2))
        estimator.update(t, pts, UNKNOWN)
    return estimator


def _circle(seed: int) -> np.ndarray:
    """A 40 m circle drifting at (0.03, -0.02) m/s, seen +-12 m round a drone circling it."""
    rng = np.random.default_rng(seed)
    estimator = DriftEstimator()
    for k in range(300):
        t = float(k)
        a = t / 40.0 + np.linspace(-0.3, 0.3, 40)
        pts = np.array([0.03, -0.02]) * t + 40.0 * np.column_stack((np.cos(a), np.sin(a)))
        estimator.update(t, pts + rng.normal(0.0, 0.3, (40, 2)), UNKNOWN)
    return estimator


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_normal_component_of_a_straight_edge(seed):
    """Off the old edge's local line (``unbiased``): 0.0496-0.0531 m/s (seeds 0-2). Off the
    nearest old point (``estimate``, the planner's) the residuals shrink: 0.0315-0.0362.
    Along the edge nothing is observed but the normals' noise leaks some in: 0.054-0.062 m/s
    (kept under 0.1)."""
    estimator = _straight(seed)
    assert abs(estimator.unbiased[1] - 0.05) < 0.005
    assert abs(estimator.unbiased[0]) < 0.1
    assert 0.029 < estimator.estimate[1] < 0.039


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_both_components_round_a_circle(seed):
    """Off the local line: 0.0007-0.0016 m/s off (seeds 0-2); off the nearest point
    (0.019-0.020, -0.014 to -0.015): a third short."""
    estimator = _circle(seed)
    assert np.hypot(*(estimator.unbiased - (0.03, -0.02))) < 0.0025
    assert np.hypot(*(estimator.estimate - np.array([0.03, -0.02]) * (2 / 3))) < 0.003


def _biased_circle(seed: int, bias_std_deg: float) -> tuple[np.ndarray, float]:
    """A 60 m circle drifting at (0.03, -0.02) m/s, seen +-12 m round a drone flying along it
    at 1 m/s for 300 s, through a heading bias of 3.4 deg: each true point P lands at
    D + R(3.4 deg) (P - D) about the drone D; 0.3 m of noise. The prior is wrong, (0.05, 0)."""
    rng = np.random.default_rng(seed)
    b = math.radians(3.4)
    rotation = np.array([[math.cos(b), -math.sin(b)], [math.sin(b), math.cos(b)]])
    estimator = DriftEstimator(heading_bias_std_deg=bias_std_deg)
    drift = np.array([0.03, -0.02])
    for k in range(300):
        t = float(k)
        phi = t / 60.0
        centre = drift * t
        drone = centre + 60.0 * np.array([math.cos(phi), math.sin(phi)])
        a = phi + np.linspace(-0.2, 0.2, 40)
        true = centre + 60.0 * np.column_stack((np.cos(a), np.sin(a)))
        seen = drone + (true - drone) @ rotation.T + rng.normal(0.0, 0.3, true.shape)
        estimator.update(t, seen, (0.05, 0.0), drone)
    return estimator.unbiased, math.degrees(estimator.heading_bias)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_heading_bias_is_estimated_with_the_drift(seed):
    """Points rotated about the drone by its heading bias b appear to move by -b J dD
    between frames (the drone's displacement dD turned a quarter left): b |v| across the
    track, 0.059 m/s here, read as drift when not modelled. With the bias as a state
    (prior 2 deg): the drift 0.0006-0.0013 m/s off, the bias 3.30-3.36 deg (seeds 0-2).
    Without it (the estimator before session 11): 0.0545-0.0554 m/s off."""
    estimate, bias = _biased_circle(seed, 2.0)
    assert np.hypot(*(estimate - (0.03, -0.02))) < 0.003
    assert abs(bias - 3.4) < 0.2
    unmodelled, held = _biased_circle(seed, 0.0)
    assert held == 0.0
    assert np.hypot(*(unmodelled - (0.03, -0.02))) > 0.045


def test_an_absurd_first_estimate_does_not_move_the_operating_area():
    """encircle-team seed 9: with no prior yet, the first drift estimate (t = 6 s) came out
    at (-216, -429) m/s and moved the operating area 480 m away for good. The area now takes
    only plausible estimates: after 12 s it has moved 0.26 m."""
    from encircle.config.builtins import encircle_team
    from encircle.sim.engine import Simulation

    sim = Simulation(encircle_team().model_copy(update={"seed": 9, "duration_s": 12.0}))
    sim.run()
    assert float(np.hypot(*sim.mission.area.offset)) < 2.0


def test_the_closed_maps_drift_carries_the_drones_heading_bias_in_a_mission():
    """encircle-team seed 3, whose drone's heading bias is -2.3 to -3.5 deg from first sight
    (169 s) to 400 s: sampled every 20 s from 240 s, the planner's drift estimate (no bias
    state) is off the true (0.05, 0) m/s by 0.057 on average, the closed map's (unbiased, with
    the bias) by 0.016, and its bias estimate is off the drone's true bias by 0.68 deg. The
    truth is read only here, to judge."""
    from encircle.config.builtins import encircle_team
    from encircle.sim.engine import Simulation

    sim = Simulation(encircle_team().model_copy(update={"seed": 3, "duration_s": 400.0}))
    drone, follower = sim.agents[0], sim.mission.follower
    rows = []

    class Sample:
        def on_record(self, event):
            if event.t >= 240.0 and round(event.t * 10) % 200 == 0:
                truth = np.asarray(sim.mission.spill.drift, dtype=float)
                rows.append(
                    (
                        float(np.hypot(*(follower.drift - truth))),
                        float(np.hypot(*(follower.map_drift - truth))),
                        math.degrees(follower.drift_estimator.heading_bias)
                        - math.degrees(drone.ahrs.heading_bias),
                    )
                )

    sim.run(recorders=[Sample()])
    planner, mapped, bias = (float(np.mean(np.abs(c))) for c in zip(*rows, strict=True))
    assert len(rows) == 9
    assert planner > 0.045  # the bias read as drift
    assert mapped < 0.022
    assert bias < 1.0


@pytest.mark.parametrize("with_drift", [True, False])
def test_a_lost_drone_searches_where_the_spills_drift_has_taken_it(with_drift):
    """The spill was last seen 40 s ago at (10, 0); its drift estimate is (0.15, 0) m/s
    (mostly wind drift) and the team's water current (0.02, 0): the search heads for
    (16, 0), or with ``planner.reacquire_with_drift=false`` for (10.8, 0), which misses the
    wind drift of an oil slick."""
    from encircle.config.builtins import paper_encircle
    from encircle.sim.engine import Simulation

    sc = paper_encircle()
    planner = sc.planner.model_copy(update={"reacquire_with_drift": with_drift})
    sc = sc.model_copy(update={"planner": planner})
    sim = Simulation(sc)
    drone, follower = sim.agents[0], sim.mission.follower
    follower.area = None  # far from the operating area's edge: not the turn back
    drone.team_current = {"medusa": (0.02, 0.0)}
    follower.drift = np.array([0.15, 0.0])
    follower.last_inside = np.array([10.0, 0.0])
    follower.last_seen_t, follower._last_frame_t = 100.0, 140.0
    target = follower._search_target(np.array([-30.0, 0.0]), 12.0)
    expected = (16.0, 0.0) if with_drift else (10.8, 0.0)
    np.testing.assert_allclose(target, expected, atol=1e-12)


def _fast_circle(drift, registration: str, seed: int, prior=UNKNOWN) -> np.ndarray:
    """A 40 m circle drifting at ``drift``, seen +-12 m round a drone flying along it at 0.5
    m/s (a frame a second, 0.3 m of noise): the planner's estimates from 150 s on."""
    rng = np.random.default_rng(seed)
    estimator = DriftEstimator(registration=registration)
    out = []
    for k in range(400):
        t = float(k)
        a = t * 0.5 / 40.0 + np.linspace(-0.3, 0.3, 40)
        pts = np.asarray(drift) * t + 40.0 * np.column_stack((np.cos(a), np.sin(a)))
        estimator.update(t, pts + rng.normal(0.0, 0.3, pts.shape), prior)
        if k > 150:
            out.append(estimator.estimate.copy())
    return np.array(out)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("drift", [(0.0, -0.2), (0.1, 0.05)])
def test_the_predicted_registration_reads_a_fast_drift_in_full(seed, drift):
    """Matched against the old boundary moved on by the last estimate, the planner's
    estimate is the drift to within 3 mm/s (measured 1.3-2.7 mm/s over these seeds and
    drifts, and at (0.18, 0), with a 1.4-2.0 mm/s std); matched against where the old
    boundary was, it reads 19 % short at 0.18-0.2 m/s and 21-22 % at (0.1, 0.05) (measured
    18.7-21.6 %)."""
    truth = np.asarray(drift)
    predicted = _fast_circle(drift, "predicted", seed)
    nearest = _fast_circle(drift, "nearest", seed)
    assert np.abs(predicted.mean(axis=0) - truth).max() < 0.003
    assert predicted.std(axis=0).max() < 0.0025
    short = 1.0 - np.hypot(*nearest.mean(axis=0)) / np.hypot(*truth)
    assert 0.17 < short < 0.24


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("off", [(0.04, -0.03), (-0.05, 0.0)])
@pytest.mark.parametrize("drift", [(0.18, 0.0)])
def test_the_prior_registration_is_short_by_a_share_of_the_priors_error(seed, off, drift):
    """Matched against the old boundary moved on by a prior 0.05 m/s off, the planner's
    estimate is off by 11-14 mm/s (measured, also at (0.1, 0.05) and (0, -0.2)), a fifth of
    the prior's error plus the filter's pull; matched where the old boundary was, by 34-35
    mm/s (19-38 mm/s at the other two drifts: the whole drift's fifth)."""
    truth = np.asarray(drift)
    prior = tuple(truth + np.asarray(off))
    moved = _fast_circle(drift, "prior", seed, prior)
    nearest = _fast_circle(drift, "nearest", seed, prior)
    assert np.abs(moved.mean(axis=0) - truth).max() < 0.016
    assert np.abs(nearest.mean(axis=0) - truth).max() > 0.03


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("drift", [(0.18, 0.0), (0.0, -0.2)])
def test_the_iterated_registration_reads_a_fast_drift_with_or_without_a_prior(seed, drift):
    """Matched three times a pair of frames, each time against the old boundary moved on by
    the pair's own shift so far (an ICP step), the planner's estimate is the drift to within
    6 mm/s with no prior (measured 3.0-5.8 mm/s; `nearest` 33.8-38.3 mm/s short) and to
    within 5 mm/s from a prior 0.05 m/s off (measured 2.1-4.4; `prior` 10.6-14.0). No
    other frame's estimate enters a pair's match, so it cannot run away as `predicted`
    can. At rest its std is 1.5-1.6 mm/s against `nearest`'s 1.1-1.2."""
    truth = np.asarray(drift)
    alone = _fast_circle(drift, "iterated", seed)
    assert np.abs(alone.mean(axis=0) - truth).max() < 0.0065
    nearest = _fast_circle(drift, "nearest", seed)
    assert np.abs(nearest.mean(axis=0) - truth).max() > 0.03
    prior = tuple(truth + np.array([-0.05, 0.0]))
    led = _fast_circle(drift, "iterated", seed, prior)
    assert np.abs(led.mean(axis=0) - truth).max() < 0.005
    still = _fast_circle((0.0, 0.0), "iterated", seed)
    assert np.abs(still.mean(axis=0)).max() < 0.003 and still.std(axis=0).max() < 0.002
