# The world's sensor readings for one vehicle at one tick. In lock-step the vehicle answers
# each with a VehicleStep before the world moves on. An empty array: that sensor gave no
# reading this tick.

std_msgs/Header header
uint32 tick              # the physics tick (time = tick / physics_hz)
float64 time             # [s] the tick's time, exact
bool initial             # the readings the navigation starts from (before tick 0)
bool available           # false: the vehicle is out (a dropout): it neither coordinates nor steers
bool finish              # the run is over: answer with an AgentReport and stop
float64[] fix            # GNSS position, ENU [m] (2 for a vessel, 3 for a drone; NaN: no fix)
bool fix_withheld        # a GNSS outage: no fix this reading (the drone's filter predicts on)
float64[] velocity       # GNSS velocity, ENU [m/s] (a drone)
float64[] dvl            # DVL velocity in the body frame, surge and sway [m/s] (a vessel)
float64[] heading        # AHRS heading [rad] (a vessel; one value)
float64[] accel          # IMU acceleration, ENU [m/s^2] (a drone)
float64[] baro           # barometric altitude [m] (a drone; one value)
uint32[] radio_expected  # lock-step: per radio neighbour (the scenario's order) and topic (gamma, path_update, closed_path), the samples it had published before this tick; take them all first
float64 first_sight      # [s] the drone's first sight of the spill (NaN: not yet; faults timed from it)
uint32 frames            # camera frames sent to this vehicle so far (a drone): take them all first
