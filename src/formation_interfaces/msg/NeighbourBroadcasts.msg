# What the range relay lets one robot hear in the second round of a control period
# (<ns>/radio/neighbour_broadcasts): the broadcasts of the robots within its
# communication radius, ascending id.

# stamp: when the relay sent it; frame_id: the world frame.
std_msgs/Header header
Broadcast[] broadcasts
