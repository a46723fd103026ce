# A vehicle's account of its radio at the end of a run: the links into it (the simulated link
# model runs at the receiver) and what failed the checks.

std_msgs/Header header
string vehicle
string[] links           # "src->dst" of each radio link into this vehicle
uint64[] sent            # per link: messages the link model was given
uint64[] delivered
uint64[] dropped_loss
uint64[] dropped_rate
uint64[] bytes_sent
uint64[] bytes_delivered
uint64 rejected          # payloads that failed the length and schema checks
uint64 path_messages     # path updates this vehicle sent (its own and the ones it passed on)
uint64 path_bytes
uint64 path_gaps         # updates it could not join
