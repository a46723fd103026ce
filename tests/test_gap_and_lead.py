"""The planner's drift lead and the gap before the first point in view (beyond the paper)."""

import math

import numpy as np
import pytest

from encircle.geometry.paths import Line
from encircle.planning.planner import BoundaryPlanner, PlannerConfig

R = 20.0  # the spill: a disc of this radius about the origin, flown clockwise from the top


def _arc(s0: float, s1: float, step: float = 0.1) -> np.ndarray:
    """Points of the circle from arc length ``s0`` to ``s1`` clockwise from (0, R)."""
    a = math.pi / 2 - np.arange(s0, s1, step) / R
    return R * np.column_stack((np.cos(a), np.sin(a)))


def test_lead_is_the_time_to_get_there_along_the_moved_points():
    """Each moved point P_i is where the drone, ``behind`` short of p_s and flying the moved
    points at the travel speed, is at time lead_i = |P_i - p_i| / |drift| (checked by the
    moved polyline's own length), and a hand case: 7 m ahead with the drift along the chain
    takes 7 / (0.5 - 0.15) = 20 s, so the point moves 3.0 m."""
    planner = BoundaryPlanner(PlannerConfig(drift_lead_from_drone=True), travel_speed_mps=0.5)
    drift = np.array([0.15, 0.0])
    along = np.column_stack((np.linspace(0.0, 7.0, 15), np.zeros(15)))
    moved = planner._predict_drift(along, drift)
    assert moved[-1, 0] - along[-1, 0] == pytest.approx(3.0, abs=1e-9)
    for heading_deg, behind in ((0.0, 0.0), (90.0, 2.0), (135.0, 3.5), (200.0, 1.0)):
        h = math.radians(heading_deg)
        chain = np.column_stack((np.cos(h), np.sin(h))) * np.linspace(0.0, 12.0, 25)[:, None]
        chain += 0.3 * np.column_stack((np.zeros(25), np.sin(np.linspace(0, 3, 25))))
        moved = planner._predict_drift(chain, drift, behind)
        lead = np.hypot(*(moved - chain).T) / 0.15
        flown = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(moved, axis=0).T))))
        np.testing.assert_allclose(lead[1:], (behind + flown[1:]) / 0.5, rtol=1e-9)
        assert np.all(moved[0] == chain[0])  # p_s is the last plan's: not moved again


def test_the_default_lead_is_the_distance_from_p_s_at_the_travel_speed():
    """The default (the rule every figure before session 17 was measured with): the point
    ``s`` metres along the chain from p_s moves by the drift times ``s / v``, whatever the
    drift's direction: 7 m at 0.5 m/s is 14 s, so 2.1 m at 0.15 m/s."""
    planner = BoundaryPlanner(travel_speed_mps=0.5)
    along = np.column_stack((np.linspace(0.0, 7.0, 15), np.zeros(15)))
    for drift in (np.array([0.15, 0.0]), np.array([0.0, -0.15]), np.array([-0.15, 0.0])):
        moved = planner._predict_drift(along, drift, behind_m=3.0)
        np.testing.assert_allclose(moved[-1] - along[-1], drift * 14.0, rtol=1e-12)
        np.testing.assert_allclose(moved - along, np.outer(along[:, 0] / 0.5, drift), atol=1e-12)


def _arc_at(path, gamma: float) -> float:
    """Arc length (clockwise from the top) of the path's point at ``gamma``."""
    x, y = path.position(np.array([gamma]))[0]
    return R * (math.pi / 2 - math.atan2(y, x))


def _gap_error(gap_from_plan: bool, near_m: float = 12.0) -> np.ndarray:
    """Six frames 2 m apart that see the circle from the drone to 40 m ahead, then one whose
    view begins ``near_m`` ahead of the drone (as a drone tilted back by a tail wind sees).
    Returns that plan's radius error between p_s and the first point it saw."""
    planner = BoundaryPlanner(PlannerConfig(gap_from_plan=gap_from_plan), spill_side="right")
    path, gamma = Line((0.0, R), (10.0, R)), 0.0
    for k in range(7):
        s = 0.0 if k == 0 else _arc_at(path, gamma)
        begin = s + (near_m if k == 6 else 0.0)
        res = planner.update_from_points(_arc(begin, s + 40.0), path, gamma, (0, 0), t=float(k))
        assert res.updated, res.reason
        if k < 6:
            path, gamma = res.path, gamma + 0.5
    g = np.linspace(res.gamma_s, res.path.gamma_max, 2000)
    arc = np.array([_arc_at(res.path, x) for x in g])
    p = res.path.position(g)
    in_gap = (arc > _arc_at(res.path, res.gamma_s)) & (arc < begin)
    return np.abs(np.hypot(*p[in_gap].T) - R)


def test_the_gap_is_filled_from_the_earlier_frame_not_a_chord():
    """Measured (no noise, so the bounds are tight): without the fill the plan is 0.22 m off
    the circle in the stretch it could not see (the chord from p_s, about 9 m, would sag
    9^2 / (8 R) = 0.5 m; the fit's smoothing and the held points take off half); with it,
    0.019 m, as where the view reaches (8 m ahead: 0.019 m either way)."""
    filled, chord = _gap_error(True), _gap_error(False)
    assert len(filled) > 50 and len(chord) > 50
    assert chord.max() > 0.18
    assert filled.max() < 0.025
    near_filled, near_chord = _gap_error(True, 8.0), _gap_error(False, 8.0)
    assert near_filled.max() < 0.025 and near_chord.max() < 0.025


def test_an_approach_guide_is_led_by_the_drift_as_boundary_points_are():
    """``plan_through`` with a drift moves each guide point by the drift times its distance
    from p_s over the travel speed (the default lead): a guide 20 m straight ahead with a
    0.1 m/s drift across it ends 0.1 x 20 / 0.5 = 4 m to the side; without, on the line.
    The fit's smoothing leaves its end within a few centimetres of that (measured: 3.96 m,
    and 0.17 m short of the guide's end along it either way)."""
    line = Line((-10.0, 0.0), (0.0, 0.0))
    guide = np.column_stack((np.linspace(2.0, 20.0, 10), np.zeros(10)))
    ends = {}
    for drift in (None, (0.0, 0.1)):
        planner = BoundaryPlanner(travel_speed_mps=0.5)
        res = planner.plan_through(guide, 1.0, 0.0, current_path=line, drift_mps=drift)
        assert res.updated, res.reason
        ends[drift] = res.path.position(np.array([res.path.gamma_max]))[0, :2]
    p_s = BoundaryPlanner(travel_speed_mps=0.5)._replanning_start(line, 1.0, 0).p_s
    ahead = 20.0 - float(p_s[0])  # p_s is the line's end, (0, 0)
    assert ends[None][1] == pytest.approx(0.0, abs=0.05)
    assert ends[(0.0, 0.1)][1] == pytest.approx(0.1 * ahead / 0.5, abs=0.05)
    assert ends[(0.0, 0.1)][0] == pytest.approx(ends[None][0], abs=0.1)
