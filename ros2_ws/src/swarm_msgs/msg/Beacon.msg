# The paper's communication protocol "ID"+"Position"+"fusion" (section 3.2.6), broadcast on
# /swarm/neighbourhood by a robot whose joint sensing event is not 000 (Algorithm 1). It carries
# the sender's personal best as well, since Eq. 6 elects the neighbourhood best over personal
# bests, and the range bound of the reading it was formed with (the robust-fusion strategy's
# exploration combines them across robots; the paper's method ignores it), and since version 2
# the sender's raw readings of the step besides its gas (RSSI, sound, wind), for strategies that
# share what the robots measured (swarm_pso_apf.strategy: heard_rssi, heard_sound, heard_wind).

uint8 VERSION = 2                    # the layout of this message (1: up to gas_concentration)

# Constants for event_code: the joint event (A_GAS, A_RF, A_CALL) as 3 bits, GAS most significant.
uint8 EVENT_GAS = 4
uint8 EVENT_RF = 2
uint8 EVENT_CALL = 1

std_msgs/Header header               # stamp: sim time of the control step (s); frame_id: frame of every position below (normally "map")
uint32 robot_id                      # the sender's unique ID (-)
uint32 step                          # control step k at which the sender formed this beacon (-)
geometry_msgs/Point position         # the sender's position estimate (m); z is 0
float64 fusion                       # the sender's fusion f = V . W at this step (dimensionless, 0 <= f <= 3)
uint8 event_code                     # the sender's joint sensing event, 3 bits (-), see EVENT_* above
geometry_msgs/Point personal_best    # the sender's best-found position p_i* (m); z is 0
float64 personal_best_fusion         # the fusion at personal_best (dimensionless, 0 <= f <= 3)
float64 range_bound                  # the miner is at most this far from position, by this step's RF burst or call (m); +inf: no bound
float64 gas_concentration            # this step's gas reading, taken at position (kg/m^3); NaN: no reading this step
float64 rf_rssi                      # this step's RSSI of the miner's tag, taken at position (dBm); -inf: no burst heard; NaN: no reading this step
float64 sound_energy                 # this step's acoustic energy of a call, taken at position (sensor units); NaN: no reading this step
geometry_msgs/Vector3 wind           # this step's anemometer reading turned into the frame of position (m/s; z is 0); NaN: no reading this step, or no anemometer

# Signing (swarm_fusion/signing.py): with a fleet key, an HMAC-SHA256 over every field above, the
# sender and timestamp_ns; a receiver with the key rejects unsigned, wrong-key, forged and
# replayed beacons (timestamp_ns not newer than the last accepted from that sender). Without a
# key: key_id 0, signature empty.
uint64 timestamp_ns                  # the sender's timestamp (ns): its step's time, strictly growing per sender
uint32 key_id                        # which key signed it (swarm_fusion.signing.key_id); 0 when unsigned
uint8[] signature                    # HMAC-SHA256 (32 bytes); empty when unsigned
