"""Shared test fixtures: a private ROS domain per test run (per pytest-xdist worker), and the
repository's paths."""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _private_domain() -> int:
    """A ROS_DOMAIN_ID for this test run: from the environment (set by the caller), or random;
    with pytest-xdist's workers (``scripts/test`` runs two), one of its own for each: the run's
    pick (shared by its workers) plus the worker's index times 100 / workers."""
    # Domains 1-100 are valid on Linux with default ports; LOCALHOST discovery keeps runs on one
    # machine apart from every other host, and the random pick apart from each other.
    workers = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
    worker = os.environ.get('PYTEST_XDIST_WORKER', 'gw0')
    index = int(worker[2:]) if worker[2:].isdigit() else 0
    span = max(1, 100 // workers)
    given = os.environ.get('SWARM_TEST_DOMAIN')
    if given:
        return (int(given) - 1 + index * span) % 100 + 1
    run = os.environ.get('PYTEST_XDIST_TESTRUNUID')
    pick = int(run, 16) % span if run else random.SystemRandom().randrange(span)
    return pick + index * span + 1


DOMAIN = _private_domain()
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)


@pytest.fixture
def root() -> Path:
    """The repository's top folder."""
    return ROOT
