"""
What each node of a run gets: its ROS arguments, from the run and the graph's table.

Every node: its parameter files, the time mode, the scenario (`node_arguments`) and, for
the whole graph, the namespace and a relative clock (`graph_arguments`). Beyond those,
`extra` gives each node what this run asks of it: the plant its start gate (the
subscriptions of the run's other nodes that need its messages from tick 0, counted by
`ros/plant_gate.py` from the table) and its end; the recorder the bag and the topics whose
publishers it waits for; the controller its mode; the path follower its path. ROS-free.
"""

from bike_lean_ros.core import graph, topics
from bike_lean_ros.ros.plant_gate import CLOCK_SUBSCRIBERS, ODOM_SUBSCRIBERS, \
    STATE_SUBSCRIBERS


def node_arguments(node, params_dir, mode, scenario, extra=()):
    """Return the node's own ROS arguments: params files, time mode, scenario, extras."""
    arguments = ['--ros-args']
    for name in dict.fromkeys(('bicycle.yaml', 'controller.yaml', f'{node}.yaml')):
        path = params_dir / name
        if path.is_file():
            arguments += ['--params-file', str(path)]
    arguments += ['-p', f'time_mode:={mode}']
    if scenario and node in ('plant', 'reference'):
        arguments += ['-p', f'scenario:={scenario}']
    return arguments + list(extra)


def graph_arguments(namespace):
    """ROS arguments of every node of the graph: its namespace, its relative clock."""
    arguments = ['--ros-args', '-r', '/clock:=clock']
    return arguments + (['-r', f'__ns:={namespace}'] if namespace else [])


def node_list(run):
    """Return the nodes of the graph's own process (or processes) for `run`."""
    if run.path:
        return ('plant', 'controller', 'path_follower')
    return tuple(n for n in graph.RUN if not (n == 'reference' and run.no_reference)
                 and not (n == 'controller' and run.external))


def recorder_waits(run):
    """
    Return the topics whose publishers the run's recorder sees before the states.

    Every recorded topic that the run's nodes (with --controller external, yours in the
    controller's place) publish from their start, by the graph's table, but the states
    themselves: subscribed last, so that the bag has everything of tick 0.
    """
    nodes = [*node_list(run), *(['controller'] if run.external else []),
             *([] if run.no_markers else ['markers'])]
    waits = {endpoint.topic for name in nodes for endpoint in graph.NODES[name].publishes
             if endpoint.when in ('', run.mode)}
    return sorted(waits & set(topics.RECORDED) - {'joint_states', 'odom'})


def extra(run, node):
    """Return the arguments that `run` gives `node` beyond every node's."""
    if node == 'plant':
        return plant_arguments(run)
    if node == 'recorder':
        return ['-p', f'path:={run.record}', '-p', f'wait_for:={",".join(recorder_waits(run))}',
                '-p', 'announce:=false']
    if node in ('controller', 'path_follower') and run.path:
        from bike_lean_ros.bringup import path_run
        return path_run.node_arguments(node, run)
    return ['-p', f'mode:={run.controller}'] if node == 'controller' and run.controller \
        else []


def members(run):
    """Return the nodes of the run that need the plant's messages from tick 0."""
    found = ['controller']
    if run.references:      # the reference node, or in lockstep whoever sends the references
        found.append('reference')
    if run.path:
        found.append('path_follower')
    if run.record:
        found.append('recorder')
        # The markers node takes the states only while someone watches `markers`: here the
        # recorder does, from tick 0. Unwatched it needs nothing from the plant.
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


def plant_arguments(run):
    """Return the plant's parameters for `run` as ROS arguments: -p name:=value, ..."""
    arguments = []
    for name, value in parameters(run).items():
        arguments += ['-p', f'{name}:={value}']
    return arguments
