"""
The graph: which nodes there are, and what each publishes and subscribes with which QoS.

One ROS-free table, `NODES`: each node's name (its parameter table in
`ros/declarations.py` and its `ros2 run` name in `ros/executables.py` are keyed by it), its
module and class, its sim-time rule (the value use_sim_time must keep, and why: a node on
/clock has rclpy's time source subscribe to it as well, `clock_subscriptions`), and its
publications and subscriptions, each an `Endpoint`: the topic's
relative name (a topic of `core/topics.py`), the history depth (keep last), reliable or best
effort, volatile or latched (transient local), quiet (no QoS event handlers: the graph's own
topics) or not (a user's input, where an incompatible publisher is reported), and when the
node has it (`when`, in words; empty: always). The nodes create their publishers and
subscriptions from it through `ros/wiring.py`, which refuses one the table does not list; a
test starts the nodes and compares what they have with the table. What follows from it is
derived, not restated: the plant's start gate counts the subscriptions of a run's nodes
(`subscriptions`), bringup builds and spawns the nodes by their module and class, and the
nodes of a default run (`RUN`) are bringup's and the benchmark's.
"""

from dataclasses import dataclass
import sys

from bike_lean_ros.core import topics

TICK = topics.TICK_DEPTH     # the per-tick topics' depth: a lockstep burst is never dropped


@dataclass(frozen=True)
class Endpoint:
    """A publication or subscription of one node: topic, QoS and when it has it."""

    topic: str                  # relative name, a key of topics.BY_NAME
    depth: int                  # history: keep last `depth`
    reliable: bool = True       # else best effort (a viewer that may drop)
    latched: bool = False       # durability transient local (a late joiner gets the last)
    quiet: bool = True          # no QoS event handlers (False: a user's input, reported)
    when: str = ''              # the condition in words ('lockstep'); empty: always


@dataclass(frozen=True)
class Node:
    """One node of the package: where it is and what it publishes and subscribes."""

    name: str                   # node name, executable name, parameter table key
    module: str                 # bike_lean_ros.ros.nodes.<name>
    node_class: str
    publishes: tuple
    subscribes: tuple
    sim_time: tuple = (False, '')   # (the value use_sim_time keeps, why): refused otherwise

    def publication(self, topic):
        """Return the Endpoint of its publication of `topic`; KeyError if it has none."""
        return _find(self.publishes, topic, self.name, 'publishes')

    def subscription(self, topic):
        """Return the Endpoint of its subscription to `topic`; KeyError if it has none."""
        return _find(self.subscribes, topic, self.name, 'subscribes')


def _find(endpoints, topic, node, verb):
    for endpoint in endpoints:
        if endpoint.topic == topic:
            return endpoint
    raise KeyError(f'the graph table (core/graph.py) says {node} {verb} no {topic!r}')


_DIAGNOSTICS_OUT = Endpoint('diagnostics', topics.BY_NAME['diagnostics'].depth)
_DIAGNOSTICS_IN = Endpoint('diagnostics', 10, when="to follow the plant's resets")
_REFERENCES_OUT = (Endpoint('yaw_rate_ref', 10), Endpoint('speed_ref', 10),
                   Endpoint('reference', TICK, when='lockstep'))
_PATH = Endpoint('path', 1, latched=True)
_VIEWED = {'reliable': False, 'when': 'per graph viewed, under its namespace'}

