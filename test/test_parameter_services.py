"""The nodes' parameters over their ROS services, as `ros2 param describe / set` use them."""

import math

from bike_lean_ros.control import config
from bike_lean_ros.core import topics
from bike_lean_ros.ros import declarations
import pytest
from rcl_interfaces.srv import DescribeParameters, ListParameters
from rclpy.parameter import Parameter

pytestmark = pytest.mark.graph
TIMEOUT = 60   # [s] a node starting on a loaded machine
# The parameters rclpy declares on every node itself.
RCLPY_OWN = ['use_sim_time', 'start_type_description_service']


def describe(graph, node, names):
    response = graph.call(DescribeParameters, f'/{node}/describe_parameters',
                          DescribeParameters.Request(names=names))
    return dict(zip(names, response.descriptors))


@pytest.fixture
def nodes(graph):
    """Start a plant (waiting: no tick needed), a controller and a reference node."""
    for node in ('plant', 'controller', 'reference'):
        graph.start_node(node)
    return graph


def check_descriptors(graph, node, settings):
    """Assert that `node` describes every setting with its range, read-only flag and text."""
    described = describe(graph, node, [s.name for s in settings])
    for s in settings:
        d = described[s.name]
        assert d.description == s.description and d.read_only == s.read_only, s.name
        assert d.dynamic_typing is False and d.type == Parameter.Type.from_parameter_value(
            s.default).value, s.name
        ranges = list(d.floating_point_range) + list(d.integer_range)
        if s.low is None or s.high is None or isinstance(s.default, (bool, list)):
            assert not ranges, s.name
        else:
            assert [(r.from_value, r.to_value) for r in ranges] == [(s.low, s.high)], s.name
            assert d.additional_constraints == declarations.range_text(s)


def test_every_parameter_is_described_with_its_range(nodes):
    for node in ('plant', 'controller', 'reference'):
        listed = nodes.call(ListParameters, f'/{node}/list_parameters',
                            ListParameters.Request()).result.names
        table = [s.name for s in declarations.NODES[node]]
        bicycle = [s.name for s in declarations.BICYCLE_CHOICE + declarations.bicycle()]
        assert sorted(listed) == sorted(table + bicycle + RCLPY_OWN), node
        check_descriptors(nodes, node, declarations.NODES[node])
    check_descriptors(nodes, 'plant', declarations.bicycle())
    rtf = describe(nodes, 'plant', ['real_time_factor'])['real_time_factor']
    assert (rtf.floating_point_range[0].from_value, rtf.floating_point_range[0].to_value) \
        == (1e-3, 1e3)
    watchdog = describe(nodes, 'plant', ['watchdog_ticks'])['watchdog_ticks']
    assert watchdog.integer_range[0].from_value == 1 and not watchdog.read_only
    speed = describe(nodes, 'controller', ['design_speed'])['design_speed']
    assert speed.floating_point_range[0].from_value == config.MIN_DESIGN_SPEED
    sim_time = describe(nodes, 'plant', ['use_sim_time'])['use_sim_time']
    assert sim_time.description.startswith('must stay false: the plant publishes the clock')


def test_a_value_out_of_range_is_refused_by_rcl_naming_the_range_and_the_old_one_stays(nodes):
    refused = [
        ('plant', 'real_time_factor', 5000.0, 'real_time_factor out of range Min: 0.001, '
         'Max: 1000.0, value: 5000.0'),
        ('plant', 'real_time_factor', math.inf, 'real_time_factor out of range'),
        ('plant', 'watchdog_ticks', 0, 'watchdog_ticks out of range. Min: 1'),
        ('plant', 'lean_limit', 'steep', 'Wrong parameter type'),
        ('controller', 'design_speed', 100.0, 'design_speed out of range Min: 0.5, Max: 30.0'),
        ('controller', 'yaw_rate_limit', 0.0, 'yaw_rate_limit: must be positive (in (0, 10]'),
        ('controller', 'mode', 'pid', 'mode: expected one of lqr, lqi'),
        ('controller', 'rate', 100.0, 'read-only'),
    ]
    for node, name, value, reason in refused:
        before = nodes.get_parameter('/' + node, name)
        result = nodes.set_parameter('/' + node, name, value)
        assert not result.successful and reason in result.reason, (name, result.reason)
        assert nodes.get_parameter('/' + node, name) == before, name
    # An integer is a number: taken as the float, in range.
    assert nodes.set_parameter('/plant', 'real_time_factor', 2).successful
    assert nodes.get_parameter('/plant', 'real_time_factor') == 2.0
    assert not nodes.set_parameter('/plant', 'real_time_factor', 2000).successful


