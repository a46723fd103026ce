"""The run's log as MCAP with Foxglove schemas: open it in Foxglove or Lichtblick.

Channels: ``/tf`` (a frame per vehicle under ``world``, and ``camera`` under the drone from its
mount, eq. 50), ``/<vehicle>/pose``, ``/<vehicle>/state`` (JSON with a named schema: each field's
type, unit and meaning), ``/<vehicle>/reference`` (the path the vehicle follows, as a scene
entity, whenever it changes), ``/spill/boundary`` (the true boundary), ``/planner/path`` (the
planned path), ``/camera/image`` (JPEG) with ``/camera/detections`` (the detected boundary
pixels) and ``/camera/calibration`` (eq. 49, stamped like the images), and
``/coordination/broadcasts`` (JSON, one message per broadcast). With a geographic origin:
``/<vehicle>/location`` (``foxglove.LocationFix``) and ``/spill/geojson`` (the true boundary as
a GeoJSON polygon, for the Map panel). A metadata record ``run`` holds the run id, the scenario,
its seed and the package version. The writer is closed by the runner whatever happens, so an
interrupted or failed run still leaves a valid file.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import foxglove
import numpy as np
import shapely
from foxglove import channels as fc
from foxglove import messages as fm
from scipy.spatial.transform import Rotation

from encircle.io.outline import enu_to_lonlat
from encircle.perception.camera import Intrinsics, Mount
from encircle.records import RECORD_DESCRIPTIONS, RECORD_FIELDS, RecordEvent, WorldSample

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


#: the logged lines keep every point that bends them by more than this [m]: a 0.25 m raster's
#: contour and a smooth spline lose nothing a viewer can see, and most of their points
LINE_TOLERANCE_M = 0.02


def _thinned(points: np.ndarray) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if len(pts) < 3 or not np.all(np.isfinite(pts)):
        return pts
    return np.asarray(shapely.LineString(pts).simplify(LINE_TOLERANCE_M).coords)


def _line_entity(
    entity_id: str,
    t: float,
    points: np.ndarray,
    rgba: tuple[float, ...],
    closed: bool,
    offset_ns: int = 0,
) -> fm.SceneUpdate:
    pts = [fm.Point3(x=float(x), y=float(y), z=0.0) for x, y in _thinned(points)]
    if closed and pts:
        pts.append(pts[0])
    line = fm.LinePrimitive(
        type=fm.LinePrimitiveLineType.LineStrip,
        thickness=0.3,
        scale_invariant=False,
        points=pts,
        color=fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
    )
    entity = fm.SceneEntity(
        timestamp=_stamp(t, offset_ns), frame_id="world", id=entity_id, lines=[line]
    )
    return fm.SceneUpdate(entities=[entity])


def _stamp(t: float, offset_ns: int = 0) -> fm.Timestamp:
    # from integer nanoseconds: rounding the fraction alone can carry a whole second away
    sec, nsec = divmod(round(t * NS) + offset_ns, NS)
    return fm.Timestamp(sec=sec, nsec=nsec)


def _json_schema(name: str, title: str, properties: dict[str, tuple[str, str]]) -> foxglove.Schema:
    """A named JSON schema: every field with its type and (unit in) description."""
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": {k: {"type": t, "description": d} for k, (t, d) in properties.items()},
        "required": list(properties),
    }
    return foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(schema).encode())


STATE_SCHEMA = _json_schema(
    "encircle.VehicleState",
    "one vehicle at a record tick (the CSV columns)",
    {k: ("number", RECORD_DESCRIPTIONS[k]) for k in RECORD_FIELDS},
)
BROADCAST_SCHEMA = _json_schema(
    "encircle.Broadcast",
    "one event-triggered broadcast of a vehicle's path parameter (Algorithm 1)",
    {"vehicle": ("string", "the vehicle that broadcast"), "t": ("number", "send time [s]")},
)


@dataclass(frozen=True)
class CameraModel:
    """What the log needs of the drone's camera: its vehicle, intrinsics, mount and lens
    (``[k1, k2, p1, p2, k3]``, the calibrated distortion; zeros for a pinhole)."""

    vehicle: str
    intrinsics: Intrinsics
    mount: Mount
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)


def _path_points(path: Any, n: int = 400) -> np.ndarray:
    lo, hi = float(path.gamma_min), float(path.gamma_max)
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return np.zeros((0, 2))
    pts = np.asarray(path.position(np.linspace(lo, hi, n)), dtype=float)[:, :2]
    return pts[np.isfinite(pts).all(axis=1)]


class McapLog:
    """A recorder: every :class:`RecordEvent` becomes messages on the channels above."""

    def __init__(
        self,
        path: str | Path,
        vehicles: list[str],
        image_every_s: float = 5.0,
        metadata: dict[str, str] | None = None,
        camera: CameraModel | None = None,
        origin: tuple[float, float] | None = None,
        time_offset_ns: int = 0,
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
        self.states = {
            n: foxglove.Channel(
                f"/{n}/state", schema=STATE_SCHEMA, message_encoding="json", context=ctx
            )
            for n in vehicles
        }
        self.references = {
            n: fc.SceneUpdateChannel(f"/{n}/reference", context=ctx) for n in vehicles
        }
        self.broadcast_channel = foxglove.Channel(
            "/coordination/broadcasts",
            schema=BROADCAST_SCHEMA,
            message_encoding="json",
            context=ctx,
        )
        self.boundary = fc.SceneUpdateChannel("/spill/boundary", context=ctx)
        self.path = fc.SceneUpdateChannel("/planner/path", context=ctx)
        self.image = fc.CompressedImageChannel("/camera/image", context=ctx)
        self.detections = fc.ImageAnnotationsChannel("/camera/detections", context=ctx)
        self.calibration = fc.CameraCalibrationChannel("/camera/calibration", context=ctx)
        self.camera = camera
        self._mount_quat: tuple[float, tuple[float, ...]] | None = None  # (tilt, quaternion)
        self.origin = origin
        if origin is not None:
            self.locations = {
                n: fc.LocationFixChannel(f"/{n}/location", context=ctx) for n in vehicles
            }
            self.geojson = fc.GeoJsonChannel("/spill/geojson", context=ctx)
        self.offset_ns = int(time_offset_ns)
        self.image_every_s = image_every_s
        self._last_image_t = -math.inf
        self._boundary_version = -1
        self._path_version = -1
        self._references: dict[str, Any] = {}  # the last path logged per vehicle
        self.messages = 0

    def _ts(self, t: float) -> fm.Timestamp:
        return _stamp(t, self.offset_ns)

    def on_record(self, event: RecordEvent) -> None:
        t = event.t
        ns = round(t * NS) + self.offset_ns
        transforms = []
        for v in event.vehicles:
            pos, q = v.position, _quaternion(*v.attitude)
            v3 = fm.Vector3(x=float(pos[0]), y=float(pos[1]), z=float(pos[2]))
            transforms.append(
                fm.FrameTransform(
                    timestamp=self._ts(t),
                    parent_frame_id="world",
                    child_frame_id=v.name,
                    translation=v3,
                    rotation=q,
                )
            )
            pose = fm.Pose(position=v3, orientation=q)
            self.poses[v.name].log(
                fm.PoseInFrame(timestamp=self._ts(t), frame_id="world", pose=pose), log_time=ns
            )
            self.states[v.name].log(
                {k: float(x) for k, x in zip(RECORD_FIELDS, v.row, strict=True)}, log_time=ns
            )
            self.messages += 2
            self._log_reference(v.name, v.path, t, ns)
            if self.origin is not None:
                self._log_location(v.name, pos, t, ns)
        if self.camera is not None:
            tilt = 0.0 if event.world is None else event.world.camera_tilt_deg
            transforms.append(self._camera_transform(t, tilt))
        self.tf.log(fm.FrameTransforms(transforms=transforms), log_time=ns)
        self.messages += 1
        for name, tb in event.broadcasts:
            self.broadcast_channel.log({"vehicle": name, "t": tb}, log_time=ns)
            self.messages += 1
        if event.world is not None:
            self._log_world(event.world, t, ns)

    def _camera_transform(self, t: float, tilt_deg: float = 0.0) -> fm.FrameTransform:
        """``drone -> camera`` from the mount (eq. 50) and the gimbal's tilt: optical frame, x
        right, y down, z out."""
        assert self.camera is not None
        mount = self.camera.mount
        if self._mount_quat is None or self._mount_quat[0] != tilt_deg:  # one per tilt
            rotation = Rotation.from_matrix(mount.body_from_camera(tilt_deg))
            self._mount_quat = (tilt_deg, tuple(float(q) for q in rotation.as_quat()))
        x, y, z, w = self._mount_quat[1]
        off = mount.offset_m
        return fm.FrameTransform(
            timestamp=self._ts(t),
            parent_frame_id=self.camera.vehicle,
            child_frame_id="camera",
            translation=fm.Vector3(x=float(off[0]), y=float(off[1]), z=float(off[2])),
            rotation=fm.Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)),
        )

    def _log_reference(self, name: str, path: Any, t: float, ns: int) -> None:
        if path is None or self._references.get(name) is path:
            return
        self._references[name] = path
        pts = _path_points(path)
        if len(pts):
            entity = _line_entity(
                f"{name}_reference", t, pts, (0.1, 0.4, 0.9, 0.8), False, self.offset_ns
            )
            self.references[name].log(entity, log_time=ns)
            self.messages += 1

    def _log_location(self, name: str, pos: tuple[float, float, float], t: float, ns: int) -> None:
        assert self.origin is not None
        lon, lat = enu_to_lonlat([pos[0]], [pos[1]], *self.origin)[0]
        fix = fm.LocationFix(
            timestamp=self._ts(t),
            frame_id=name,
            latitude=float(lat),
            longitude=float(lon),
            altitude=float(pos[2]),
        )
        self.locations[name].log(fix, log_time=ns)
        self.messages += 1

    def _log_calibration(self, t: float, ns: int) -> None:
        assert self.camera is not None
        intr = self.camera.intrinsics
        k = intr.matrix()
        p = np.column_stack((k, np.zeros(3)))
        self.calibration.log(
            fm.CameraCalibration(
                timestamp=self._ts(t),
                frame_id="camera",
                width=intr.width_px,
                height=intr.height_px,
                distortion_model="plumb_bob",
                D=[float(d) for d in self.camera.distortion],  # the calibrated lens
                K=[float(x) for x in k.ravel()],
                R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                P=[float(x) for x in p.ravel()],
            ),
            log_time=ns,
        )
        self.messages += 1

    def _log_world(self, world: WorldSample, t: float, ns: int) -> None:
        if world.boundary_version != self._boundary_version and len(world.boundary):
            self.boundary.log(
                _line_entity(
                    "true_boundary", t, world.boundary, (0.2, 0.2, 0.2, 1.0), True, self.offset_ns
                ),
                log_time=ns,
            )
            if self.origin is not None:
                ring = enu_to_lonlat(world.boundary[:, 0], world.boundary[:, 1], *self.origin)
                coords = [[float(a), float(b)] for a, b in ring] + [[float(x) for x in ring[0]]]
                feature = {
                    "type": "Feature",
                    "properties": {"name": "spill (true boundary)", "t": t},
                    "geometry": {"type": "Polygon", "coordinates": [coords]},
                }
                self.geojson.log(fm.GeoJson(geojson=json.dumps(feature)), log_time=ns)
                self.messages += 1
            self._boundary_version = world.boundary_version
            self.messages += 1
        if world.path is not None and world.path_version != self._path_version:
            self.path.log(
                _line_entity(
                    "planned_path", t, world.path, (0.9, 0.1, 0.1, 1.0), False, self.offset_ns
                ),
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
                        timestamp=self._ts(frame.t),
                        frame_id="camera",
                        data=jpeg.tobytes(),
                        format="jpeg",
                    ),
                    log_time=ns,
                )
                if self.camera is not None:
                    self._log_calibration(frame.t, ns)
                pts = [fm.Point2(x=float(x), y=float(y)) for x, y in frame.pixels[::4]]
                ann = fm.PointsAnnotation(
                    timestamp=self._ts(frame.t),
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
