# mine_roadway (a room-and-pillar section, 120 m x 60 m at 0.5 m a cell) with every model of a
# mine's signals on (docs/signals.md, "As a mine gives them"): the gas as filaments in the
# ventilation, a metal-oxide-like gas sensor that rises and recovers over seconds, an
# anemometer on every robot, the tag's shadowing correlated over metres with Rician fading on
# each burst, and a miner who calls in bouts. The miner, the map, the ventilation and the
# robots are mine_roadway's.
name: mine_roadway_filaments
description: >-
  mine_roadway with the signals as a mine gives them: gas filaments in the ventilation, sensor
  dynamics, anemometers, correlated shadowing with fast fading, call bouts.
seed: 1
map:
  file: ../maps/mine_roadway.yaml
target:
  position: [88.0, 50.0]
  capture_radius: 2.0
signals:
  ventilation:
    intakes: [west]
    returns: [[114.0, 9.0]]
    air_speed: 1.0
    height: 3.0
  gas:
    model: filaments          # filaments released at the miner, carried by the air
    release_rate: 0.05        # kg/s
    diffusivity: 1.0          # m^2/s: the filaments' turbulent walk diffuses at this
    sensor:
      dynamics: true          # first order: rises in 2.96 s, recovers in 15.71 s
  rf:
    wall_loss: 40.0
    correlation_distance: 5.0 # m: a robot standing in a fade stays in it
    fading: rician
    rician_k: 4.0
  call:
    wall_factor: 0.001
    detour_limit: 60.0
    bouts: true               # calls in bouts (60 s on average), rests (300 s) between them
  anemometer:
    enabled: true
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
