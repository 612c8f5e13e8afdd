# One fleet robot's fusion and controller nodes (the `robot` executable), on a robot with its own
# drivers: no world node, no lockstep, the drivers' wall-clock stamps. Start it with
#
#   ros2 run swarm_pso_apf robot --ros-args -r __ns:=/robot_3 -p robot_id:=3 \
#       --params-file fleet-robot.yaml [-r scan:=base_scan] [-r odom:=odometry/filtered]
#
# Every parameter, its default and its range: docs/ros-graph.md, "Parameters". A parameter a
# node does not have is ignored by it ('/**' gives both nodes the whole list).
/**:
  ros__parameters:
    lockstep: false          # act on each odom (one control step per dt), not on a world's steps
    use_sim_time: false      # the drivers stamp with the wall clock
    sensor_qos: best_effort  # odom, scan and signals as a robot's drivers publish them
    # fusion
    comm_range: 50.0         # take the others' beacons from /swarm/neighbourhood within 50 m
    # controller
    cmd_vel_stamped: true    # geometry_msgs/TwistStamped, as nav2 and ros2_control take it
    radius: 0.3              # this robot's radius (m)
    v_max: 0.5               # its speed limit (m/s)
    omega_max: 2.0           # its turn-rate limit (rad/s)
    sensor_range: 1.5        # S_R: the scan's returns beyond it are ignored (m)
    scan_timeout: 1.0        # no scan for this long (wall s): command zero
