# Algorithm 1 (eqs. 47-48): a vehicle's broadcast of its virtual target's path parameter.
# header.stamp is the send time (the sender's clock); header.frame_id the world frame (ENU).

std_msgs/Header header
uint16 sender            # the sender's agent id (its index among the scenario's vehicles)
uint16[] recipients      # the agent ids this copy is addressed to (its radio neighbours)
float64 send_time        # [s] the sender's clock, exact (header.stamp rounds it to ns)
float64 gamma            # the virtual target's path parameter
uint8 epoch              # path switches (rebases) the sender has made
float32[2] current       # the sender's ocean-current estimate, east, north [m/s] (NaN: none)
float32[2] position      # the sender's position estimate, east, north [m] (NaN: unknown)
