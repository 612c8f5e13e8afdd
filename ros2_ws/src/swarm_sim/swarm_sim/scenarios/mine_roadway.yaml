# A room-and-pillar mine section, 120 m x 60 m at 0.5 m a cell (maps/mine_roadway.pgm): three
# main roadways, crosscuts, dead ends and pillars. The miner is trapped in a dead end; robots
# enter at the west portal; the ventilation carries the gas west along the roadways.
name: mine_roadway
description: >-
  Room-and-pillar mine roadways (120 m x 60 m); miner in a dead-end crosscut, robots enter at
  the west portal.
seed: 1
map:
  file: ../maps/mine_roadway.yaml
target:
  position: [88.0, 50.0]
  capture_radius: 2.0
signals:
  wind_direction: 3.0   # downwind: roughly west, towards the portal (rad)
robots:
  count: 5
  radius: [0.3]
  v_max: 1.0
  omega_max: 2.0
  sensor_range: 2.0
  start_region: [1.0, 28.5, 6.0, 31.5]
comm_range: 20.0
run:
  dt: 0.1
  max_steps: 6000
