"""The encircling mission split between the world and the drone's process: camera frames to the
drone (``rt/<drone>/camera``, ``encircle_msgs/msg/CameraFrame``) and its planner's answer to
the world (``rt/<drone>/plan``, ``PlanReport``).

The world takes each frame as in one process (the camera sees from the true pose) and reads the
drone's AHRS for the frame's stamp (a sensor: the world reads every sensor); the drone's
process detects, plans with its own navigation's position and that attitude reading, follows
and shares the path (``BoundaryFollower``, unchanged). The world keeps the records from the
drone's reports through :class:`ReportedPlanner`, which stands where the follower stands in
one process: first sight, lost episodes, the planner's spline, and the drone's path for the
world's copy of the drone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from encircle.errors import MessageError
from encircle.geometry.paths import BSplinePath
from encircle.missions.boundary_follower import PlanOutcome
from encircle.perception.detection import Detection
from encircle.planning.growing import GrowingSpline
from encircle.planning.planner import PlanResult
from encircle.transport.ros_types import PACKAGE, checked_decode, header, typestore

FRAME = f"{PACKAGE}/msg/CameraFrame"
PLAN = f"{PACKAGE}/msg/PlanReport"
MAX_FRAME_BYTES = 16 << 20  # a 1920 x 1080 bgr8 image is 6.2 MB
MAX_PLAN_BYTES = 4 << 20
MAX_IMAGE_SIDE = 8192


def _xy(values: Any, what: str, ros_type: str) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.size % 2 or not np.all(np.isfinite(a)):
        raise MessageError(f"{ros_type}: {what} must be finite (x, y) pairs")
    return a.reshape(-1, 2).copy()


# -- the frame ----------------------------------------------------------------------------
@dataclass
class Frame:
    tick: int
    seq: int
    taken: float
    late: bool
    stamp: float
    attitude: tuple[float, float, float]
    content: np.ndarray | Detection  # the image, or the geometric detection


def encode_frame(f: Frame) -> bytes:
    store = typestore()
    image_type = store.types["sensor_msgs/msg/Image"]
    content = f.content
    fields: dict[str, Any] = {
        "header": header(store, f.taken),
        "tick": int(f.tick),
        "seq": int(f.seq),
        "taken": float(f.taken),
        "late": bool(f.late),
        "stamp": float(f.stamp),
        "attitude": np.asarray(f.attitude, dtype=np.float64),
        "region_area_px": 0,
        "regions": 0,
        "region_centroid": np.zeros(0),
        "pixels": np.zeros(0),
    }
    if isinstance(content, np.ndarray):
        img = np.ascontiguousarray(content, dtype=np.uint8)
        channels = 1 if img.ndim == 2 else img.shape[2]
        fields["image"] = image_type(
            header=header(store, f.taken),
            height=img.shape[0],
            width=img.shape[1],
            encoding="bgr8" if channels == 3 else "mono8",
            is_bigendian=0,
            step=img.shape[1] * channels,
            data=img.reshape(-1),
        )
        fields["geometric"] = False
    else:
        fields["image"] = image_type(
            header=header(store, f.taken),
            height=0,
            width=0,
            encoding="",
            is_bigendian=0,
            step=0,
            data=np.zeros(0, dtype=np.uint8),
        )
        fields["geometric"] = True
        fields["pixels"] = np.asarray(content.pixels, dtype=np.float64).reshape(-1)
        if content.region_centroid is not None:
            fields["region_centroid"] = np.asarray(content.region_centroid, dtype=np.float64)
        fields["region_area_px"] = int(content.region_area_px)
        fields["regions"] = int(content.regions)
    return bytes(store.serialize_cdr(store.types[FRAME](**fields), FRAME))


def decode_frame(data: bytes) -> Frame:
    msg = checked_decode(FRAME, data, MAX_FRAME_BYTES)
    numbers = [msg.taken, msg.stamp, *msg.attitude]
    if not all(math.isfinite(v) for v in numbers):
        raise MessageError(f"{FRAME}: times and attitude must be finite")
    content: np.ndarray | Detection
    if msg.geometric:
        centroid = np.asarray(msg.region_centroid, dtype=float)
        if centroid.size not in (0, 2) or not np.all(np.isfinite(centroid)):
            raise MessageError(f"{FRAME}: region_centroid must be empty or one finite pixel")
        content = Detection(
            _xy(msg.pixels, "pixels", FRAME),
            centroid.copy() if centroid.size else None,
            int(msg.region_area_px),
            int(msg.regions),
        )
    else:
        im = msg.image
        channels = {"bgr8": 3, "mono8": 1}.get(im.encoding)
        if channels is None:
            raise MessageError(f"{FRAME}: image encoding {im.encoding!r}, expected bgr8 or mono8")
        h, w = int(im.height), int(im.width)
        if not (0 < h <= MAX_IMAGE_SIDE and 0 < w <= MAX_IMAGE_SIDE) or im.step != w * channels:
            raise MessageError(f"{FRAME}: image of {w} x {h} with step {im.step}")
        if len(im.data) != h * w * channels:
            raise MessageError(
                f"{FRAME}: image data of {len(im.data)} bytes, not {h * w * channels}"
            )
        shape = (h, w) if channels == 1 else (h, w, channels)
        content = np.asarray(im.data, dtype=np.uint8).reshape(shape).copy()
    attitude = (float(msg.attitude[0]), float(msg.attitude[1]), float(msg.attitude[2]))
    return Frame(
        int(msg.tick), int(msg.seq), float(msg.taken), msg.late, float(msg.stamp), attitude, content
    )


# -- the plan report ----------------------------------------------------------------------
@dataclass
class Plan:
    """What the world's records need of one handled frame (see PlanReport.msg)."""

    tick: int
    seq: int
    outcome: PlanOutcome
    rebase: tuple[float, float, float] | None
    spline: GrowingSpline | None
    first_sight: float | None
    lost_since: float | None
    lost_episodes: list[tuple[float, float]] = field(default_factory=list)
    continuations: int = 0
    area_offset: np.ndarray = field(default_factory=lambda: np.zeros(2))


