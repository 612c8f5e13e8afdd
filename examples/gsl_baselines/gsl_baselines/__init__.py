"""The gas-source-localisation literature's baselines as swarm-search plug-in strategies."""
