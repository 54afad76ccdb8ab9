"""
The plant's parameters for a run that bringup describes: its start gate, its path, its end.

The plant holds simulation time at 0 until the controller (a torque_cmd publisher) and the
subscribers of its state and clock that the run's other nodes need from tick 0 are matched
(`start_*` parameters; see `ros/nodes/plant.py`). Which they are follows from the run
(`ros/run_description.RunDescription`); the plant's own rules are here, so that bringup
passes the run and never counts another node's subscriptions. ROS-free and light: bringup
imports it before any node.
"""

# The subscriptions each of the run's other nodes holds on the plant's topics. The
# controller is bringup's or, with --controller external, yours: one joint_states and odom
# subscription either way (docs/your-controller.md).
STATE_SUBSCRIBERS = {'controller': 1, 'recorder': 1, 'markers': 1}   # joint_states and odom
ODOM_SUBSCRIBERS = {'path_follower': 1}                            # odom alone, besides
# The recorder follows /clock twice: its own subscription and its use_sim_time's.
CLOCK_SUBSCRIBERS = {'reference': 1, 'recorder': 2}


def members(run):
    """Return the nodes of the run that need the plant's messages from tick 0."""
    found = ['controller']
    if run.references:      # the reference node, or in lockstep whoever sends the references
        found.append('reference')
    if run.path:
        found.append('path_follower')
    if run.record:
        found.append('recorder')
    if not run.no_markers:
        found.append('markers')
    return found


def parameters(run):
    """Return the plant's ROS parameters {name: value} for `run`: gate, path and end."""
    present = members(run)
    state = sum(STATE_SUBSCRIBERS.get(m, 0) for m in present)
    values = {
        'start_subscribers': state,
        'start_odom_subscribers': (state + sum(ODOM_SUBSCRIBERS.get(m, 0) for m in present)
                                   if run.path else 0),
        'start_clock_subscribers': sum(CLOCK_SUBSCRIBERS.get(m, 0) for m in present),
    }
    if run.path:
        values['path'] = run.path
    if run.duration is not None:
        values['end_time'] = float(run.duration)
    return values


def arguments(run):
    """Return the plant's parameters for `run` as ROS arguments: -p name:=value, ..."""
    arguments = []
    for name, value in parameters(run).items():
        arguments += ['-p', f'{name}:={value}']
    return arguments
