"""Shared test fixtures: a private ROS domain per test run, and the repository's paths."""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _private_domain() -> int:
    """A ROS_DOMAIN_ID for this test run: from the environment (set by the caller), or random."""
    # Domains 1-100 are valid on Linux with default ports; LOCALHOST discovery keeps runs on one
    # machine apart from every other host, and the random pick apart from each other.
    return int(os.environ.get('SWARM_TEST_DOMAIN') or random.SystemRandom().randint(1, 100))


DOMAIN = _private_domain()
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)


@pytest.fixture
def root() -> Path:
    """The repository's top folder."""
    return ROOT