def encode_plan(tick: int, seq: int, t: float, outcome: PlanOutcome, follower: Any) -> bytes:
    """The report of ``outcome`` (the frame handled at ``t``), with the follower's state
    after it (a ``BoundaryFollower``)."""
    store = typestore()
    r = outcome.result
    spline = follower.planner.spline
    rebase: tuple[float, ...] = ()
    if r.updated and outcome.first:
        rebase = follower.drone.rebases[-1]
    lost = [v for ep in follower.lost_episodes for v in ep]

    def flat(a: Any) -> np.ndarray:
        return np.asarray(a, dtype=np.float64).reshape(-1)

    fields: dict[str, Any] = {
        "header": header(store, t),
        "tick": int(tick),
        "seq": int(seq),
        "updated": r.updated,
        "reason": str(r.reason),
        "kind": outcome.kind,
        "first": bool(outcome.first),
        "detection_ms": float(outcome.detection_ms),
        "planner_ms": float(outcome.planner_ms),
        "fit_rms_m": float(r.fit_rms_m),
        "points": flat(r.points),
        "ordered": flat(r.ordered),
        "seen_span": np.asarray(r.seen_span, dtype=np.float64),
        "pixels": flat(outcome.detection.pixels),
        "path_points": flat(r.path.control_points) if r.path is not None else np.zeros(0),
        "path_gamma_offset": int(r.path.gamma_offset) if r.path is not None else 0,
        "rebase": np.asarray(rebase, dtype=np.float64),
        "spline_points": flat(spline.control_points) if spline is not None else np.zeros(0),
        "spline_gamma_offset": int(spline.gamma_offset) if spline is not None else 0,
        "first_sight": math.nan if follower.first_sight_t is None else follower.first_sight_t,
        "lost_since": math.nan if follower.lost_since is None else follower.lost_since,
        "lost_episodes": np.asarray(lost, dtype=np.float64),
        "continuations": int(follower.continuations),
        "area_offset": np.zeros(2) if follower.area is None else flat(follower.area.offset),
        "altitude_target": math.nan
        if outcome.altitude_target is None
        else float(outcome.altitude_target),
        "boundary_refused": str(outcome.boundary_refused),
        "gimbal_tilt_deg": math.nan
        if outcome.gimbal_tilt_deg is None
        else float(outcome.gimbal_tilt_deg),
    }
    return bytes(store.serialize_cdr(store.types[PLAN](**fields), PLAN))


