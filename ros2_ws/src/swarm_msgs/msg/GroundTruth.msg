# The simulator's ground truth at one step: every live robot's true pose, the whole swarm in
# one message (the world publishes it on /swarm/ground_truth; a real fleet has none). The
# arrays are parallel, one entry per live robot, in id order.

std_msgs/Header header               # stamp: sim time of the step (s); frame_id: "map"
uint32 step                          # step k (-)
uint32[] robot_id                    # the live robots' IDs (-)
float64[] x                          # true position in the map frame (m)
float64[] y                          # (m)
float64[] yaw                        # true heading, in [-pi, pi) (rad)
