# One robot's signal-fusion state for one control step (section 3.2, Algorithm 1).
# Version 2 adds the step's raw readings besides the gas (rf_rssi, sound_energy, wind).

uint8 VERSION = 2                    # the layout of this message (1: up to gas_concentration)

std_msgs/Header header               # stamp: sim time of the control step (s); frame_id: frame of the positions (normally "map")
uint32 robot_id                      # the robot's ID (-)
uint32 step                          # control step k (-)
uint8 event_code                     # joint sensing event (A_GAS, A_RF, A_CALL), 3 bits, GAS = 4, RF = 2, CALL = 1 (-)
float64[3] normalised                # V: normalised readings Nm_i in (0, 1) where A_i = 1, else 0, order GAS, RF, CALL (-)
float64[3] weights                   # W: weights w_i of Eq. 16, order GAS, RF, CALL (-)
float64 fusion                       # f = V . W (dimensionless)
geometry_msgs/Point position         # the position the fusion was measured at (m)
geometry_msgs/Point personal_best    # p_i*: best position found by this robot (m)
float64 personal_best_fusion         # fusion at personal_best (dimensionless)
geometry_msgs/Point neighbourhood_best  # p_(i)*: best position in the neighbourhood, Eq. 6 (m)
float64 neighbourhood_best_fusion    # fusion at neighbourhood_best (dimensionless)
int32 neighbourhood_best_id          # ID of the robot whose personal best is neighbourhood_best; -1 if none has sensed anything (-)
bool broadcast                       # true when a Beacon was broadcast this step (event_code != 0)
uint32 beacons_heard                 # beacons accepted this step (-)
uint32 beacons_rejected              # beacons dropped as malformed or implausible since start (-)
float64 range_bound                  # the miner is at most this far from position, by this step's RF burst or call (m); +inf: no bound
float64 gas_concentration            # this step's gas reading, taken at position (kg/m^3); NaN: no reading this step
float64 rf_rssi                      # this step's RSSI of the miner's tag (dBm); -inf: no burst heard; NaN: no reading this step (since version 2)
float64 sound_energy                 # this step's acoustic energy of a call (sensor units); NaN: no reading this step (since version 2)
geometry_msgs/Vector3 wind           # this step's anemometer reading turned into the frame of position (m/s; z is 0); NaN: no reading this step, or no anemometer (since version 2)
string[] rejected_reasons            # why beacons were rejected since start, parallel to rejected_counts: a plausibility check (swarm_fusion.fusion.REASONS) or a signing one (unsigned, wrong key, forged, replayed)
uint32[] rejected_counts             # beacons rejected for each of rejected_reasons since start (-)
