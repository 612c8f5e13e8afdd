"""World simulator and tools for PSO-type swarm search in a mine roadway.

Pure model modules (numpy only): :mod:`maps`, :mod:`robots`, :mod:`rays`, :mod:`signals`,
:mod:`areas`, :mod:`scenario`. Commands: :mod:`swarm_sim.cli` (the ``swarm`` command).
"""