def test_use_sim_time_is_refused_live_with_the_reason(nodes):
    for node, words in (('plant', 'use_sim_time: must be false: the plant publishes the clock'),
                        ('reference', 'use_sim_time: must be false: the reference node takes '
                         'simulation time from the clock messages')):
        result = nodes.set_parameter('/' + node, 'use_sim_time', True)
        assert not result.successful and words in result.reason, result.reason
        assert nodes.get_parameter('/' + node, 'use_sim_time') is False
    # The plant runs on: it still answers (and still waits for its subscribers).
    assert nodes.set_parameter('/plant', 'diagnostics_period', 0.5).successful


@pytest.mark.parametrize('node, text, line', [
    ('plant', 'real_time_factor: -1.0',
     'plant: error: ROS parameters of /plant: real_time_factor: must be positive (in [0.001, '
     '1000]), got -1.0'),
    ('plant', 'watchdog_ticks: 99999999',
     'plant: error: ROS parameters of /plant: watchdog_ticks: must be in [1, 2e+06], got '
     '99999999'),
    ('controller', 'design_speed: .nan',
     'controller: error: ROS parameters of /controller: design_speed: expected a finite '
     'number, got nan'),
    ('markers', 'track_points: 1',
     'markers: error: ROS parameters of /markers: track_points: must be in [2, 100000], '
     'got 1'),
    ('path_follower', 'speed: 1.0e9',
     'path_follower: error: ROS parameters of /path_follower: speed: must be in [0.1, 30] '
     'm/s, got 1000000000.0'),
    ('recorder', 'storage: zip',
     'recorder: error: ROS parameters of /recorder: storage: expected one of mcap, sqlite3, '
     "got 'zip'"),
    ('plant', 'use_sim_time: true',
     'plant: error: ROS parameters of /plant: use_sim_time: must be false: the plant '
     'publishes the clock; it cannot run on one'),
])
def test_a_params_file_value_out_of_range_stops_the_node_in_one_line(graph, node, text, line):
    params = graph.tmp_path / 'bad.yaml'
    params.write_text(f'/**:\n  ros__parameters:\n    {text}\n')
    process = graph.start_node(node, '--params-file', str(params), '-p',
                               f'path:={graph.tmp_path / "bag"}')
    assert process.wait(TIMEOUT) == 2
    assert graph.log(node).strip().splitlines() == [line]


def test_the_publishers_offer_the_type_and_durability_of_the_catalogue(nodes):
    # The plant, the controller and the reference node publish these from their start. The
    # history depth is the publisher's own: discovery does not carry it.
    names = ('clock', 'joint_states', 'odom', 'torque_cmd', 'yaw_rate_ref', 'speed_ref')

    def seen():
        return all(nodes.node.get_publishers_info_by_topic(f'/{n}') for n in names)
    assert nodes.spin(TIMEOUT, until=seen)
    for name in names:
        for info in nodes.node.get_publishers_info_by_topic(f'/{name}'):
            topic = topics.BY_NAME[name]
            assert info.topic_type == topic.msgtype, name
            assert info.qos_profile.reliability.name == 'RELIABLE', name
            assert info.qos_profile.durability.name.lower() == topic.durability, name
