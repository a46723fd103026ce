# A vehicle's answer to the world's VehicleSensors for a tick: the law's command for the
# inner loop, and what the records need of its onboard state.

std_msgs/Header header
uint32 tick              # the tick answered (4294967295: ready, before the first tick)
float64[] command        # empty between control ticks; a vessel: surge [m/s], yaw rate [rad/s]; a drone: acceleration ENU [m/s^2] x3, yaw [rad]
float64 gamma            # the virtual target's path parameter after the tick
float64 gamma_dot        # [1/s]
float64 gamma_time       # [s] the time gamma holds for (the law's next step)
float64 e_gamma          # gamma_dot - v_d [1/s]
float64 v_coord          # Algorithm 1's coordination speed [1/s]
float64 v_coord_dot      # [1/s^2]
float64[2] command_summary  # what the records show: a vessel's surge and yaw rate; a drone's |a| and yaw
float64[] estimate       # the observer's estimate: eq. 19's current [m/s], or eqs. 30-34's disturbance [m/s^2]
float64[] broadcasts     # [s] this tick's gamma broadcasts (Algorithm 1's trigger)
uint32 dropped_messages  # radio messages dropped so far (malformed, or no handler)
uint32[3] radio_published  # samples published so far on this vehicle's gamma, path_update and closed_path topics
uint8[] path_updates     # the path updates (the project's encoding) delivered this tick that were new to it, concatenated
uint32[] path_update_sizes  # their sizes [bytes]
string[] path_update_senders  # the neighbour each came from
