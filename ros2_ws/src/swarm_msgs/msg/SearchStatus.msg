# The state of the whole search, published by the world at every control step.

std_msgs/Header header               # stamp: sim time (s); frame_id: "map"
uint32 step                          # control step k (-)
float64 sim_time                     # simulated time since start (s)
uint32 robots                        # robots in the run (-)
bool found                           # true once a robot has come within the capture radius of the target
int32 finder_id                      # ID of the robot that found the target; -1 while not found (-)
uint32[] robots_lost                 # IDs of robots marked lost (no answer within the lockstep timeout) (-)
uint32 collisions                    # contacts so far, robot-wall plus robot-robot (-)
uint32 wall_contacts                 # robot-wall contacts so far (-)
uint32 robot_contacts                # robot-robot contacts so far (-)
float64 total_distance               # distance travelled, summed over robots, ground truth (m)
bool finished                        # true in the run's last status (found or step limit): robots may exit
