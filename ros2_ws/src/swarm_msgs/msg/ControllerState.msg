# One robot's controller state for one control step (Algorithm 2): where it heads, and how
# many PSO iterations ("iterative generations", the paper's unit of time in Table 4) it has run.

std_msgs/Header header               # stamp: sim time of the control step (s); frame_id: frame of the positions (normally "map")
uint32 robot_id                      # the robot's ID (-)
uint32 step                          # control step k (-)
geometry_msgs/Point expected_position  # x': the temporary target of the current iteration (m)
uint8 mode                           # 0 PSO (or the blind spiral), 1 escaping a local minimum (-)
bool blind                           # nothing sensed and no beacon heard: on the spiral
uint32 generations                   # PSO iterations (Eq. 7) this robot has run since the start (-)
geometry_msgs/Point pose_position    # the pose the controller drives on: its odometry, or (localise) odometry corrected against the map (m); z is 0
float64 pose_yaw                     # its heading (rad)
