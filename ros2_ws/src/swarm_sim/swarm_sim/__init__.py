"""World simulator and tools for PSO-type swarm search in a mine roadway.

In layers, one folder each: :mod:`swarm_sim.world` (the pure models and the one
:class:`~swarm_sim.sim.world.World` that owns a step), :mod:`swarm_sim.scenario` (scenarios,
strategies), :mod:`swarm_sim.batch` (the headless drivers: engine, sweeps, faults, benchmarks),
:mod:`swarm_sim.ros` (the world and recorder nodes, the launcher), :mod:`swarm_sim.analysis`
(bags, run folders, plots), :mod:`swarm_sim.paper` (the paper's tables and figures) and
:mod:`swarm_sim.cli` (the ``swarm`` command).
"""
