"""The spill's own drift, estimated onboard the drone (beyond the paper).

A slick drifts with the water and about 3 % of the wind, so the water current the vessels
estimate (eq. 19) misses most of it in a breeze. Two sources, fused in a small information
filter:

* a prior: the team's current estimate plus ``wind_drift_factor`` times the wind, the wind
  recovered from the drone's own disturbance estimate (eqs. 30-34) through its drag model
  (:func:`wind_from_disturbance`);
* the boundary itself: the boundary seen now against the one seen ``lag_s`` earlier, both in
  the world frame. Where they overlap, each point's distance along the old boundary's normal
  is ``n . v dt`` plus noise: the normal component of the drift is observed wherever the
  boundary runs, both components once it has turned (a straight edge says nothing of a slide
  along itself, so the prior holds that direction).

The drone's heading bias ``b`` is a third state. The camera's points are placed about the
drone by its estimated heading, so a point ``P`` seen from ``D`` lands at
``D + R(b) (P - D)``, off by about ``b J (P - D)`` (``J``: a quarter turn left). Between two
frames the drone moves by ``dD``: a point that did not move appears to move by
``-b J dD``, across the drone's track, i.e. along the edge's normal when the drone flies
along the edge: ``b |v|`` of apparent drift, 0.06 m/s at 3.4 deg and 1 m/s, as large as the
drift itself (encircle-team seed 3: the estimate (0.005, 0.050) against (0.05, 0) for
200 s; the lap traced with it was 12 m off when it closed). The residual is therefore
``n . v dt - b n . J dD``; ``b`` has a prior of none (``heading_bias_std_deg``; 0 leaves
it out), and is told from the drift as the edge turns (a straight edge confounds the two;
the prior splits them, so a small true bias lends the drift an error). Only the unbiased
estimate (:attr:`DriftEstimator.unbiased`, for the closed map) carries it; the planner's
(:attr:`DriftEstimator.estimate`) is the drift alone.

Old observations fade with ``memory_s`` (the drift changes as the wind does). Pure numbers in
and out: no clock, no simulator.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy.spatial import cKDTree

from encircle.world.wind import wind_at_height, wind_drift


def wind_from_disturbance(
    disturbance: np.ndarray,
    velocity: np.ndarray,
    linear_per_s: float,
    quadratic_per_m: float,
) -> np.ndarray:
    """The wind [m/s] that explains a horizontal drag acceleration ``disturbance`` on a drone
    moving at ``velocity``: inverts ``d = -(k1 + k2 |a|) a`` with ``a = v - w``."""
    d = np.asarray(disturbance, dtype=float)[:2]
    v = np.asarray(velocity, dtype=float)[:2]
    size = float(np.hypot(*d))
    if size < 1e-9:
        return v.copy()
    if quadratic_per_m > 0:
        k1, k2 = linear_per_s, quadratic_per_m
        air = (-k1 + math.sqrt(k1 * k1 + 4.0 * k2 * size)) / (2.0 * k2)
    else:
        air = size / max(linear_per_s, 1e-9)
    return v + air * d / size  # the air moves the drone the way the drag pushes it


#: ``iterated`` registration: matches per pair of frames (each leaves a fifth of the error)
ITERATED_PASSES = 3
#: its ridge on the pair's shift, a share of the matches (holds an unseen direction)
RIDGE_SHARE = 0.05


class DriftEstimator:
    """The spill's drift [m/s] (east, north), from a prior and boundary observations."""

    def __init__(
        self,
        lag_s: float = 10.0,
        point_std_m: float = 0.3,
        prior_std_mps: float = 0.1,
        memory_s: float = 120.0,
        match_m: float = 3.0,
        heading_bias_std_deg: float = 2.0,
        registration: str = "nearest",
    ) -> None:
        self.lag_s = lag_s
        #: what each new point is matched against: ``nearest``, the old boundary where it
        #: was (the nearest old point is picked for being near, so the whole displacement
        #: reads a fifth short at 0.1-0.2 m/s, and the 2 m gate on the residual clips a
        #: fast drift: 1.9 m in 10 s at 0.19 m/s); ``predicted``, the old boundary moved
        #: on by the drift as last estimated (the prior before any: the shrink then acts
        #: on the innovation only and the filter's iterations wear it away, but an
        #: estimate more than the gate off never sees the residuals that would correct
        #: it); ``prior``, moved on by the prior (the team's current and the wind's
        #: share): no feedback, the shrink acts on the prior's error only; ``iterated``,
        #: from the prior, then moved on by the pair's own shift and matched again
        #: (``ITERATED_PASSES`` matches): the shrink acts on a fifth of a fifth
        if registration not in ("nearest", "predicted", "prior", "iterated"):
            raise ValueError(
                f"registration: {registration!r} (nearest, predicted, prior or iterated)"
            )
        self.registration = registration
        self.point_std_m = point_std_m
        self.prior_std_mps = prior_std_mps
        self.memory_s = memory_s
        self.match_m = match_m
        #: the prior std of the drone's heading bias [rad] (0: the bias is not estimated)
        self.heading_bias_std = math.radians(heading_bias_std_deg)
        #: (time, points, where the camera was: None when not given)
        self.history: deque[tuple[float, np.ndarray, np.ndarray | None]] = deque()
        #: the drift from residuals off the nearest old point: shrunk (0.05 m/s reads as about
        #: 0.033 with 0.3 m of point noise), and with less variance; what the planner moves
        #: points ahead by (extrapolating 10-40 s, its error matters more than its bias)
        self.estimate = np.zeros(2)
        #: the drift from residuals off the old edge's local line: unbiased; what a long
        #: average wants (the closed map's prior, the lap carried before closing)
        self.unbiased = np.zeros(2)
        self.heading_bias = 0.0  # [rad], the third state (with the unbiased residuals)
        self.info = np.zeros((3, 3))  # information of the boundary observations
        self.info_vector = np.zeros(3)
        self.info_vector_line = np.zeros(3)  # the same regressors, the local line's residuals
        self._t: float | None = None
        self.observations = 0

    def update(self, t: float, boundary: np.ndarray, prior_mps, viewpoint=None) -> np.ndarray:
        """Fold in the boundary seen at ``t`` (points in the world, ordered along it; from
        ``viewpoint``, the drone's estimated horizontal position, when given) and the prior;
        returns the estimate of the drift."""
        prior = np.asarray(prior_mps, dtype=float)
        if self._t is not None and t > self._t:  # the drift wanders: forget a little
            self._forget(t - self._t)
        self._t = t
        pts = np.asarray(boundary, dtype=float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(axis=1)]
        camera = None if viewpoint is None else np.asarray(viewpoint, dtype=float)[:2]
        if camera is not None and not np.all(np.isfinite(camera)):
            camera = None
        old = self._reference(t)
        if old is not None and len(pts) >= 10:
            moved = None if old[2] is None or camera is None else camera - old[2]
            guess = np.zeros(2)
            if self.registration == "predicted" and self.observations:
                guess = self.estimate
            elif self.registration != "nearest":
                guess = prior
            guess = guess if np.all(np.isfinite(guess)) else np.zeros(2)
            self._observe(old[1], pts, t - old[0], moved, guess)
        self.history.append((t, pts, camera))
        while self.history and t - self.history[0][0] > 3.0 * self.lag_s:
            self.history.popleft()
        drift_info = 1.0 / self.prior_std_mps**2
        if not np.all(np.isfinite(prior)):
            # no prior yet (the team has no current estimate): next to nothing, so a
            # direction the edge does not observe can come out absurd (once (-216, -429)
            # m/s); its users bound what they take (BoundaryFollower.MAX_DRIFT_MPS). A real
            # prior here (0.5 m/s) moved the fragile first sight of two paper-encircle seeds
            prior, drift_info = np.zeros(2), 1e-6
        # the planner's: the drift alone, as it always was (its figures stay to the bit)
        d = slice(0, 2)
        total = np.eye(2) * drift_info + self.info[d, d]
        self.estimate = np.linalg.solve(total, drift_info * prior + self.info_vector[d])
        if self.heading_bias_std <= 0:  # the bias not estimated (its regressor is 0)
            self.unbiased = np.linalg.solve(total, drift_info * prior + self.info_vector_line[d])
            return self.estimate
        # the long average's: unbiased residuals, with the heading bias as a third state
        prior_info = np.diag([drift_info, drift_info, self.heading_bias_std**-2])
        mean = np.array([prior[0], prior[1], 0.0])
        solution = np.linalg.solve(
            prior_info + self.info, prior_info @ mean + self.info_vector_line
        )
        self.unbiased, self.heading_bias = solution[:2], float(solution[2])
        return self.estimate

    def _reference(self, t: float) -> tuple[float, np.ndarray, np.ndarray | None] | None:
        """The boundary seen about ``lag_s`` ago (at least half of it ago)."""
        best = None
        for entry in self.history:
            tk, pts = entry[0], entry[1]
            if t - tk >= 0.5 * self.lag_s and len(pts) >= 10:
                if best is None or abs(t - tk - self.lag_s) < abs(t - best[0] - self.lag_s):
                    best = entry
        return best

    def _observe(
        self,
        old: np.ndarray,
        new: np.ndarray,
        dt: float,
        moved: np.ndarray | None = None,
        guess: np.ndarray | None = None,
    ) -> None:
        """One pair of frames ``dt`` apart; ``moved``: the drone's displacement between them
        (None: unknown, the heading bias is then not observed); ``guess``: the drift [m/s]
        the old boundary is moved on by before the match (``registration``)."""
        ahead = np.zeros(2) if guess is None else np.asarray(guess, dtype=float) * dt
        passes = ITERATED_PASSES if self.registration == "iterated" else 1
        for k in range(passes):
            # (not moved: no copy of the old boundary on the default path)
            matched = self._match(old + ahead if ahead.any() else old, new)
            if matched is None:
                return
            ok, normal, residual, line = matched
            if k == passes - 1:
                break
            # iterated: the pair's own shift by least squares on the normals (point to
            # plane, as an ICP step), the old boundary moved on by it, matched again. Each
            # pass leaves the nearest point's shrink (a fifth) of what was left, and no
            # other frame's estimate enters: no feedback, unlike ``predicted``. The ridge
            # holds a direction the normals do not see (a straight edge) at the guess
            ridge = RIDGE_SHARE * len(residual) * np.eye(2)
            step = np.linalg.solve(normal.T @ normal + ridge, normal.T @ residual)
            size = float(np.hypot(*step))
            if size > self.match_m:  # never more than a match's reach in one pass
                step *= self.match_m / size
            ahead = ahead + step
        residual, line = residual + normal @ ahead, line + normal @ ahead
        # points along one frame's edge are not independent: weigh a frame by the length of
        # boundary it covers (one independent sample every 2 m), not by its point count
        matched = new[ok]
        span = float(np.hypot(*np.ptp(matched, axis=0)))
        weight = max(1.0, span / 2.0) / len(residual)
        # the drift's block as it always was (the figures of the missions stay to the bit)
        scale = weight * dt * dt / self.point_std_m**2
        d = slice(0, 2)
        self.info[d, d] += scale * normal.T @ normal
        self.info_vector[d] += scale * (normal.T @ residual) / dt
        self.info_vector_line[d] += scale * (normal.T @ line) / dt
        if moved is not None and self.heading_bias_std > 0:
            # the heading bias's regressor, -n . J dD (the drift's is n dt)
            across = -normal @ np.array([-moved[1], moved[0]])
            w = weight / self.point_std_m**2
            self.info[d, 2] += w * dt * (normal.T @ across)
            self.info[2, d] = self.info[d, 2]
            self.info[2, 2] += w * float(across @ across)
            self.info_vector[2] += w * float(across @ residual)
            self.info_vector_line[2] += w * float(across @ line)
        self.observations += 1

    def _match(self, old: np.ndarray, new: np.ndarray):
        """Each new point against the (moved) old boundary: which matched (a mask of ``new``),
        the old edge's normals there and the residuals along them, off the nearest old point
        and off its local line; None when fewer than 10 match."""
        tree = cKDTree(old)
        dist, idx = tree.query(new)
        ok = dist < self.match_m
        if ok.sum() < 10:
            return None
        # the old boundary's normal at each match: the minor axis of its 8 nearest points
        _, near = tree.query(old[idx[ok]], k=min(8, len(old)))
        centre = old[near].mean(axis=1)  # the local line's point (its direction: below)
        local = old[near] - centre[:, None, :]
        cov = np.einsum("nki,nkj->nij", local, local)
        _, vectors = np.linalg.eigh(cov)
        normal = vectors[:, :, 0]  # the smallest eigenvalue's eigenvector
        # off the nearest old point (``residual``; the nearest is picked for being near, so
        # the residuals shrink by about a third with 0.3 m of point noise) and off the old
        # edge's local line through its 8 nearest points' mean (``line``: unbiased). The
        # planner takes the first: with the second, the drone's boundary distance p95 on the
        # CI's small evaluation went from 0.55 to 1.03 m (session 11; session 6 found the
        # same on paper-encircle)
        residual = np.einsum("ij,ij->i", normal, new[ok] - old[idx[ok]])
        line = np.einsum("ij,ij->i", normal, new[ok] - centre)
        keep = np.abs(residual) < 2.0  # on the innovation: the shift is added back after
        if keep.sum() < 10:
            return None
        ok[np.flatnonzero(ok)[~keep]] = False
        return ok, normal[keep], residual[keep], line[keep]

    def _forget(self, dt: float) -> None:
        """The drift wanders (a wind that changes): old observations fade with ``memory_s``."""
        fade = math.exp(-dt / self.memory_s)
        self.info *= fade
        self.info_vector *= fade
        self.info_vector_line *= fade


def drift_prior(current_mps, wind_10m_mps, wind_drift_factor: float) -> np.ndarray:
    """The drift a slick would have: the water current plus a share of the 10 m wind."""
    return np.asarray(current_mps, dtype=float)[:2] + wind_drift(wind_10m_mps, wind_drift_factor)


def wind_at_10m(wind_at_altitude: np.ndarray, altitude_m: float) -> np.ndarray:
    """The 10 m wind from the wind at ``altitude_m`` (inverse of the log profile)."""
    unit_profile = wind_at_height(np.array([1.0, 0.0]), altitude_m)[0]
    return np.asarray(wind_at_altitude, dtype=float)[:2] / unit_profile
