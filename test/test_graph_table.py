"""
The graph's table (core/graph.py) is what the nodes do.

Each node is built in this process (lockstep, so that every endpoint it may have exists)
and its publishers and subscriptions, with their QoS, are compared with the table: one the
table does not say, or one it says that the node lacks, fails. The table agrees with the
executables, the parameter tables and the topic catalogue, and the plant's start gate
counts what it says.
"""

from types import SimpleNamespace

from bike_lean_ros.core import graph, topics
from bike_lean_ros.ros import declarations, executables
import domains
import pytest

RCLPY_OWN = {'/rosout', '/parameter_events'}    # every rclpy node's own publishers


def test_the_table_names_every_node_with_its_executable_and_parameter_table():
    assert set(graph.NODES) == set(declarations.NODES) == set(declarations.SIM_TIME)
    for name, node in graph.NODES.items():
        assert executables.EXECUTABLES[name] == f'{node.module}:main'
    assert set(executables.EXECUTABLES) == set(graph.NODES) | {'bringup'}
    assert graph.RUN == ('plant', 'controller', 'reference')


def test_the_plants_start_gate_counts_the_subscriptions_the_table_gives_each_node():
    from bike_lean_ros.ros import plant_gate
    # Of joint_states and odom together, of odom alone, of clock (the recorder's time
    # source subscribes to clock as well: it runs on use_sim_time).
    assert {n: c for n, c in plant_gate.STATE_SUBSCRIBERS.items() if c} == {
        'controller': 1, 'markers': 1, 'recorder': 1, 'viewer': 1}
    assert {n: c for n, c in plant_gate.ODOM_SUBSCRIBERS.items() if c} == {'path_follower': 1}
    assert {n: c for n, c in plant_gate.CLOCK_SUBSCRIBERS.items() if c} == {
        'reference': 1, 'recorder': 2}


def test_the_table_and_the_topic_catalogue_agree_on_topics_and_publishers():
    for node in graph.NODES.values():
        for endpoint in (*node.publishes, *node.subscribes):
            assert endpoint.topic in topics.BY_NAME, (node.name, endpoint.topic)
    for topic in topics.CATALOGUE:
        ours = {n.name for n in graph.NODES.values()
                if any(e.topic == topic.name for e in n.publishes)}
        assert ours == {p for p in topic.publishers if p in graph.NODES}, topic.name


def test_the_wiring_refuses_what_the_table_does_not_say():
    from bike_lean_ros.ros import wiring
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    node = SimpleNamespace(NAME='reference')
    with pytest.raises(wiring.GraphError, match="says reference publishes no 'torque_cmd'"):
        wiring.publisher(node, JointState, 'torque_cmd')
    with pytest.raises(wiring.GraphError, match='is std_msgs/msg/Float64'):
        wiring.publisher(node, JointState, 'speed_ref')
    with pytest.raises(wiring.GraphError, match="says reference subscribes no 'odom'"):
        wiring.subscription(node, Float64, 'odom', print)


def endpoints(entities, own=()):
    """Return {(topic, depth, reliable, latched, quiet)} of rclpy publishers/subscriptions."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    return {(e.topic_name.lstrip('/'), e.qos_profile.depth,
             e.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
             e.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
             not e.event_handlers) for e in entities if e.topic_name not in own}


def described(table):
    return {(e.topic, e.depth, e.reliable, e.latched, e.quiet) for e in table}


class FakeServer:
    """The viewer's Rerun server, not started."""

    grpc_url = url = 'rerun+http://127.0.0.1:1/proxy'

    def __init__(self, *args, **options):
        pass

    def start(self):
        pass

    def alive(self):
        return True

    def stop(self):
        pass


@pytest.mark.graph
@pytest.mark.parametrize('name', list(graph.NODES))
def test_a_node_publishes_and_subscribes_exactly_what_the_table_says(name, monkeypatch,
                                                                     tmp_path):
    import importlib
    import rclpy
    from rclpy.parameter import Parameter
    entry = graph.NODES[name]
    module = importlib.import_module(entry.module)
    overrides = []
    if 'time_mode' in {s.name for s in declarations.NODES[name]}:
        overrides.append(Parameter('time_mode', Parameter.Type.STRING, 'lockstep'))
    if name == 'recorder':      # a bag of its own; its signal handlers not this process's
        overrides += [Parameter('path', Parameter.Type.STRING, str(tmp_path / 'bag')),
                      Parameter('announce', Parameter.Type.BOOL, False)]
        monkeypatch.setattr(module.signal, 'signal', lambda *args: None)
    if name == 'viewer':
        monkeypatch.setattr(module.live, 'Server', FakeServer)
        monkeypatch.setattr(module.live, 'Sink', lambda *args: SimpleNamespace(
            flush=lambda timeout: None))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domains.of_this_test())
    try:
        node = getattr(module, entry.node_class)(context=context, parameter_overrides=overrides)
        if name == 'markers':     # its state subscriptions exist while it is watched
            monkeypatch.setattr(node.publisher, 'get_subscription_count', lambda: 1)
            node.follow_watchers()
        try:
            assert endpoints(node.publishers, RCLPY_OWN) == described(entry.publishes)
            expected = described(entry.subscribes)
            if entry.sim_time[0]:
                expected |= described([graph.SIM_TIME_CLOCK])
            assert endpoints(node.subscriptions) == expected
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.graph
def test_the_worked_example_of_a_new_topic_in_the_docs_is_what_the_tables_take(monkeypatch):
    # docs/development.md's three lines: the catalogue's row, the plant's endpoint, the
    # node's publisher; applied to the tables, the plant makes the publisher with its QoS.
    import dataclasses
    import pathlib
    import re
    import rclpy
    from bike_lean_ros.ros import wiring
    from std_msgs.msg import Bool
    text = (pathlib.Path(__file__).parents[1] / 'docs' / 'development.md').read_text()
    block = re.search(r'<!-- worked example: test/test_graph_table.py -->\n```python\n(.*?)```',
                      text, re.S).group(1)
    topic_row, endpoint_row, node_line = [line for line in block.splitlines()
                                          if not line.startswith('#')]
    topic = eval(topic_row, {'Topic': topics.Topic})
    monkeypatch.setitem(topics.BY_NAME, topic.name, topic)
    monkeypatch.setitem(topics.TYPES, topic.name, topic.msgtype)
    plant = graph.NODES['plant']
    monkeypatch.setitem(graph.NODES, 'plant', dataclasses.replace(
        plant, publishes=plant.publishes + (eval(endpoint_row, {'Endpoint': graph.Endpoint}),)))
    assert '`lean_alarm` 10' in graph.markdown()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domains.of_this_test())
    try:
        node = rclpy.create_node('plant', context=context)
        node.NAME = 'plant'
        exec(node_line.strip(), {'wiring': wiring, 'Bool': Bool}, {'self': node})
        assert endpoints(node.publishers, RCLPY_OWN) == {('lean_alarm', 10, True, False, True)}
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
