"""The paper's camera (sec. 7, eq. 71): a 640 x 480 pinhole, fx = fy = 381.4 px (80 deg of
horizontal field of view), mounted 21 mm below the quadrotor's centre of mass and pitched
-45 deg (down, looking ahead). Source: the paper, sec. 7 and eq. 71."""

from encircle.perception.camera import CameraConfig, Intrinsics, Mount

PAPER_CAMERA = CameraConfig(
    intrinsics=Intrinsics(width_px=640, height_px=480, fx=381.4, fy=381.4, cx=320.5, cy=240.5),
    mount=Mount(offset_m=(0.0, 0.0, -0.021), pitch_deg=-45.0),
)
