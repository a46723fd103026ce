# Algorithm 4 (eq. 66): a re-planned path, the uniform cubic B-spline's control points from
# index gamma_s on (the three held ones first), so that a receiver that missed an update can
# still join the curve. The first update replaces the search path: a vehicle's new gamma is
# gamma_s + (gamma - rebase_old_gamma) * rebase_scale.

std_msgs/Header header
uint16 sender            # the planner's agent id
uint16[] recipients      # the agent ids this copy is addressed to (a relay leaves out its source)
float64 send_time        # [s] the planner's clock when it sent the path, exact
float64 transmit_time    # [s] when this copy left its transmitter (a relay's clock), exact
uint32 seq               # orders the updates
int32 gamma_s            # index of the first control point sent
bool has_rebase          # true on the first path (the switch from the search path)
float64 rebase_old_gamma # gamma on the search path that maps to gamma_s
float64 rebase_scale     # d gamma_new / d gamma_old at the switch
float32[2] drift         # the spill's drift as the drone estimates it, east, north [m/s] (NaN: none)
float64[] control_points # x0, y0, x1, y1, ... in the world frame [m]
