"""The run's log as MCAP with Foxglove schemas: open it in Foxglove or Lichtblick.

Channels: ``/tf`` (a frame per vehicle under ``world``), ``/<vehicle>/pose``, ``/<vehicle>/state``
(JSON: errors, gamma, speeds, estimates, coordination speed), ``/spill/boundary`` (the true
boundary as a scene entity), ``/planner/path`` (the planned path), ``/camera/image`` (JPEG) with
``/camera/detections`` (the detected boundary pixels as image annotations), and
``/coordination/broadcasts`` (JSON, one message per broadcast). The writer is closed by the
runner whatever happens, so an interrupted or failed run still leaves a valid file.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import foxglove
import numpy as np
from foxglove import channels as fc
from foxglove import messages as fm

from encircle.records import RECORD_FIELDS, RecordEvent, WorldSample

NS = 1_000_000_000


def _quaternion(roll: float, pitch: float, yaw: float) -> fm.Quaternion:
    """Z-Y-X Euler angles to a unit quaternion (x, y, z, w)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return fm.Quaternion(
        x=sr * cp * cy - cr * sp * sy,
        y=cr * sp * cy + sr * cp * sy,
        z=cr * cp * sy - sr * sp * cy,
        w=cr * cp * cy + sr * sp * sy,
    )


def _line_entity(
    entity_id: str, t: float, points: np.ndarray, rgba: tuple[float, ...], closed: bool
) -> fm.SceneUpdate:
    pts = [fm.Point3(x=float(x), y=float(y), z=0.0) for x, y in points]
    if closed and pts:
        pts.append(pts[0])
    line = fm.LinePrimitive(
        type=fm.LinePrimitiveLineType.LineStrip,
        thickness=0.3,
        scale_invariant=False,
        points=pts,
        color=fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
    )
    entity = fm.SceneEntity(timestamp=_stamp(t), frame_id="world", id=entity_id, lines=[line])
    return fm.SceneUpdate(entities=[entity])


def _stamp(t: float) -> fm.Timestamp:
    # from integer nanoseconds: rounding the fraction alone can carry a whole second away
    sec, nsec = divmod(round(t * NS), NS)
    return fm.Timestamp(sec=sec, nsec=nsec)


class McapLog:
    """A recorder: every :class:`RecordEvent` becomes messages on the channels above."""

    def __init__(
        self,
        path: str | Path,
        vehicles: list[str],
        image_every_s: float = 5.0,
        metadata: dict[str, str] | None = None,
    ) -> None:
        # written as PATH.partial and renamed to PATH when closed (also after an interruption):
        # a file under the final name is always a complete, indexed MCAP
        self.final_path = Path(path)
        self.partial_path = self.final_path.with_name(self.final_path.name + ".partial")
        self.context = foxglove.Context()
        self.writer = foxglove.open_mcap(
            str(self.partial_path), allow_overwrite=True, context=self.context
        )
        if metadata:
            self.writer.write_metadata("run", metadata)
        ctx = self.context
        self.tf = fc.FrameTransformsChannel("/tf", context=ctx)
        self.poses = {n: fc.PoseInFrameChannel(f"/{n}/pose", context=ctx) for n in vehicles}
        self.states = {n: foxglove.Channel(f"/{n}/state", context=ctx) for n in vehicles}
        self.broadcast_channel = foxglove.Channel("/coordination/broadcasts", context=ctx)
        self.boundary = fc.SceneUpdateChannel("/spill/boundary", context=ctx)
        self.path = fc.SceneUpdateChannel("/planner/path", context=ctx)
        self.image = fc.CompressedImageChannel("/camera/image", context=ctx)
        self.detections = fc.ImageAnnotationsChannel("/camera/detections", context=ctx)
        self.image_every_s = image_every_s
        self._last_image_t = -math.inf
        self._boundary_version = -1
        self._path_version = -1
        self.messages = 0

    def on_record(self, event: RecordEvent) -> None:
        t = event.t
        ns = round(t * NS)
        transforms = []
        for v in event.vehicles:
            pos, q = v.position, _quaternion(*v.attitude)
            v3 = fm.Vector3(x=float(pos[0]), y=float(pos[1]), z=float(pos[2]))
            transforms.append(
                fm.FrameTransform(
                    timestamp=_stamp(t),
                    parent_frame_id="world",
                    child_frame_id=v.name,
                    translation=v3,
                    rotation=q,
                )
            )
            pose = fm.Pose(position=v3, orientation=q)
            self.poses[v.name].log(
                fm.PoseInFrame(timestamp=_stamp(t), frame_id="world", pose=pose), log_time=ns
            )
            self.states[v.name].log(
                {k: float(x) for k, x in zip(RECORD_FIELDS, v.row, strict=True)}, log_time=ns
            )
            self.messages += 2
        self.tf.log(fm.FrameTransforms(transforms=transforms), log_time=ns)
        self.messages += 1
        for name, tb in event.broadcasts:
            self.broadcast_channel.log({"vehicle": name, "t": tb}, log_time=ns)
            self.messages += 1
        if event.world is not None:
            self._log_world(event.world, t, ns)

    def _log_world(self, world: WorldSample, t: float, ns: int) -> None:
        if world.boundary_version != self._boundary_version and len(world.boundary):
            self.boundary.log(
                _line_entity("true_boundary", t, world.boundary, (0.2, 0.2, 0.2, 1.0), True),
                log_time=ns,
            )
            self._boundary_version = world.boundary_version
            self.messages += 1
        if world.path is not None and world.path_version != self._path_version:
            self.path.log(
                _line_entity("planned_path", t, world.path, (0.9, 0.1, 0.1, 1.0), False),
                log_time=ns,
            )
            self._path_version = world.path_version
            self.messages += 1
        frame = world.frame
        if frame is not None and t - self._last_image_t >= self.image_every_s:
            ok, jpeg = cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, 80])
            if ok:
                self.image.log(
                    fm.CompressedImage(
                        timestamp=_stamp(frame.t),
                        frame_id="camera",
                        data=jpeg.tobytes(),
                        format="jpeg",
                    ),
                    log_time=ns,
                )
                pts = [fm.Point2(x=float(x), y=float(y)) for x, y in frame.pixels[::4]]
                ann = fm.PointsAnnotation(
                    timestamp=_stamp(frame.t),
                    type=fm.PointsAnnotationType.Points,
                    points=pts,
                    outline_color=fm.Color(r=1, g=1, b=0, a=1),
                    thickness=2.0,
                )
                self.detections.log(fm.ImageAnnotations(points=[ann]), log_time=ns)
                self.messages += 2
                self._last_image_t = t

    def close(self) -> None:
        self.writer.close()
        self.partial_path.replace(self.final_path)
