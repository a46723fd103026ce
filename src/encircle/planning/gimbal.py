"""The camera's tilt chosen from what it sees (issue 16: keeping the boundary in view).

The paper's camera is fixed, pitched -45 deg: it sees the sea from about ``0.23 h`` to ``4.4 h``
ahead of the drone and nothing beside or behind it. Where a fixed 30 m altitude loses the edge
at a tight bend, the drone is over the edge (within a metre of it) with the edge turned beside
or behind it and the whole view ahead red (docs/results.md, session 12): climbing moves that
blind zone further out, so altitude alone cannot bring such an edge back. A tilt joint on the
mount (a one-axis gimbal, as survey drones carry) can: looking straight down, the camera sees
``+-0.63 h`` about the point under it along track and ``+-0.84 h`` across (the paper's 640 x 480
pinhole, 80 deg of horizontal field of view).

:class:`GimbalGovernor` decides once a frame, onboard, from the frame's boundary points (as the
planner placed them; never the truth), after first sight:

* the boundary is out of view (no boundary pixel in the frame): tilt one ``step_deg`` further
  down, to ``max_tilt_deg`` below the mount's pitch at most;
* the part of the boundary in view that the camera would still see one step further up
  (its points projected into that view) has had a ground extent of at least ``min_visible_m``
  for ``hold_s``: tilt one step back up (towards the mount's pitch, whose view ahead the
  planner's look-ahead wants);
* the boundary has been lost (the follower's declaration) for ``search_after_s`` and is
  out of view: back to the mount's pitch (``when_lost: ahead``). A camera looking ahead sees
  far more sea than one looking down (two corpus missions lost far from the spill spent
  1.4x and 1.7x as long out of view with the camera held down), but nothing under the
  drone: from 61 m, 0.23 h = 14 m ahead and beyond, and on 001-inlet-131m seed 2 the drone
  flew along the edge 0-8 m from it for 57 s without a boundary pixel. With ``when_lost:
  sweep`` the tilt sweeps instead, from the mount's pitch one step further down each frame
  to ``max_tilt_deg`` and back: on 36 missions with tight features it cut the time out of
  view from 74 to 19 s and the time lost from 980 to 927 s, once a lost drone joined the
  edge such a frame shows beside or behind it (``BoundaryFollower._approach``; before, the
  planner refused those frames and the time lost rose to 1275 s; docs/results.md, session
  21);
* otherwise hold.

The tilt a frame was taken with is the gimbal's own reading (its encoder), which the pose
given to the planner carries (``CameraPose.gimbal_tilt_deg``). A small gimbal slews tens of
degrees in a fraction of the frame period (e.g. 90 deg/s and more), so a new tilt is taken to
hold from the decision on.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np
from pydantic import Field

from encircle.perception.camera import Camera, CameraPose
from encircle.planning.altitude import ground_extent
from encircle.planning.pointcloud import finite_points
from encircle.schema import Settings


class GimbalConfig(Settings):
    """The camera's tilt joint (``vehicles.<drone>.camera.gimbal``)."""

    mode: Literal["fixed", "tilt"] = Field(
        "fixed",
        description="fixed: the mount's pitch throughout (the paper); tilt: tilted down when "
        "the boundary leaves the view, back up once it is well in view (issue 16)",
    )
    max_tilt_deg: float = Field(
        45.0,
        gt=0,
        le=90,
        description="the most the camera tilts below the mount's pitch [deg] (45 on the paper's "
        "-45 deg mount: straight down)",
    )
    step_deg: float = Field(15.0, gt=0, le=90, description="change of tilt per decision [deg]")
    min_visible_m: float = Field(
        20.0,
        gt=0,
        le=1000,
        description="boundary in view at least this long (its ground extent) [m], for hold_s, "
        "before tilting back up",
    )
    hold_s: float = Field(
        5.0, ge=0, le=600, description="the boundary well in view this long before tilting up [s]"
    )
    search_after_s: float = Field(
        20.0,
        gt=0,
        le=3600,
        description="the boundary lost this long and out of view: the camera does as "
        "when_lost says [s]",
    )
    stabilized: bool = Field(
        False,
        description="a two-axis stabilised mount: the camera holds its pitch (and the tilt) "
        "against the horizon and its roll level, whatever the drone's own roll and pitch "
        "(which wind and turns give it); the planner takes the camera as level, off by "
        "level_error_deg. false: fixed to the body (the paper)",
    )
    level_error_deg: float = Field(
        0.1,
        ge=0,
        le=10,
        description="a stabilised camera's roll and pitch off the level [deg], each a fresh "
        "normal draw per frame (small survey gimbals quote +-0.01-0.05 deg of jitter; 0.1 "
        "leaves room for the error of the gimbal's own level reference)",
    )
    when_lost: Literal["ahead", "sweep"] = Field(
        "ahead",
        description="lost for search_after_s: ahead (back to the mount's pitch, whose view "
        "ahead searches more sea) or sweep (from the mount's pitch down to max_tilt_deg, a "
        "step a frame, and back: sees the sea under the drone too; on 36 tight missions "
        "out of view 74 -> 19 s and lost 980 -> 927 s, docs/results.md session 21)",
    )


