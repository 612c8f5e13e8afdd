"""Sweeps on a Dask cluster: a scheduler and two workers on localhost give the runs.csv of
--jobs 2, and are torn down after."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from graph_helpers import our_processes, swarm


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[str]:
    from distributed import Client

    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    logs = tmp_path / 'logs'
    logs.mkdir()
    procs = []

    def start(name: str, *argv: str) -> None:
        log = (logs / f'{name}.log').open('wb')
        procs.append(subprocess.Popen(['dask', *argv], stdout=log, stderr=subprocess.STDOUT,
                                      env=dict(os.environ), start_new_session=True))

    start('scheduler', 'scheduler', '--host', '127.0.0.1', '--port', str(port),
          '--no-dashboard')
    try:
        deadline = time.monotonic() + 60
        while True:  # the scheduler listens
            try:
                socket.create_connection(('127.0.0.1', port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        for name in ('worker_a', 'worker_b'):
            start(name, 'worker', address, '--nthreads', '1', '--no-dashboard', '--name', name)
        with Client(address, timeout='30s') as client:
            client.wait_for_workers(2, timeout=90)
        yield address
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
    assert not our_processes(address), 'the cluster was not torn down'


def test_a_batch_on_a_dask_cluster_equals_the_local_one(cluster: str, tmp_path: Path) -> None:
    common = ['batch', 'fig10_mine', '--robots', '3,5', '--repeats', '3']
    on_cluster = swarm(*common, '--scheduler', cluster, '--out', str(tmp_path / 'dask'))
    assert on_cluster.returncode == 0, on_cluster.stderr
    local = swarm(*common, '--jobs', '2', '--out', str(tmp_path / 'local'))
    assert local.returncode == 0, local.stderr
    a = (tmp_path / 'dask' / 'runs.csv').read_text()
    assert a == (tmp_path / 'local' / 'runs.csv').read_text()
    assert len(a.splitlines()) == 1 + 6
    assert (tmp_path / 'dask' / 'summary.csv').read_text() == \
        (tmp_path / 'local' / 'summary.csv').read_text()


def test_an_unreachable_scheduler_is_one_line(tmp_path: Path) -> None:
    out = swarm('batch', 'fig10_mine', '--robots', '3', '--repeats', '1', '--scheduler',
                f'tcp://127.0.0.1:{_free_port()}', '--out', str(tmp_path))
    assert out.returncode == 2
    assert out.stderr.count('\n') == 1 and 'cannot reach a Dask scheduler' in out.stderr
    assert not (tmp_path / 'runs.csv').exists()