def _time(value: float, what: str) -> float | None:
    """A time (or another number) that may be NaN for "none", but not infinite."""
    if math.isnan(value):
        return None
    if not math.isfinite(value):
        raise MessageError(f"{PLAN}: {what} is not finite")
    return float(value)


def _control(values: Any, what: str) -> np.ndarray:
    """A cubic B-spline's control points: at least 4 finite (x, y) pairs."""
    points = _xy(values, what, PLAN)
    if len(points) < 4:
        raise MessageError(f"{PLAN}: {what} needs at least 4 control points, got {len(points)}")
    return points


def decode_plan(data: bytes) -> Plan:
    msg = checked_decode(PLAN, data, MAX_PLAN_BYTES)
    if msg.kind not in ("boundary", "approach", "search"):
        raise MessageError(f"{PLAN}: kind {msg.kind!r}, expected boundary, approach or search")
    path = None
    if msg.updated:
        path = BSplinePath(_control(msg.path_points, "path_points"), int(msg.path_gamma_offset))
    spline = None
    if len(msg.spline_points):
        points = _control(msg.spline_points, "spline_points")
        spline = GrowingSpline(points, int(msg.spline_gamma_offset))
    rebase = None
    if len(msg.rebase):
        if len(msg.rebase) != 3 or not np.all(np.isfinite(msg.rebase)):
            raise MessageError(f"{PLAN}: rebase must be three finite numbers or empty")
        rebase = (float(msg.rebase[0]), float(msg.rebase[1]), float(msg.rebase[2]))
    if any(math.isinf(v) for v in (msg.fit_rms_m, *msg.seen_span)):
        raise MessageError(f"{PLAN}: fit_rms_m and seen_span must be finite (or NaN: none)")
    span = (float(msg.seen_span[0]), float(msg.seen_span[1]))
    result = PlanResult(
        path,
        str(msg.reason),
        points=_xy(msg.points, "points", PLAN),
        ordered=_xy(msg.ordered, "ordered", PLAN),
        fit_rms_m=float(msg.fit_rms_m),
        seen_span=span,
    )
    detection = Detection(_xy(msg.pixels, "pixels", PLAN), None, 0)
    timings = (float(msg.detection_ms), float(msg.planner_ms))
    if not all(math.isfinite(v) and v >= 0 for v in timings):
        raise MessageError(f"{PLAN}: timings must be finite and not negative")
    altitude = _time(msg.altitude_target, "altitude_target")
    tilt = _time(msg.gimbal_tilt_deg, "gimbal_tilt_deg")
    if tilt is not None and not -90.0 <= tilt <= 0.0:
        raise MessageError(f"{PLAN}: gimbal_tilt_deg {tilt:g}, expected -90 to 0")
    outcome = PlanOutcome(
        detection, result, bool(msg.first), *timings, str(msg.kind), altitude, tilt
    )
    outcome.boundary_refused = str(msg.boundary_refused)
    lost = np.asarray(msg.lost_episodes, dtype=float)
    if lost.size % 2 or not np.all(np.isfinite(lost)):
        raise MessageError(f"{PLAN}: lost_episodes must be finite (start, end) pairs")
    return Plan(
        int(msg.tick),
        int(msg.seq),
        outcome,
        rebase,
        spline,
        _time(msg.first_sight, "first_sight"),
        _time(msg.lost_since, "lost_since"),
        [(float(a), float(b)) for a, b in lost.reshape(-1, 2)],
        int(msg.continuations),
        _xy(msg.area_offset, "area_offset", PLAN).reshape(2),
    )
