"""``swarm bench``: how fast the batch engine and the ROS graph run, measured on the machine it
runs on (:mod:`swarm_sim.bench.run`). Nothing here is a test: no duration is asserted anywhere."""
