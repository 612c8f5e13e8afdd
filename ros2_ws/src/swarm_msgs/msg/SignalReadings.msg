# One robot's raw target-signal readings for one sampling period (section 3.2.2: 0.4 s).
#
# Version 2 adds the anemometer's reading (wind). A bag of version 1 (no wind) is still read by
# every tool of the project: its messages are taken as version 2 with a wind of NaN.

uint8 VERSION = 2                    # the layout of this message

std_msgs/Header header               # stamp: sim time at the end of the sampling period (s); frame_id: the robot's base_link
uint32 robot_id                      # the measuring robot's ID (-)
float64 sample_period                # length of the sampling period the readings cover (s)
float64 gas_concentration            # gas concentration on the ground, Eq. 12 (kg/m^3, >= 0)
float64 rf_rssi                      # RSSI of the miner's RF tag burst, Eq. 11 (dBm); -inf when no burst was received in the period
float64 sound_energy                 # acoustic energy of a call for help, Eq. 10 (sensor units: W/m^2 times the gain g; >= 0)
geometry_msgs/Vector3 wind           # the air's velocity at the robot in its base_link frame, by its anemometer (m/s; z is 0); x and y NaN when the robot has none
