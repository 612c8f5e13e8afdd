# A room-and-pillar mine section, 120 m x 60 m at 0.5 m a cell (maps/mine_roadway.pgm): three
# main roadways, crosscuts, dead ends and pillars. The miner is trapped in a dead end; robots
# enter at the west portal with the intake air.
#
# Signals follow the roadways (docs/signals.md): the ventilation
# takes the air in at the west portal and out at a return shaft at the south-east corner; the
# gas is carried with it (and diffuses into the dead ends), a call is heard along the
# roadways, and the RF tag's bursts lose 40 dB in every pillar they cross.
name: mine_roadway
description: >-
  Room-and-pillar mine roadways (120 m x 60 m); miner in a dead-end crosscut, robots enter at
  the west portal in the intake air; ventilated to a return in the south-east.
seed: 1
map:
  file: ../maps/mine_roadway.yaml
target:
  position: [88.0, 50.0]
  capture_radius: 2.0
signals:
  ventilation:
    intakes: [west]           # the portal: the free cells on the map's west edge
    returns: [[114.0, 9.0]]   # the return shaft, south-east
    air_speed: 1.0            # mean air speed in the ventilated roadways (m/s)
    height: 3.0               # roadway height (m)
  gas:
    release_rate: 0.05        # kg/s
    diffusivity: 1.0          # turbulent diffusivity (m^2/s)
  rf:
    wall_loss: 40.0           # dB per pillar crossed (docs/signals.md: coal and rock at UHF)
  call:
    wall_factor: 0.001        # -30 dB per pillar where no roadway path is within the detour
    detour_limit: 60.0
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
