"""What the benchmark reads from the log of a bringup run: the start of the plant, its parts."""

import pathlib
import re

STARTED = re.compile(r'\[(\d+\.\d+)\] \[[^\]]*plant\]: started: publishing tick 0')


def started_at(log_path):
    """Return the wall time (time.time) of the plant's 'started: publishing tick 0', or None."""
    try:
        match = STARTED.search(pathlib.Path(log_path).read_text(errors='replace'))
    except OSError:
        return None
    return float(match.group(1)) if match else None


# The first log line of each node of a run (rclpy's stamps: the system clock), in the order
# bringup builds them (ros/nodes/*.py each log one line once built; the plant last).
FIRST_LINES = {node: re.compile(rf'\[(\d+\.\d+)\] \[[^\]]*{node}\]: ')
               for node in ('controller', 'plant')}
# The parts of a start-up, from the log: (key, what it holds).
STARTUP_PARTS = (
    ('to_controller_s', 'to the controller built: Python, the imports (rclpy, numpy), '
     'rclpy.init, the LQR design of the controller and its stability envelope (read back '
     'when computed before)'),
    ('to_plant_s', 'the reference node and the plant built (model, initial state)'),
    ('gate_s', 'the start gate of the plant: discovery settling (at least 0.3 s) beside the '
     'load of the compiled kernels (a thread; ahead of time: no numba)'))


def startup_parts(log_path, wall_start, started):
    """
    Return {part: seconds} of a one-process run's start-up (STARTUP_PARTS).

    {} if a line is missing. A process per node builds them at once: no parts.
    """
    try:
        text = pathlib.Path(log_path).read_text(errors='replace')
    except OSError:
        return {}
    found = {node: pattern.search(text) for node, pattern in FIRST_LINES.items()}
    if not all(found.values()) or started is None:
        return {}
    controller, plant = (float(found[n].group(1)) for n in ('controller', 'plant'))
    return {'to_controller_s': controller - wall_start, 'to_plant_s': plant - controller,
            'gate_s': started - plant}
