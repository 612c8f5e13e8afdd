# The paper's working space (Fig. 10) scaled to a mine section: the 10 x 10 grid at 3 m a cell,
# 30 m x 30 m of roadways 3 m wide between rock. The paper gives no scale, robot size or
# speeds (docs/paper-notes.md, "Left open by the paper"); these are this scenario's choices.
name: fig10_mine
description: >-
  Fig. 10 grid at 3 m per cell; miner in the upper right, robots enter along the bottom
  roadway; ventilation carries the gas from the miner towards the entry.
seed: 1
map:
  grid: fig10
  resolution: 3.0
  origin: [0.0, 0.0]
target:
  position: [25.5, 22.5]
  capture_radius: 2.0
signals:
  wind_direction: -2.236   # downwind: from the miner towards the entry (rad)
  sample_period: 0.4
robots:
  count: 5
  radius: [0.3]
  v_max: 1.0
  omega_max: 2.0
  sensor_range: 1.5
  start_region: [0.5, 0.5, 17.5, 2.5]
comm_range: 15.0
run:
  dt: 0.1
  max_steps: 5000
