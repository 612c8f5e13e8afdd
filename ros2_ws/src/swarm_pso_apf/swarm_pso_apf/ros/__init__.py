"""The ROS 2 layer of swarm_pso_apf: the controller node and the robot executable."""
