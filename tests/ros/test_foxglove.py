"""The live view: a run served over the Foxglove WebSocket protocol, read by a plain client."""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import time
from pathlib import Path

import pytest
from graph_helpers import our_processes
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from websockets.sync.client import connect

SUBPROTOCOL = 'foxglove.sdk.v1'


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


def _connect(port: int, proc: subprocess.Popen[str], timeout: float = 120.0) -> object:
    deadline = time.monotonic() + timeout
    while True:
        assert proc.poll() is None, proc.communicate()
        try:
            return connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL],
                           open_timeout=5)
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.3)


def _decode(channel: dict, payload: bytes) -> object:
    schema = Schema(id=1, name=channel['schemaName'], encoding=channel['schemaEncoding'],
                    data=channel['schema'].encode())
    return DecoderFactory().decoder_for(channel['encoding'], schema)(payload)


@pytest.mark.parametrize('how', ['composed', 'processes'])
def test_a_run_is_served_to_foxglove(tmp_path: Path, how: str) -> None:
    port = _free_port()
    run = tmp_path / 'run'
    argv = ['swarm', 'run', 'fig10_mine', '--robots', '3', '--max-steps', '3000', '--no-plot',
            '--foxglove', str(port), '--record', str(run)]
    proc = subprocess.Popen(argv + (['--processes'] if how == 'processes' else []),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))
    channels: dict[str, dict] = {}
    try:
        ws = _connect(port, proc)
        with ws:  # type: ignore[attr-defined]
            info = None
            wanted = {'/map', '/swarm/markers', '/tf',
                      *(f'/robot_{i}/{t}' for i in range(3) for t in ('odom', 'scan', 'fusion'))}
            deadline = time.monotonic() + 60
            while not (info and wanted <= set(channels)):
                assert time.monotonic() < deadline, sorted(channels)
                m = ws.recv(timeout=30)  # type: ignore[attr-defined]
                if isinstance(m, str):
                    op = json.loads(m)
                    if op['op'] == 'serverInfo':
                        info = op
                    elif op['op'] == 'advertise':
                        channels.update({c['topic']: c for c in op['channels']})
            assert info['name'] == 'swarm-search'
            for topic in wanted:
                assert channels[topic]['encoding'] == 'cdr'
                assert channels[topic]['schemaEncoding'] == 'ros2msg'
            assert channels['/tf']['schemaName'] == 'tf2_msgs/msg/TFMessage'
            grid, odom = channels['/map'], channels['/robot_0/odom']
            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [  # type: ignore[attr-defined]
                {'id': 1, 'channelId': grid['id']}, {'id': 2, 'channelId': odom['id']}]}))
            got: dict[int, list[bytes]] = {1: [], 2: []}
            deadline = time.monotonic() + 60
            while not (got[1] and len(got[2]) >= 5):
                assert time.monotonic() < deadline, {k: len(v) for k, v in got.items()}
                m = ws.recv(timeout=30)  # type: ignore[attr-defined]
                if isinstance(m, bytes) and m[0] == 0x01:  # message data
                    sub, _ = struct.unpack_from('<IQ', m, 1)
                    got[sub].append(m[13:])
        the_map = _decode(grid, got[1][0])
        # fig10_mine: 30 m x 30 m in cells of 3 m
        assert (the_map.info.width, the_map.info.height) == (10, 10)
        assert the_map.info.resolution == pytest.approx(3.0)
        for payload in got[2]:
            msg = _decode(odom, payload)
            assert msg.header.frame_id == 'robot_0/odom'
            assert msg.child_frame_id == 'robot_0/base_link'
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode in (0, 130), err
    assert not our_processes(str(run))
    # The definitions served are the ones the recorder wrote into the bag.
    (mcap_file,) = (run / 'bag').glob('*.mcap')
    with mcap_file.open('rb') as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    stored = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    for topic in ('/map', '/tf', '/robot_1/fusion', '/robot_2/scan'):
        assert stored[topic].data.decode() == channels[topic]['schema'], topic
        assert stored[topic].name == channels[topic]['schemaName']


def test_the_shipped_layout_is_the_generated_one_and_names_run_topics(root: Path) -> None:
    from swarm_sim.ros.foxglove_layout import layout_json, layout_topics
    from swarm_sim.topics import run_topics

    shipped = (root / 'docs' / 'foxglove' / 'swarm-search.json').read_text()
    assert shipped == layout_json(5), 'regenerate: swarm view --write-layout ' \
        'docs/foxglove/swarm-search.json'
    text = json.dumps(json.loads(shipped))
    for topic in layout_topics(5):
        assert topic in run_topics(5)
        assert f'"{topic}' in text
