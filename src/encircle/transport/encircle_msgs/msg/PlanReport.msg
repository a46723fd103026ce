# The drone's answer to a CameraFrame: what its planner made of the frame (the world keeps the
# records and the figures), and its new path when the plan was accepted (control points of the
# uniform cubic B-spline, eqs. 2-7) so that the world's records follow the same path.

std_msgs/Header header
uint32 tick              # the tick the frame was handled in
uint32 seq               # the frame's seq
bool updated             # the plan was accepted
string reason            # why not (or "updated")
string kind              # boundary | approach | search
bool first               # the first accepted plan (the switch from the search path)
float64 detection_ms
float64 planner_ms
float64 fit_rms_m
float64[] points         # the frame's projected points (x, y) [m], flattened
float64[] ordered        # the fitted chain (x, y) [m], flattened
float64[2] seen_span     # gamma of the first and last fitted points
float64[] pixels         # the detected boundary pixels, flattened
float64[] path_points    # the accepted path's control points (x, y), flattened (updated only)
int32 path_gamma_offset
float64[] rebase         # the first plan's (old gamma, new gamma, scale); empty otherwise
float64[] spline_points  # the planner's spline after the passed points were dropped, flattened
int32 spline_gamma_offset
float64 first_sight      # [s] the first plan from the boundary (NaN: not yet)
float64 lost_since       # [s] the boundary is out of view since (NaN: it is in view)
float64[] lost_episodes  # [s] (start, end) pairs of the closed lost-boundary episodes, flattened
uint32 continuations     # search plans flown so far while the boundary was lost
float64[2] area_offset   # [m] how far the operating area has drifted (the drone drifts it)
float64 altitude_target  # [m] the altitude the drone decided on with this frame (dynamic altitude; NaN: none)
string boundary_refused  # why the plan from the frame itself was refused ("" when accepted; an approach or search may replace it)
float64 gimbal_tilt_deg  # [deg] the camera tilt the drone decided on with this frame (its gimbal; NaN: none)
