"""The mutable state of a run: :class:`~swarm_sim.sim.world.World`, which both drivers (the
batch engine and the ``world`` node) step."""
