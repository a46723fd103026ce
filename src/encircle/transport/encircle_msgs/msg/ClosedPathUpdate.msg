# The closed boundary: every control point of the periodic cubic B-spline, sent whole each
# time it is refitted (epoch orders them); gamma is the same from one epoch to the next.

std_msgs/Header header
uint16 sender            # the planner's agent id
uint16[] recipients      # the agent ids this copy is addressed to (a relay leaves out its source)
float64 send_time        # [s] the planner's clock when it sent the path, exact
float64 transmit_time    # [s] when this copy left its transmitter (a relay's clock), exact
uint32 epoch             # orders the refits
float32[2] drift         # the spill's drift as the drone estimates it, east, north [m/s] (NaN: none)
float64[] control_points # x0, y0, x1, y1, ... in the world frame [m]