NODES = {node.name: node for node in (
    Node('plant', 'bike_lean_ros.ros.nodes.plant', 'PlantNode',
         publishes=(Endpoint('clock', TICK), Endpoint('joint_states', TICK),
                    Endpoint('odom', TICK), _DIAGNOSTICS_OUT),
         subscribes=(Endpoint('torque_cmd', TICK, quiet=False),
                     Endpoint(topics.PROGRESS, 1, when='to hold its step for a recorder'),
                     Endpoint('clock', 1, when="until its tick 0: another plant's (another "
                              "graph's)")),
         sim_time=(False, 'the plant publishes the clock; it cannot run on one')),
    Node('controller', 'bike_lean_ros.ros.nodes.controller', 'ControllerNode',
         publishes=(Endpoint('torque_cmd', TICK), _DIAGNOSTICS_OUT),
         subscribes=(Endpoint('joint_states', 10), Endpoint('odom', 10),
                     Endpoint('yaw_rate_ref', 10, quiet=False),
                     Endpoint('speed_ref', 10, quiet=False), Endpoint('cmd_vel', 10, quiet=False),
                     Endpoint('reference', 100, when='lockstep'), _DIAGNOSTICS_IN),
         sim_time=(False, 'the controller takes simulation time from the stamps of the '
                   'states it answers; its timers are wall-clock')),
    Node('reference', 'bike_lean_ros.ros.nodes.reference', 'ReferenceNode',
         publishes=_REFERENCES_OUT, subscribes=(Endpoint('clock', 100),),
         sim_time=(False, 'the reference node takes simulation time from the clock messages '
                   'it subscribes to; it has no timer')),
    Node('path_follower', 'bike_lean_ros.ros.nodes.path_follower', 'PathFollowerNode',
         publishes=(*_REFERENCES_OUT, _DIAGNOSTICS_OUT),
         subscribes=(Endpoint('path', 1, latched=True, quiet=False), Endpoint('odom', 10),
                     _DIAGNOSTICS_IN),
         sim_time=(False, 'the path follower takes simulation time from the stamps of '
                   'odom; its timers are wall-clock')),
    Node('markers', 'bike_lean_ros.ros.nodes.markers', 'MarkersNode',
         publishes=(Endpoint('markers', 300, quiet=False),),
         subscribes=(Endpoint('joint_states', TICK, when='while markers has a subscriber'),
                     Endpoint('odom', TICK, when='while markers has a subscriber')),
         sim_time=(False, 'the markers node takes simulation time from the stamps of the '
                   'states; its timers are wall-clock')),
    Node('recorder', 'bike_lean_ros.ros.nodes.recorder', 'RecorderNode',
         publishes=(Endpoint(topics.PROGRESS, topics.BY_NAME[topics.PROGRESS].depth,
                             quiet=False),),
         subscribes=tuple(Endpoint(name, TICK, quiet=False) for name in topics.RECORDED),
         sim_time=(True, 'the recorder stamps every message with the simulation time of '
                   'clock')),
    Node('viewer', 'bike_lean_ros.ros.nodes.viewer', 'ViewerNode', publishes=(),
         subscribes=(Endpoint('joint_states', 10, **_VIEWED), Endpoint('odom', 10, **_VIEWED),
                     Endpoint('reference', 10, **_VIEWED),
                     Endpoint('yaw_rate_ref', 10, when=_VIEWED['when']),
                     Endpoint('speed_ref', 10, when=_VIEWED['when']),
                     Endpoint('path', 1, latched=True, when=_VIEWED['when'])),
         sim_time=(False, 'the viewer takes simulation time from the stamps of the states; '
                   'its timers are wall-clock')),
)}
# The nodes of a default run (bringup without --path, --no-reference or --controller
# external), in the graph's one process; the markers and the recorder run beside it.
RUN = ('plant', 'controller', 'reference')
# rclpy's time source on a node with use_sim_time: one /clock subscription more.
SIM_TIME_CLOCK = Endpoint('clock', 1, reliable=False, quiet=False,
                          when="use_sim_time: rclpy's time source")


def subscriptions(name, topic):
    """Return how many subscriptions node `name` holds on `topic` (its time source's too)."""
    node = NODES[name]
    own = sum(endpoint.topic == topic for endpoint in node.subscribes)
    return own + int(topic == SIM_TIME_CLOCK.topic and node.sim_time[0])


def markdown():
    """Return docs/graph.md: each node's publications and subscriptions, from the table."""
    lines = ['<!-- Generated by `python -m bike_lean_ros.core.graph --markdown > '
             'docs/graph.md` from bike_lean_ros/core/graph.py; do not edit. -->', '',
             '# The graph', '',
             'Every node of the package with what it publishes and subscribes: the topic '
             '(its type and meaning: [topics.md](topics.md)), the history depth (keep last; '
             'reliable and volatile unless it says best effort or latched) and when the node '
             'has it. The nodes make their publishers and subscriptions from this table '
             '(`ros/wiring.py`), and a test compares what each node has with it. Their '
             'parameters: [parameters.md](parameters.md).', '',
             '| node | executable | publishes | subscribes |', '|---|---|---|---|']

    def cell(endpoints):
        return '<br>'.join(
            f'`{e.topic}` {e.depth}{"" if e.reliable else " best effort"}'
            f'{" latched" if e.latched else ""}{f" ({e.when})" if e.when else ""}'
            for e in endpoints) or '-'
    for node in NODES.values():
        lines.append(f'| {node.name} | `ros2 run bike_lean_ros {node.name}` | '
                     f'{cell(node.publishes)} | {cell(node.subscribes)} |')
    return '\n'.join(lines) + '\n'


if __name__ == '__main__':
    if sys.argv[1:] != ['--markdown']:
        sys.exit('usage: python -m bike_lean_ros.core.graph --markdown')
    sys.stdout.write(markdown())
