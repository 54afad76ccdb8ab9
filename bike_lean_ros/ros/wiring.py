"""
A node's publishers and subscriptions, made from the graph's table (core/graph.py).

`publisher(node, JointState, 'torque_cmd')` and `subscription(node, JointState,
'joint_states', callback)` look the endpoint up in the table under the node's `NAME`, check
the message type against the topic catalogue, and create it with the table's depth,
reliability, durability and event handlers. An endpoint the table does not list for the
node, or a type other than the catalogue's, raises GraphError: the table is what the node
does. `prefix` puts the topic under a namespace (the viewer follows several graphs).
"""

from bike_lean_ros.core import graph, topics
from bike_lean_ros.ros import messages
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


class GraphError(KeyError):
    """A node made an endpoint that the graph's table does not list."""


def qos(endpoint):
    """Return the rclpy QoSProfile of a table's Endpoint."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=endpoint.depth,
        reliability=(ReliabilityPolicy.RELIABLE if endpoint.reliable
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if endpoint.latched
                    else DurabilityPolicy.VOLATILE))


def msgtype(message_class):
    """Return the ROS name of a message class: 'sensor_msgs/msg/JointState'."""
    return f'{message_class.__module__.split(".")[0]}/msg/{message_class.__name__}'


def _endpoint(node, message_class, topic, kind):
    try:
        entry = graph.NODES[node.NAME]
        endpoint = getattr(entry, kind)(topic)
    except KeyError as error:
        raise GraphError(str(error).strip('"')) from None
    if msgtype(message_class) != topics.TYPES[topic]:
        raise GraphError(f'{node.NAME}: {topic} is {topics.TYPES[topic]} (core/topics.py), '
                         f'not {msgtype(message_class)}')
    return endpoint


def publisher(node, message_class, topic, prefix=''):
    """Create the node's publisher of `topic` as the table says."""
    endpoint = _endpoint(node, message_class, topic, 'publication')
    events = {'event_callbacks': messages.QUIET_PUBLISHER} if endpoint.quiet else {}
    return node.create_publisher(message_class, prefix + topic, qos(endpoint), **events)


def subscription(node, message_class, topic, callback, prefix='', raw=False, info=False):
    """Create the node's subscription to `topic` as the table says (`info`: with rmw's)."""
    endpoint = _endpoint(node, message_class, topic, 'subscription')
    events = {'event_callbacks': messages.QUIET_SUBSCRIPTION} if endpoint.quiet else {}
    if info:
        from bike_lean_ros.ros.runtime import subscribe_with_info
        return subscribe_with_info(node, message_class, prefix + topic, callback,
                                   qos(endpoint), raw=raw, **events)
    return node.create_subscription(message_class, prefix + topic, callback, qos(endpoint),
                                    raw=raw, **events)
