"""``python -m swarm_sim``: the ``swarm`` command line, as the venv's ``swarm`` wrapper runs it.
Straight to :func:`swarm_sim.cli.main`, without the console script's search of the installed
distributions for its entry point: the command holds Ctrl-C off from its first lines, so that a
run interrupted while it loads still leaves its run folder."""

import sys

from swarm_sim.cli import main

sys.exit(main())
