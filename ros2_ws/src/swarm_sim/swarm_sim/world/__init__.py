"""The models of the world, pure numpy (no ROS): maps, robots, rays, signals and their fields,
the spatial index, the compiled kernels, the shortest path (T*), and a run's faults and outcome.
The mutable state of a run that steps them is :class:`swarm_sim.sim.world.World`."""
