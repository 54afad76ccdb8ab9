"""
The start every node of the package shares, in one place: the preamble of its constructor.

`begin(node)` runs it for a node whose class names itself (`NAME`, a key of the tables of
`ros/declarations.py`), right after `Node.__init__`:

- `exit_status` None (`ros/runtime.py` ends the process with it once set);
- the sim-time rule: use_sim_time held at the value of `declarations.SIM_TIME`, refused
  otherwise at the start and live;
- the bicycle's parameters, read-only, for the nodes of `declarations.BICYCLE_NODES`;
- the node's own parameters, its table of `declarations.NODES` in its order, each declared
  with its descriptor (range, read-only flag); time_mode first and on its own, then the
  others each checked on its own or together by `validate(values)`;
- `warn`: warnings throttled per kind (`node_parameters.Warnings`);
- with `diagnostics`: `diag_pub` on `diagnostics` (the graph's table: ros/wiring.py) and a
  timer that calls the node's `publish_diagnostics()` every DIAGNOSTICS_PERIOD wall seconds.

A bad parameter raises ParameterError, which `runtime.run` turns into one line and exit 2.
"""

from bike_lean_ros.ros import declarations, node_parameters, wiring
from diagnostic_msgs.msg import DiagnosticArray

DIAGNOSTICS_PERIOD = 1.0   # [s wall] between a node's diagnostics (and at once on a change)


def begin(node, validate=None, diagnostics=False):
    """Run the preamble on `node`; return (its BicycleParameters or None, {name: value})."""
    node.exit_status = None
    node_parameters.hold_sim_time(node)
    bicycle = (node_parameters.declare_bicycle_parameters(node)
               if node.NAME in declarations.BICYCLE_NODES else None)
    table = declarations.NODES[node.NAME]
    values = {}
    if table and table[0] is declarations.TIME_MODE:
        values['time_mode'] = node_parameters.declare_time_mode(node)
        table = table[1:]
    values.update(node_parameters.declare_settings(node, table, validate=validate))
    node.warn = node_parameters.Warnings(node.get_logger())
    if diagnostics:
        node.diag_pub = wiring.publisher(node, DiagnosticArray, 'diagnostics')
        node.create_timer(DIAGNOSTICS_PERIOD, node.publish_diagnostics)
    return bicycle, values
