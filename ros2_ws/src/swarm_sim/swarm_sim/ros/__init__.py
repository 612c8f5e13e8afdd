"""The ROS 2 layer of the simulator: the world and recorder nodes, the launcher of ``swarm run``,
the run's topics and the bag's type store. Thin: messages to arrays, the pure layer, and back."""
