# A second mine layout, unlike mine_roadway (maps/mine_panel.pgm, drawn by
# scripts/make-mine-map): a longwall-style panel, 90 m x 70 m at 0.5 m a cell, with its map
# origin at (-30, -20) as a map_server map of a larger mine has. Two gate roads, a bleeder and a
# set-up room at the far end, crosscuts that turn, dead ends, and two cut-throughs at 45
# degrees. The miner is in the set-up room; the robots enter at the west portal of the tailgate
# with the intake air, which leaves by the maingate's west end.
name: mine_panel
description: >-
  Longwall-style panel (90 m x 70 m, origin (-30, -20)); miner in the set-up room at the far end,
  robots enter at the tailgate's west portal in the intake air.
seed: 1
map:
  file: ../maps/mine_panel.yaml
target:
  position: [42.5, 20.0]
  capture_radius: 2.0
signals:
  ventilation:
    intakes: [[-29.5, -13.5]]   # the tailgate's portal
    returns: [[-25.5, 42.5]]    # the maingate's west end
    air_speed: 1.0
    height: 3.0
  gas:
    release_rate: 0.05
    diffusivity: 1.0
  rf:
    wall_loss: 40.0
  call:
    wall_factor: 0.001
    detour_limit: 60.0
robots:
  count: 5
  radius: [0.3]
  v_max: 1.0
  omega_max: 2.0
  sensor_range: 2.0
  start_region: [-29.0, -15.0, -24.0, -12.0]
comm_range: 20.0
run:
  dt: 0.1
  max_steps: 6000
