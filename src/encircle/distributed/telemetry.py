"""What a distributed run shows a ROS 2 user, in standard messages (rviz2 displays them as
they are): each vehicle's own estimate as ``nav_msgs/Odometry`` on ``/<vehicle>/odom`` and the
path it follows as ``nav_msgs/Path`` on ``/<vehicle>/path`` (TRANSIENT_LOCAL: a late viewer
gets it), both from its onboard process; the world's truth as ``geometry_msgs/PoseStamped`` on
``/<vehicle>/truth/pose``. Frames: ``map`` is the world's ENU frame (REP-105),
``<vehicle>/base_link`` the vehicle's body (x forward, REP-103).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from encircle.transport.ros_types import FRAME_ID, header, topic_name, typestore

ODOMETRY = "nav_msgs/msg/Odometry"
PATH = "nav_msgs/msg/Path"
POSE = "geometry_msgs/msg/PoseStamped"
PATH_SAMPLES_PER_UNIT = 10  # path poses per unit of gamma


def _quaternion(roll: float, pitch: float, yaw: float) -> Any:
    """Z-Y-X Euler angles -> geometry_msgs/Quaternion."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    q = typestore().types["geometry_msgs/msg/Quaternion"]
    return q(
        x=sr * cp * cy - cr * sp * sy,
        y=cr * sp * cy + sr * cp * sy,
        z=cr * cp * sy - sr * sp * cy,
        w=cr * cp * cy + sr * sp * sy,
    )


def _pose(position: Any, attitude: tuple[float, float, float]) -> Any:
    types = typestore().types
    x, y, z = (float(v) for v in (*position[:2], position[2] if len(position) > 2 else 0.0))
    point = types["geometry_msgs/msg/Point"](x=x, y=y, z=z)
    return types["geometry_msgs/msg/Pose"](position=point, orientation=_quaternion(*attitude))


def _vector(v: Any) -> Any:
    return typestore().types["geometry_msgs/msg/Vector3"](
        x=float(v[0]), y=float(v[1]), z=float(v[2]) if len(v) > 2 else 0.0
    )


def odometry(t: float, vehicle: str, position: Any, yaw: float, body_velocity: Any) -> bytes:
    """The vehicle's own estimate: position in ``map``, heading, velocity in its body frame;
    covariances unknown (zeros, as ROS leaves them when a source does not give them)."""
    store = typestore()
    types = store.types
    pose = types["geometry_msgs/msg/PoseWithCovariance"](
        pose=_pose(position, (0.0, 0.0, yaw)), covariance=np.zeros(36)
    )
    zero = _vector((0.0, 0.0, 0.0))
    twist = types["geometry_msgs/msg/TwistWithCovariance"](
        twist=types["geometry_msgs/msg/Twist"](linear=_vector(body_velocity), angular=zero),
        covariance=np.zeros(36),
    )
    msg = types[ODOMETRY](
        header=header(store, t), child_frame_id=f"{vehicle}/base_link", pose=pose, twist=twist
    )
    return bytes(store.serialize_cdr(msg, ODOMETRY))


def path(t: float, points: np.ndarray) -> bytes:
    """Points ``(n, 2 or 3)`` in ``map`` as a nav_msgs/Path (orientation along the path)."""
    store = typestore()
    types = store.types
    pts = np.asarray(points, dtype=float)
    heading = np.arctan2(np.gradient(pts[:, 1]), np.gradient(pts[:, 0])) if len(pts) > 1 else [0]
    poses = [
        types[POSE](header=header(store, t), pose=_pose(p, (0.0, 0.0, float(h))))
        for p, h in zip(pts, heading, strict=False)
    ]
    msg = types[PATH](header=header(store, t), poses=poses)
    return bytes(store.serialize_cdr(msg, PATH))


def pose_stamped(t: float, position: Any, attitude: tuple[float, float, float]) -> bytes:
    store = typestore()
    msg = store.types[POSE](header=header(store, t), pose=_pose(position, attitude))
    return bytes(store.serialize_cdr(msg, POSE))


def path_points(path_object: Any) -> np.ndarray:
    """Samples of a vehicle's path (its gamma range, or one unit round a closed one)."""
    lo = float(getattr(path_object, "gamma_min", 0.0))
    hi = float(getattr(path_object, "gamma_max", lo + 1.0))
    n = max(2, min(int((hi - lo) * PATH_SAMPLES_PER_UNIT) + 1, 4000))
    return np.asarray(path_object.position(np.linspace(lo, hi, n)))


__all__ = ["FRAME_ID", "ODOMETRY", "PATH", "POSE", "odometry", "path", "pose_stamped", "topic_name"]
