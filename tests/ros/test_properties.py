"""Property tests (hypothesis): for any finite or non-finite input, the message handlers and the
core functions raise nothing and keep their limits."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Point, Twist
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from rclpy.parameter import Parameter
from swarm_fusion.fusion import REASONS, FusionParams, beacon_problem, fuse
from swarm_fusion.ros.fusion_node import FusionNode
from swarm_msgs.msg import Beacon
from swarm_pso_apf.apf import scan_to_sensors
from swarm_sim.ros.world_node import WorldNode
from swarm_sim.scenario.scenario import load_scenario
from swarm_sim.sim.world import World
from swarm_sim.world.robots import disc_hits_wall

anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
SCENARIO = load_scenario('fig10_mine')
MAX_FUSION = FusionParams().max_fusion


@pytest.fixture(scope='module')
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture(scope='module')
def world_node(context):
    node = WorldNode(scenario=SCENARIO, context=context,
                     parameter_overrides=[Parameter('robots', value=5)])
    yield node
    node.destroy_node()


@pytest.fixture(scope='module')
def fusion_node(context):
    node = FusionNode(context=context, namespace='robot_1',
                      parameter_overrides=[Parameter('robot_id', value=1),
                                           Parameter('known_robot_ids', value=[0, 1, 2, 3, 4]),
                                           Parameter('map_bounds', value=[0.0, 0.0, 30.0, 30.0]),
                                           Parameter('max_speed', value=1.0)])
    yield node
    node.destroy_node()


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(anything, anything)
def test_world_cmd_vel_handler_never_lets_a_bad_command_in(world_node, v, w) -> None:
    before = world_node.counters.cmd_rejected
    world_node._on_cmd(2, Twist(linear=_vec(v), angular=_vec(0.0, w)))
    kept_v, kept_w = world_node.latest_cmd[2]
    assert math.isfinite(kept_v) and math.isfinite(kept_w)
    bad = not (math.isfinite(v) and math.isfinite(w)) or abs(v) > 1e3 or abs(w) > 1e3
    assert world_node.counters.cmd_rejected == before + bad  # every bad command is counted
    if bad:
        assert (kept_v, kept_w) == (0.0, 0.0)


def _vec(x: float, z: float = 0.0):
    from geometry_msgs.msg import Vector3
    return Vector3(x=x, y=0.0, z=z)


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(-2**31, 2**31 - 1), st.sampled_from(['map', '', 'odom', 'map\x00']),
       anything, anything, anything, anything, anything, anything)
def test_fusion_node_beacon_handler_accepts_only_plausible_beacons(
        fusion_node, robot, frame, x, y, f, bx, by, bf) -> None:
    b = Beacon()
    b.header.frame_id, b.robot_id = frame, robot
    b.position, b.personal_best = Point(x=x, y=y), Point(x=bx, y=by)
    b.fusion, b.personal_best_fusion = f, bf
    fusion_node.last_seen.clear()
    accepted = fusion_node._accept(b)
    if accepted:
        assert all(math.isfinite(v) for v in (x, y, f, bx, by, bf))
        assert 0 <= f <= MAX_FUSION + 1e-9 and 0 <= bf <= MAX_FUSION + 1e-9
        assert 0 <= robot < 5 and robot != 1 and frame == 'map'
        assert 0 <= x <= 30 and 0 <= y <= 30 and 0 <= bx <= 30 and 0 <= by <= 30


@settings(max_examples=500, deadline=None)
@given(st.integers(-5, 10), anything, anything, anything, anything, anything, anything,
       st.none() | st.tuples(anything, anything, anything), anything)
def test_beacon_problem_is_a_reason_or_none_for_anything(robot, x, y, f, bx, by, bf, last,
                                                          t) -> None:
    p = FusionParams()
    problem = beacon_problem(robot, 'map', x, y, f, bx, by, bf, p, 'map', own_id=0,
                             known_ids=frozenset(range(5)), bounds=(0.0, 0.0, 30.0, 30.0),
                             last=last, time=t, max_speed=1.0)
    assert problem is None or problem in REASONS
    if problem is None:
        assert all(math.isfinite(v) for v in (x, y, f, bx, by, bf))
        assert 0 <= f <= p.max_fusion + 1e-9 and 0 <= bf <= p.max_fusion + 1e-9
        assert robot in range(1, 5)


@settings(max_examples=300, deadline=None)
@given(arrays(np.float64, (4, 3), elements=anything))
def test_fusion_of_any_readings_stays_in_range(readings) -> None:
    code, v, f = fuse(readings, FusionParams())
    assert np.all(code <= 7)
    assert np.all(np.isfinite(v)) and np.all((v >= 0) & (v <= 1))
    assert np.all(np.isfinite(f)) and np.all((f >= 0) & (f <= MAX_FUSION + 1e-12))


@settings(max_examples=300, deadline=None)
@given(anything, anything, st.lists(anything, max_size=40), anything, anything)
def test_scan_to_sensors_of_any_scan(angle_min, increment, ranges, rmin, rmax) -> None:
    with np.errstate(all='ignore'):
        out = scan_to_sensors(angle_min, increment, np.array(ranges, dtype=np.float64), rmin,
                              rmax)
    assert out.shape == (16,)
    finite = out[np.isfinite(out)]
    assert not np.isnan(out).any()
    if finite.size:
        assert np.all((finite >= rmin) & (finite <= rmax))


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, (20, 5, 2), elements=anything))
def test_world_keeps_every_robot_out_of_walls_and_each_other(commands) -> None:
    world = World(SCENARIO, 3)
    for v_w in commands:  # straight into the world: it clips and drops non-finite commands
        world.advance(v_w[:, 0], v_w[:, 1])
        assert np.all(np.isfinite(world.truth)) and np.all(np.isfinite(world.odometry))
        assert not disc_hits_wall(SCENARIO.grid, world.truth[:, :2], SCENARIO.radii).any()
        d = np.hypot(*(world.truth[:, None, :2] - world.truth[None, :, :2]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        assert d.min() >= 2 * SCENARIO.radii.max() - 1e-12
    assert world.contacts.wall >= 0 and world.contacts.robot >= 0


@pytest.fixture(scope='module')
def localiser_node(context):
    from nav_msgs.msg import OccupancyGrid
    from swarm_pso_apf.ros.localiser_node import LocaliserNode

    node = LocaliserNode(context=context, namespace='robot_2',
                         parameter_overrides=[Parameter('lockstep', value=False)])
    grid = OccupancyGrid()  # a 10 m x 10 m room of 0.5 m cells, walled round
    grid.info.width = grid.info.height = 20
    grid.info.resolution = 0.5
    cells = np.zeros((20, 20), dtype=np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = 100
    grid.data = cells.ravel().tolist()
    node._on_map(grid)
    yield node
    node.destroy_node()


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 10**6), anything, anything, anything, anything,
       arrays(np.float64, 16, elements=anything))
def test_localiser_handlers_keep_a_finite_pose_for_any_input(localiser_node, step, x, y, qz, qw,
                                                             ranges) -> None:
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan
    from swarm_fusion.ros.node_tools import time_msg

    scan = LaserScan(angle_min=-7 * math.pi / 8, angle_increment=math.pi / 8, range_min=0.0,
                     range_max=2.0, ranges=[float(r) for r in ranges])
    scan.header.stamp = time_msg(step * 0.1)
    localiser_node._on_scan(scan)
    odom = Odometry()
    odom.header.stamp = time_msg(step * 0.1)
    odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = qz, qw
    before = localiser_node.estimate
    localiser_node._on_odom(odom)
    est = localiser_node.estimate
    if est is not None:
        assert np.all(np.isfinite(est))
    if not all(math.isfinite(v) for v in (x, y, qz, qw)):
        assert est is before  # dropped


def test_a_quaternion_with_an_infinite_part_has_no_heading() -> None:
    # Found by the property test above: z = inf, w = 1.43e17 gives atan2(inf, -inf) = 3 pi / 4,
    # a finite heading out of a malformed message; the nodes must drop it instead.
    from nav_msgs.msg import Odometry
    from swarm_pso_apf.ros.messages import pose_of

    odom = Odometry()
    odom.pose.pose.position.x, odom.pose.pose.position.y = 1.0, 2.0
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.inf, 1.4301765460944853e17
    x, y, heading = pose_of(odom)
    assert (x, y) == (1.0, 2.0) and math.isnan(heading)
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(0.5), math.cos(0.5)
    assert pose_of(odom)[2] == pytest.approx(1.0, abs=1e-12)
