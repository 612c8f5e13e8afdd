"""An example plug-in strategy package for swarm-search: ``frontier`` and ``frontier-gas``
(:mod:`frontier_strategy.frontier`), registered in the entry-point group
``swarm_search.strategies``."""
