# The geometry of the paper's Fig. 11 (section 5.3): target at the origin, wind along +x, no
# walls but the field's edge. Robots start 4-7 m downwind, inside the plume and the call range.
name: open_field
description: >-
  Open field, target at (0, 0), wind along +x (the Fig. 11 set-up); robots start 4-7 m downwind.
seed: 1
map:
  grid:
    - '0000000000000000000000'
    - '0000000000000000000000'
    - '0000000000000000000000'
    - '0000000000000000000000'
    - '0000000000000000000000'
    - '0000000000000000000000'
    - '0000000000000000000000'
    - '0000000000000000000000'
    - '0000000000000000000000'
    - '0000000000000000000000'
    - '0000000000000000000000'
    - '0000000000000000000000'
  resolution: 10.0
  origin: [-60.0, -60.0]
target:
  position: [0.0, 0.0]
  capture_radius: 2.0
signals:
  wind_direction: 0.0
robots:
  count: 3
  radius: [0.3]
  v_max: 1.0
  omega_max: 2.0
  sensor_range: 2.0
  start_region: [4.0, -2.0, 7.0, 2.0]
comm_range: 30.0
run:
  dt: 0.1
  max_steps: 3000
