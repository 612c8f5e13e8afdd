"""The world of a run, pure numpy (no ROS): maps, robots, rays, signals, the spatial index, the
compiled kernels, and :class:`swarm_sim.world.world.World`, which owns a whole step."""
