"""Dispersant laid along the spill's boundary (issue 17): the world's account of it.

The boundary carries material points (one every ``spacing_m`` at the start), moved with the
spill's drift and kept on the true edge as it spreads and deforms (each is moved with the
water, then put back on the nearest point of the edge). A vessel within ``band_m`` of the edge
sprays, at ``flow_lpm``, a swath ``swath_m`` wide centred on its track: the edge points within
``swath_m / 2`` of the vessel are sprayed (a crease narrower than the vessels' offset, which
their path bridges, is sprayed as far as the swath reaches into it). What is measured: the
share of the perimeter sprayed (by arc length), the first time at least ``full_share`` of it
has been (the "full coverage": a crease the swath cannot reach would otherwise hold it back
for ever; the largest unsprayed stretch says what is left), and the dispersant used. World
truth: nothing onboard reads it.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from pydantic import Field
from scipy.spatial import cKDTree

from encircle.schema import Settings
from encircle.world.boundary_spill import resample


class DispersantConfig(Settings):
    """``mission.dispersant``: the vessels' spraying (off by default)."""

    enabled: bool = Field(False, description="model the vessels spraying along the boundary")
    swath_m: float = Field(
        14.0, gt=0, le=100, description="width of the swath sprayed, centred on the track [m]"
    )
    band_m: float = Field(
        8.0, gt=0, le=100, description="a vessel sprays within this distance of the edge [m]"
    )
    flow_lpm: float = Field(20.0, ge=0, description="flow while spraying [litres per minute]")
    spacing_m: float = Field(1.0, gt=0, le=20, description="edge material points every [m]")
    full_share: float = Field(
        0.99, gt=0, le=1, description="share of the perimeter sprayed that counts as full"
    )
    snapshot_s: float = Field(
        5.0, gt=0, description="the sprayed state is kept this often for the animation [s]"
    )


class SprayTracker:
    def __init__(self, config: DispersantConfig, ring: np.ndarray) -> None:
        self.config = config
        self.points = resample(np.asarray(ring, dtype=float), config.spacing_m)
        self.last_sprayed = np.full(len(self.points), -math.inf)
        self.first_full_s: float | None = None
        self.litres = 0.0
        self.history: list[tuple[float, float]] = []  # (t, share of the perimeter sprayed)
        #: (t, edge points, sprayed yet) every ``snapshot_s``, for the animation
        self.snapshots: list[tuple[float, np.ndarray, np.ndarray]] = []
        self._weights = np.full(len(self.points), 1.0 / len(self.points))
        self._order = np.arange(len(self.points))
        self._ring: tuple[np.ndarray, cKDTree] | None = None
        self.length_m = float(shapely.LinearRing(self.points).length)

    def move(self, velocity: np.ndarray, dt: float, ring: np.ndarray) -> None:
        """Carry the points with the water (``velocity`` per point [m/s]) and put them back
        on the edge ``ring`` (its nearest vertex: the spill model keeps them ``resolution_m``
        apart); the arc-length weights follow."""
        ring = np.asarray(ring, dtype=float)
        moved = self.points + dt * np.asarray(velocity, dtype=float)
        _, k = cKDTree(ring).query(moved)
        self.points = ring[k]
        steps = np.hypot(*np.diff(np.vstack((ring, ring[:1])), axis=0).T)
        s = np.concatenate(([0.0], np.cumsum(steps)))[k]
        length = float(steps.sum())
        order = np.argsort(s, kind="stable")
        ss = s[order]
        gaps = np.diff(np.concatenate((ss, [ss[0] + length])))
        w = np.empty_like(s)
        w[order] = 0.5 * (gaps + np.roll(gaps, 1))  # half the gap to each neighbour
        self._weights = w / max(float(w.sum()), 1e-12)
        self._order = order
        self.length_m = length
        self._ring = (ring, cKDTree(ring))

    def spray(self, t: float, dt: float, vessels: list[tuple[float, float]], ring) -> None:
        """Vessels at these positions for ``dt`` seconds up to ``t`` (on the edge ``ring``)."""
        cfg = self.config
        if self._ring is None or self._ring[0] is not ring:
            self._ring = (np.asarray(ring, dtype=float), cKDTree(ring))
        _, tree = self._ring
        for xy in vessels:
            d, _ = tree.query(xy)
            if d > cfg.band_m:
                continue
            near = np.hypot(*(self.points - np.asarray(xy)).T) <= 0.5 * cfg.swath_m
            self.last_sprayed[near] = t
            self.litres += cfg.flow_lpm / 60.0 * dt
        share = self.sprayed_share()
        if self.first_full_s is None and share >= cfg.full_share - 1e-12:
            self.first_full_s = t
        if not self.history or t - self.history[-1][0] >= 1.0:
            self.history.append((t, share))
        if not self.snapshots or t - self.snapshots[-1][0] >= cfg.snapshot_s:
            self.snapshots.append((t, self.points.copy(), np.isfinite(self.last_sprayed)))

    def sprayed_share(self) -> float:
        return float(self._weights[np.isfinite(self.last_sprayed)].sum())

    def largest_unsprayed_m(self) -> float:
        """The longest run of unsprayed edge [m] (round the ring)."""
        length = self.length_m
        unsprayed = ~np.isfinite(self.last_sprayed[self._order])
        if unsprayed.all():
            return length
        w = self._weights[self._order] * length
        k = int(np.argmin(unsprayed))  # start the scan at a sprayed point
        best = run = 0.0
        for u, wi in zip(np.roll(unsprayed, -k), np.roll(w, -k), strict=True):
            run = run + wi if u else 0.0
            best = max(best, run)
        return best
