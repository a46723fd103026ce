"""The drone's estimate of the spill's drift (planning/drift.py) on synthetic edges with a
known drift: a straight edge (one component observed), a circle (both), and the first
frames before any prior is known."""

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
        estimate = estimator.update(t, pts, UNKNOWN)
    return estimate


def _circle(seed: int) -> np.ndarray:
    """A 40 m circle drifting at (0.03, -0.02) m/s, seen +-12 m round a drone circling it."""
    rng = np.random.default_rng(seed)
    estimator = DriftEstimator()
    for k in range(300):
        t = float(k)
        a = t / 40.0 + np.linspace(-0.3, 0.3, 40)
        pts = np.array([0.03, -0.02]) * t + 40.0 * np.column_stack((np.cos(a), np.sin(a)))
        estimate = estimator.update(t, pts + rng.normal(0.0, 0.3, (40, 2)), UNKNOWN)
    return estimate


KNOWN_BIAS = pytest.mark.xfail(
    strict=True,
    reason="known bias (NOTES.md, session 6): residuals off the nearest old point shrink; "
    "off the old edge's local line they read true, but that change is not yet re-measured "
    "on the missions",
)


@KNOWN_BIAS
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_normal_component_of_a_straight_edge(seed):
    """Off the old edge's local line: 0.0496-0.0531 m/s (seeds 0-2). Off the nearest old
    point (the code now) the residuals shrink: 0.0315-0.0362. Along the edge nothing is
    observed but the normals' noise leaks some in: 0.054-0.062 m/s (kept under 0.1)."""
    estimate = _straight(seed)
    assert abs(estimate[1] - 0.05) < 0.005
    assert abs(estimate[0]) < 0.1


@KNOWN_BIAS
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_both_components_round_a_circle(seed):
    """Off the local line: 0.0007-0.0016 m/s off (seeds 0-2); off the nearest point (now)
    (0.019-0.020, -0.014 to -0.015): a third short."""
    assert np.hypot(*(_circle(seed) - (0.03, -0.02))) < 0.0025


def test_an_absurd_first_estimate_does_not_move_the_operating_area():
    """encircle-team seed 9: with no prior yet, the first drift estimate (t = 6 s) came out
    at (-216, -429) m/s and moved the operating area 480 m away for good. The area now takes
    only plausible estimates: after 12 s it has moved 0.26 m."""
    from encircle.config.builtins import encircle_team
    from encircle.sim.engine import Simulation

    sim = Simulation(encircle_team().model_copy(update={"seed": 9, "duration_s": 12.0}))
    sim.run()
    assert float(np.hypot(*sim.mission.area.offset)) < 2.0