class GimbalGovernor:
    """Chooses the camera's tilt once a frame (see the module's docstring)."""

    def __init__(self, config: GimbalConfig, camera: Camera) -> None:
        self.config = config
        self.camera = camera  # the calibrated camera
        self.tilt_deg = 0.0
        self._in_view_since: float | None = None

    @property
    def active(self) -> bool:
        return self.config.mode == "tilt"

    def decide(
        self,
        t: float,
        in_view: bool,
        points: np.ndarray,
        pose: CameraPose,
        lost_since: float | None = None,
    ) -> float:
        """The new tilt [deg] from whether the frame showed any boundary pixel, the boundary
        points ``(N, 2)`` the planner placed on the sea from it (none when it did not place
        them, e.g. a frame too soon after the last re-plan: then hold), the pose it placed
        them from (with the tilt the frame was taken with) and since when the boundary has
        been lost (None: it is not)."""
        cfg = self.config
        if not in_view:
            self._in_view_since = None
            if lost_since is not None and t - lost_since >= cfg.search_after_s:
                down = self.tilt_deg - cfg.step_deg
                sweep = cfg.when_lost == "sweep" and down >= -cfg.max_tilt_deg - 1e-9
                self.tilt_deg = down if sweep else 0.0
                return self.tilt_deg
            self.tilt_deg = max(self.tilt_deg - cfg.step_deg, -cfg.max_tilt_deg)
            return self.tilt_deg
        pts = finite_points(points)
        if len(pts) < 2:
            return self.tilt_deg
        up = min(self.tilt_deg + cfg.step_deg, 0.0)
        if self.tilt_deg >= 0.0 or self._kept(pts, pose, up) < cfg.min_visible_m:
            self._in_view_since = None
            return self.tilt_deg
        if self._in_view_since is None:
            self._in_view_since = t
        if t - self._in_view_since >= cfg.hold_s:
            self._in_view_since = t  # one step, then in view for hold_s again
            self.tilt_deg = up
        return self.tilt_deg

    def _kept(self, points: np.ndarray, pose: CameraPose, tilt_deg: float) -> float:
        """The ground extent [m] of the part of ``points`` a frame from ``pose`` would still
        see at ``tilt_deg``: tilted back up at once when the boundary is merely in view, the
        camera lost an edge that ran under the drone again and again (a 7 s cycle on a 431 m
        crescent from 60 m)."""
        moved = replace(pose, gimbal_tilt_deg=tilt_deg)
        pix, front = self.camera.world_to_pixel(
            np.column_stack((points, np.zeros(len(points)))), moved
        )
        seen = points[front & self.camera.in_image(pix)]
        return ground_extent(seen) if len(seen) >= 2 else 0.0
