# The beacons delivered to one robot for one control step (by the simulated radio or by the
# robot's own range filter on a real fleet).

std_msgs/Header header               # stamp: sim time of the step the beacons were sent in (s); frame_id: frame of their positions
uint32 step                          # control step k the beacons belong to (-)
Beacon[] beacons                     # the beacons heard, in order of sender ID (-)
