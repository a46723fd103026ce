"""Feed the onboard planner camera frames and poses, as a real drone would, without the simulator.

Here the frames are rendered from a known spill outline; on a drone they come from the camera
driver and the poses from the navigation system (ENU position, Z-Y-X attitude).

    python examples/onboard_planner.py
"""

import math

import numpy as np
import shapely

from encircle.geometry.paths import Line
from encircle.perception.camera import Camera, CameraPose
from encircle.perception.detection import RedThresholdCanny
from encircle.perception.rendering import render_polygons
from encircle.planning.planner import BoundaryPlanner, PlannerConfig
from encircle.world.shapes import irregular_spill

spill = irregular_spill(60.0, 40.0)  # the truth, used only to render and to score
camera, detector = Camera(), RedThresholdCanny()
planner = BoundaryPlanner(PlannerConfig(rho_m=4.0), camera)
rng = np.random.default_rng(0)

# first sight: the drone is over the boundary, flying its search leg (a straight line)
start = spill[0]
heading = math.atan2(*(spill[-1] - spill[1])[::-1])  # clockwise: the spill on the right
current_path, gamma = (
    Line(start, start + 10 * np.array([math.cos(heading), math.sin(heading)])),
    0.0,
)
worst = 0.0
for second in range(8):  # one frame per step; the drone moves one segment (about 4 m) a step
    p, d1 = current_path.derivatives(gamma, 1)
    pose = CameraPose(position=(p[0], p[1], 30.0), yaw=math.atan2(d1[1], d1[0]))
    frame = render_polygons(camera, pose, [spill], rng)  # <- a camera image (BGR)
    result = planner.update(detector.detect(frame), pose, current_path, gamma, t=float(second))
    if result.updated:
        current_path = result.path
        seen = current_path.position(np.linspace(*result.seen_span, 200))
        error = shapely.distance(shapely.points(seen), shapely.LinearRing(spill))
        worst = max(worst, float(error.max()))
        print(
            f"t={second} s: gamma_s={result.gamma_s}, {len(result.new_control_points)} new "
            f"control points, fit RMS {result.fit_rms_m:.3f} m, max error {error.max():.2f} m"
        )
    else:
        print(f"t={second} s: no update ({result.reason})")
    gamma += 1.0
print(f"final worst distance to the true boundary {worst:.3f} m")
