"""Event-triggered cooperative path following (paper sec. 5, eqs. 39-48, Algorithm 1).

Each vehicle ``i`` runs estimators of its own and its in-neighbours' virtual targets, integrating
the common speed profile between resets (eq. 44): ``gamma_hat' = v_L(gamma_hat)``. At the trigger
rate it checks ``delta_i = |gamma_hat_i - gamma_i| - g(t)``, ``g(t) = c + b exp(-alpha t)``
(eqs. 47-48), measured in metres of path (see :meth:`triggered`); when ``delta_i >= 0`` it
broadcasts ``gamma_i`` and resets its own estimator. A
received ``gamma_j`` resets ``gamma_hat_j`` (extrapolated over the message's age along ``v_L``).
The coordination speed is eq. 43, ``v_coord = -k_eps sum_j a_ij (gamma_i - gamma_hat_j)``.

Saturation (a documented choice, docs/reference.md): in gamma units, eq. 43 asks for about ``k_eps``
times the separation in metres per second (5 m/s for 5 m), far beyond a Medusa, and the pair
oscillates. The correction is therefore bounded as a speed: with ``s = |C'(gamma_i)|``,
``v_coord = -(v_max / s) tanh(k_eps s e / v_max)``, ``e = sum_j a_ij (gamma_i - gamma_hat_j)``,
which equals eq. 43 for small errors. ``v_max = None`` gives eq. 43 unsaturated.

Consensus gain (a documented choice): Table A1's ``k_eps = 1.0`` puts two vessels with the
Medusa dynamics into a limit cycle. With the virtual target slaved to its vessel, ``v_coord``
reaches the surge reference directly, and the pair's separation ``s`` obeys about
``tau s'' + s' + 2 k_eps s = 0`` with the surge response's ``tau ~ 1.5 s`` (plus the thrusters'
0.35 s delay): damping ``1 / (2 sqrt(2 k_eps tau))`` is 0.29 at ``k_eps = 1``. Measured on
``paper-lawnmower-2asv`` (240 s): speeds oscillate +-0.14 m/s with a 7 s period and 715
broadcasts; with ``k_eps = 0.3`` (damping 0.53) speeds settle and 148 broadcasts are sent. The
default is 0.3; set ``coordination.gains.k_eps`` to 1.0 for Table A1.

Perimeter formation (issue 17, beyond the paper): on a closed path of period ``n`` (gamma
units), vehicles spread evenly round it: each is given a desired offset ``delta_i`` and eq. 43
becomes ``e = sum_j a_ij wrap((gamma_i - delta_i) - (gamma_hat_j - delta_j))`` (wrapped into
``(-n/2, n/2]``). The slots follow the vehicles' cyclic order (which the separation rule keeps:
nobody overtakes): the first present vehicle of ``order`` has ``delta = 0``, the k-th behind
it ``-k n / N`` for the ``N`` present (a neighbour silent for the timeout is left out, so the
rest re-spread over ``N - 1``). Safety: with ``d = min_separation_m`` and ``m = margin_m``, a
vehicle closer than ``m + 2 d`` behind the next one ahead slows down, to a stop at ``m + d``
(the one behind yields), measured both along the path and by the position the one ahead
reported; the coordination never drives a vehicle backwards.

Pure algorithm: no clock, no network. The caller passes the time, delivers messages and sends
what :meth:`EventTriggeredCoordinator.step` says to send.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import Field

from encircle.schema import Settings


class ETCGains(Settings):
    """Consensus and trigger gains (Table A1) and the choices around them."""

    k_eps: float = Field(
        0.3, gt=0, description="consensus gain k_eps [1/s] (eq. 43; Table A1: 1.0, see above)"
    )
    c: float = Field(0.001, ge=0, description="trigger threshold floor c [gamma] (eq. 48)")
    b: float = Field(5.0, ge=0, description="trigger threshold amplitude b [gamma] (eq. 48)")
    alpha: float = Field(1.0, ge=0, description="trigger threshold decay alpha [1/s] (eq. 48)")
    max_correction_mps: float | None = Field(
        1.0, gt=0, description="bound of the coordination speed [m/s]; null: eq. 43 unsaturated"
    )
    heartbeat_s: float | None = Field(
        10.0,
        gt=0,
        description="broadcast at least this often even when not triggered [s], so "
        "that a silent neighbour can be told from a quiet one; null: never (Algorithm 1 only)",
    )
    neighbour_timeout_s: float | None = Field(
        25.0,
        gt=0,
        description="a neighbour not heard from for this long is left out of eq. 43 "
        "until it is heard again [s]; null: never",
    )
    threshold_scale_m: float | None = Field(
        60.0,
        gt=0,
        description="metres of path per unit of c and b: the trigger compares |gamma_tilde| |C'| "
        "with g(t) times this, the same distance on any path (60 m: Table A1's lawn-mower leg);"
        " null: g(t) in raw gamma units, as printed",
    )


@dataclass
class CoordinationOutput:
    broadcast: bool  # send gamma_i to the out-neighbours now
    gamma: float  # the value to send
    v_coord: float  # [gamma/s], eq. 43 (saturated)
    v_coord_dot: float  # [gamma/s^2]


@dataclass
class Perimeter:
    """A spread formation on a closed path (see the module's docstring); with ``period``
    infinite, a line on an open one: the k-th behind the anchor ``k spacing_m`` of path back
    (the team following the drone before the boundary is closed)."""

    order: tuple[str, ...]  # every vehicle of the spread, the anchor first
    period: float  # [gamma]; math.inf: an open path
    min_separation_m: float = 3.0
    spacing_m: float = 15.0  # open path only: between consecutive vehicles [m]
    margin_m: float = 0.0  # added to the separation for what the vehicles do not know [m]

    @property
    def closed(self) -> bool:
        return math.isfinite(self.period)


def wrapped(x: float, period: float) -> float:
    """``x`` into ``(-period / 2, period / 2]`` (an infinite period: ``x``)."""
    if not math.isfinite(period):
        return x
    return x - period * math.ceil(x / period - 0.5)


def slot_offsets(
    own: str,
    gammas: Mapping[str, float],
    perimeter: Perimeter,
    gammas_behind: Callable[[float, list[float]], list[float]] | None = None,
) -> dict[str, float]:
    """Desired offsets ``delta`` of the present vehicles (``gammas`` has own and neighbours):
    the first of ``order`` present at 0, the others by their (cyclic) rank behind it; on an
    open path ``spacing_m`` apart along the common reference (``gammas_behind(g, ms)``: the
    gammas ``ms`` metres of reference behind ``g``; every vehicle has the reference, so all
    find the same slots, where a per-vehicle ``|C'|`` would not)."""
    n = perimeter.period
    present = [name for name in perimeter.order if name in gammas]
    if not present:
        return {own: 0.0}
    head = present[0]
    anchor = gammas[head]
    if not perimeter.closed:
        assert gammas_behind is not None  # the line keeps the order given: nobody overtakes
        slots = gammas_behind(anchor, [k * perimeter.spacing_m for k in range(len(present))])
        return {j: g - anchor for j, g in zip(present, slots, strict=True)}
    behind = sorted(present, key=lambda j: (anchor - gammas[j]) % n)
    count = len(behind)
    return {j: -k * n / count for k, j in enumerate(behind)}


#: up to this many estimates, :meth:`EventTriggeredCoordinator._advance_all` takes them one by
#: one: a path's scalar evaluation costs about a third of a small array one (measured on the
#: paper's pair: 30 against 100 us per speed-profile call), so batches pay from four on
_ONE_BY_ONE = 3


@dataclass
class _Estimate:
    value: float
    time: float


class EventTriggeredCoordinator:
    def __init__(
        self,
        neighbours: Mapping[str, float],
        speed_profile: Callable[[Any], tuple[Any, Any]],
        tangent_norm: Callable[[float], float],
        gains: ETCGains | None = None,
        gamma0: float = 0.0,
        t0: float = 0.0,
        continuous: bool = False,
        reference_norm: Callable[[float], float] | None = None,
        position_at: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        """``speed_profile(gamma) -> (v_L, dv_L/dgamma)`` (gamma a float or a 1-D array) and
        ``tangent_norm(gamma) = |C'|`` of the common reference; ``neighbours`` maps
        in-neighbour names to weights ``a_ij``. ``continuous`` broadcasts at
        every check (the comparison case of sec. 8)."""
        self.neighbours = dict(neighbours)
        self.graph_weights = dict(neighbours)  # the communication graph's, whatever is coupled
        self.speed_profile = speed_profile
        self.tangent_norm = tangent_norm
        #: ``|C'|`` anywhere along the reference, for the line formation's slots (beyond the
        #: ends of this vehicle's copy, the end's value); by default ``tangent_norm``
        self.reference_norm = reference_norm or tangent_norm
        #: the common reference's points ``(q, 2)`` at a 1-D array of gammas: a neighbour's
        #: reported position is carried along it by the gamma its estimator has advanced since
        #: (None: not carried)
        self.position_at = position_at
        #: neighbours' reported positions: (east, north, their gamma when they sent it)
        self.positions: dict[str, tuple[float, float, float]] = {}
        self.own_position: tuple[float, float] | None = None
        self.closest_m = math.inf  # perimeter formation: the nearest neighbour ahead [m]
        self.gains = gains or ETCGains()
        self.continuous = continuous
        self.own = _Estimate(float(gamma0), t0)
        # before anything is heard, a neighbour is assumed to start where this vehicle starts
        self.others = {j: _Estimate(float(gamma0), t0) for j in self.neighbours}
        self.broadcasts = 0
        self.v_coord = 0.0
        self.last_heard = {j: t0 for j in self.neighbours}  # a neighbour starts as present
        self._last_broadcast = t0
        self._force = False
        self.perimeter: Perimeter | None = None
        self.name = ""  # this vehicle's name (the perimeter formation ranks by it)
        self.offsets: dict[str, float] = {}
        self.gap_ahead_m = math.inf  # perimeter formation: path to the next vehicle ahead [m]

    def set_neighbours(self, weights: Mapping[str, float]) -> None:
        """Couple to these in-neighbours from now on (a formation change); estimates of the
        ones already known are kept, a new one starts where this vehicle is."""
        self.neighbours = dict(weights)
        for j in self.neighbours:
            self.others.setdefault(j, _Estimate(self.own.value, self.own.time))
            self.last_heard.setdefault(j, self.own.time)

    def broadcast_now(self) -> None:
        """Broadcast at the next check (after a path switch the others must hear at once)."""
        self._force = True

    def set_perimeter(self, name: str, perimeter: Perimeter | None) -> None:
        """Spread on a closed path from now on (None: back to eq. 43 as it is)."""
        self.name, self.perimeter = name, perimeter

    def threshold(self, t: float) -> float:
        """``g(t) = c + b exp(-alpha t)`` (eq. 48), in gamma units (or metres, see below)."""
        g = self.gains
        return g.c + g.b * math.exp(-g.alpha * t)

    def triggered(self, t: float, gamma: float) -> bool:
        """``delta_i >= 0`` (eq. 47). With ``threshold_scale_m``, the estimation error and the
        threshold are both measured in metres of path: a path cut into 4 m spline segments
        would otherwise make c = 0.001 mean 4 mm and the trigger fire at every check."""
        error = abs(self.own.value - gamma)
        scale = self.gains.threshold_scale_m
        if scale is None:
            return error - self.threshold(t) >= 0.0
        return error * float(self.tangent_norm(gamma)) - scale * self.threshold(t) >= 0.0

    def _advance(self, est: _Estimate, t: float, max_step: float = 0.1) -> None:
        """Integrate eq. 44 from the estimate's time to ``t`` (midpoint steps of <= max_step)."""
        span = t - est.time
        if span <= 0:
            return
        n = max(1, math.ceil(span / max_step))
        h = span / n
        value = est.value
        for _ in range(n):
            half = value + 0.5 * h * float(self.speed_profile(value)[0])
            value += h * float(self.speed_profile(half)[0])
        est.value, est.time = value, t

    def _advance_all(self, ests: list[_Estimate], t: float, max_step: float = 0.1) -> None:
        """:meth:`_advance` for several estimates at once: one speed-profile evaluation per
        midpoint stage for all of them (a team of N has N estimators in each of N vehicles;
        one call each made the coordination's cost grow as N^2 with a large constant)."""
        live = [e for e in ests if t - e.time > 0]
        if len(live) <= _ONE_BY_ONE:
            for e in live:
                self._advance(e, t, max_step)
            return
        span = np.array([t - e.time for e in live])
        n = np.maximum(1, np.ceil(span / max_step))
        h = span / n
        value = np.array([e.value for e in live])
        for k in range(int(n.max())):
            hk = np.where(n > k, h, 0.0)  # an estimate whose steps are done stays put
            half = value + 0.5 * hk * self._speeds(value)
            value = value + hk * self._speeds(half)
        for e, v in zip(live, value.tolist(), strict=True):
            e.value, e.time = v, t

    def _speeds(self, gammas: np.ndarray) -> np.ndarray:
        """``v_L`` at each gamma of a 1-D array (eq. 70), through the profile's array form (a
        profile that gives one value for any gamma, e.g. a constant, is broadcast); a few
        gammas one by one (see ``_ONE_BY_ONE``)."""
        if gammas.size <= _ONE_BY_ONE:
            return np.array([float(self.speed_profile(g)[0]) for g in gammas.tolist()])
        v = np.asarray(self.speed_profile(gammas)[0], dtype=float)
        return v if v.shape == gammas.shape else np.broadcast_to(v, gammas.shape)

    def on_message(
        self,
        sender: str,
        gamma: float,
        send_time: float,
        now: float,
        position: tuple[float, float] | None = None,
    ) -> None:
        """Algorithm 1: reset the estimate of an in-neighbour on receiving its gamma (and keep
        the position it reported, when finite)."""
        if sender not in self.others or not math.isfinite(gamma):
            return
        if position is not None and all(math.isfinite(c) for c in position):
            self.positions[sender] = (float(position[0]), float(position[1]), float(gamma))
        # the message is ``now - send_time`` old: the estimate starts at its send time, and
        # the next check advances it with the others (one batch, not one call per message)
        self.others[sender] = _Estimate(float(gamma), min(send_time, now))
        self.last_heard[sender] = now

    def active_neighbours(self, t: float) -> dict[str, float]:
        """The in-neighbours heard from within the timeout (all of them without one)."""
        timeout = self.gains.neighbour_timeout_s
        if timeout is None:
            return self.neighbours
        return {j: w for j, w in self.neighbours.items() if t - self.last_heard[j] <= timeout}

    def rebase(self, old_gamma: float, new_gamma: float, scale: float) -> None:
        """Map every estimate to a new path's gamma: ``new + (gamma - old) * scale``.

        Used when the team switches from one reference path to another (e.g. from the search
        pattern to the first planned spline) so that the estimators stay meaningful.
        """
        for est in (self.own, *self.others.values()):
            est.value = new_gamma + (est.value - old_gamma) * scale
        for j, (x, y, g) in self.positions.items():
            self.positions[j] = (x, y, new_gamma + (g - old_gamma) * scale)

    def remap(self, mapped: Callable[[float], float]) -> None:
        """Every estimate (and every reported position's gamma) through ``mapped``: the closed
        path was re-parameterised; its curve is the same, its gammas moved."""
        for est in (self.own, *self.others.values()):
            est.value = mapped(est.value)
        for j, (x, y, g) in self.positions.items():
            self.positions[j] = (x, y, mapped(g))

    def estimate(self, name: str) -> float:
        """The estimate of ``name``'s gamma as of the last check or, when a message came since,
        as of its send time (never ahead of the neighbour: what drops passed points wants)."""
        return self.others[name].value

    def step(
        self,
        t: float,
        gamma: float,
        gamma_dot: float = 0.0,
        position: tuple[float, float] | None = None,
    ) -> CoordinationOutput:
        """Algorithm 1 at one trigger check: estimators, trigger, eq. 43. ``position``: this
        vehicle's own estimate (the spread formation's separation rule uses it)."""
        self.own_position = position
        self._advance_all([self.own, *self.others.values()], t)
        heartbeat = self.gains.heartbeat_s
        broadcast = (
            self._force
            or self.continuous
            or self.triggered(t, gamma)
            or (heartbeat is not None and t - self._last_broadcast >= heartbeat)
        )
        if broadcast:
            self._force = False
            self.own = _Estimate(float(gamma), t)
            self.broadcasts += 1
            self._last_broadcast = t
        active = self.active_neighbours(t)
        if self.perimeter is not None:
            return self._perimeter_step(t, gamma, gamma_dot, active, broadcast)
        e = sum(w * (gamma - self.others[j].value) for j, w in active.items())
        e_dot = self._e_dot(gamma_dot, active, [self.others[j].value for j in active])
        k, v_max = self.gains.k_eps, self.gains.max_correction_mps
        if v_max is None:
            v_coord, v_coord_dot = -k * e, -k * e_dot
        else:
            s = max(float(self.tangent_norm(gamma)), 1e-9)
            x = k * s * e / v_max
            v_coord = -(v_max / s) * math.tanh(x)
            v_coord_dot = -k * e_dot / math.cosh(min(abs(x), 350.0)) ** 2
        self.v_coord = v_coord
        return CoordinationOutput(broadcast, float(gamma), v_coord, v_coord_dot)

    def _e_dot(self, gamma_dot: float, active: Mapping[str, float], values: list[float]) -> float:
        """``sum_j a_ij (gamma_dot_i - v_L(gamma_j_hat))``: eq. 43's derivative, the
        neighbours' estimates moving at the speed profile (eq. 44)."""
        if not active:
            return 0.0
        speeds = self._speeds(np.array(values))
        pairs = zip(active.values(), speeds.tolist(), strict=True)
        return float(sum(w * (gamma_dot - v) for w, v in pairs))

    def gammas_behind(self, gamma: float, distances: list[float], step: float = 0.25) -> list:
        """The gammas ``distances`` metres of the common reference behind ``gamma``, in one
        walk back (midpoint rule in steps of ``step``; before the path's start its ``|C'|``
        there carries on)."""
        g = float(gamma)
        left = [float(m) for m in distances]
        out = [g] * len(left)
        pending = [i for i, m in enumerate(left) if m > 0.0]
        while pending:
            norm = max(float(self.reference_norm(g - 0.5 * step)), 1e-6)
            still = []
            for i in pending:
                if norm * step >= left[i]:
                    out[i] = g - left[i] / norm
                else:
                    left[i] -= norm * step
                    still.append(i)
            pending, g = still, g - step
        return out

    def _perimeter_step(
        self, t: float, gamma: float, gamma_dot: float, active: Mapping[str, float], broadcast
    ) -> CoordinationOutput:
        """Eq. 43 with the slots' offsets, wrapped; then the separation rule."""
        per = self.perimeter
        assert per is not None
        n = per.period
        gammas = {j: self.others[j].value for j in active}
        gammas[self.name] = gamma
        s = max(float(self.tangent_norm(gamma)), 1e-9)
        self.offsets = off = slot_offsets(self.name, gammas, per, self.gammas_behind)
        mine = gamma - off.get(self.name, 0.0)
        e = sum(w * wrapped(mine - (gammas[j] - off.get(j, 0.0)), n) for j, w in active.items())
        e_dot = self._e_dot(gamma_dot, active, [gammas[j] for j in active])
        k, v_max = self.gains.k_eps, self.gains.max_correction_mps or math.inf
        x = k * s * e / v_max
        v_coord = -(v_max / s) * math.tanh(x) if math.isfinite(v_max) else -k * e
        v_coord_dot = -k * e_dot / math.cosh(min(abs(x), 350.0)) ** 2
        v_l = float(self.speed_profile(gamma)[0])
        # the one behind yields: slow down within twice the minimum separation of the next
        if per.closed:
            ahead = [(gammas[j] - gamma) % n for j in gammas if j != self.name]
        else:  # the next one up the line, even when it is behind (then: stop until it passes)
            line = [j for j in per.order if j in gammas]
            rank = line.index(self.name) if self.name in line else 0
            ahead = [gammas[line[rank - 1]] - gamma] if rank > 0 else []
        self.gap_ahead_m = gap = min(ahead) * s if ahead else math.inf
        d, stop = per.min_separation_m, per.min_separation_m + per.margin_m
        self.closest_m = near = self._nearest_ahead_m(gammas, gamma)
        gap = min(gap, near)  # by path, and by where the ones ahead say they are
        cap = v_l * min(max((gap - stop) / d, 0.0), 1.0) if gap < stop + d else math.inf
        total = min(max(v_l + v_coord, 0.0), cap)  # never backwards
        if total != v_l + v_coord:
            v_coord, v_coord_dot = total - v_l, 0.0
        self.v_coord = v_coord
        return CoordinationOutput(broadcast, float(gamma), v_coord, v_coord_dot)

    def _nearest_ahead_m(self, gammas: Mapping[str, float], gamma: float) -> float:
        """The distance to the nearest neighbour with the right of way (ahead on the closed
        path, up the line on an open one) by the positions reported, each carried along the
        reference by the gamma its estimator has advanced since [m]; inf if none is known.
        A vessel still converging to its path after the switch can be metres from one that is
        7 m of path ahead (encircle-team, deploy follow: 0.70 m), which gammas alone miss."""
        per, own = self.perimeter, self.own_position
        if per is None or own is None or not all(math.isfinite(c) for c in own):
            return math.inf
        if per.closed:
            ahead = [
                j for j in gammas if j != self.name and wrapped(gammas[j] - gamma, per.period) > 0
            ]
        else:
            line = [j for j in per.order if j in gammas]
            rank = line.index(self.name) if self.name in line else 0
            ahead = line[:rank]
        known = [self.positions[j] + (gammas[j],) for j in ahead if j in self.positions]
        if not known:
            return math.inf
        rows = np.array(known)  # east, north, gamma sent, gamma now
        xy = rows[:, :2]
        if self.position_at is not None:  # all the carried points in one path evaluation
            k = len(known)
            points = np.asarray(self.position_at(np.concatenate((rows[:, 2], rows[:, 3]))))
            xy = xy + points[k:, :2] - points[:k, :2]
        return float(np.min(np.hypot(xy[:, 0] - own[0], xy[:, 1] - own[1])))
