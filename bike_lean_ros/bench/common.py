"""Constants, the table's rows, the machine and the set-up that every benchmark item uses."""

from dataclasses import dataclass
import math
import os
import pathlib
import platform
import sys
import time

from bike_lean_ros.control import config, designs
from bike_lean_ros.control import scenario as scenarios
from bike_lean_ros.core import graph, paths
from bike_lean_ros.model import warm_up
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
import numpy as np

PAPER_DURATION = 8.0        # [s] the paper scenario
FREE_DURATION = 10.0        # [s] the torque-free run
FREE_SPEED = 5.0            # [m/s]
FREE_DT = 0.01              # [s]
DESIGN_SPEED = 7.0          # [m/s]
PING_COUNT = 2000
LATE = 1.5                  # an inter-arrival above LATE periods is a late tick
SOAK_DURATION = 600.0       # [s]
SOAK_SAMPLE = 10.0          # [s wall] between memory samples
SOAK_SEED = 6
SOAK_INTERVAL = (2.0, 5.0)  # [s wall] between cmd_vel changes
SOAK_SPEEDS = (4.0, 8.0)    # [m/s]
SOAK_YAW_RATES = (-0.2, 0.2)  # [rad/s] REP 103
JOINT_NAMES = ('steer', 'rider_lean', 'rear_wheel', 'front_wheel')
GRAPH_NODES = graph.RUN       # the processes of a per-node run's graph
PAPER_REPEATS = 5
BUSY = 2                    # CPU-bound processes beside the loaded paced run
EXECUTOR_NAMES = {'events': 'EventsExecutor', 'single': 'SingleThreadedExecutor'}

# Item 7: every control rate at every duration (the --quick grid is a corner of it).
GROWTH_GRID = {
    'full': {'rates': (100.0, 200.0, 500.0, 1000.0), 'durations': (8.0, 80.0, 800.0)},
    'quick': {'rates': (100.0, 200.0), 'durations': (8.0,)},
}
# Durations [s simulated] of the graph runs: lockstep (the 8 s of `bash scripts/main`) and
# lockstep_long, paced (quiet, and beside BUSY busy processes), realtime and its reference
# timer (ticker), per_node (the paced run with a process per node, for RSS and CPU);
# whole_pairs: lockstep bringup and `simulate` as whole processes, in turn.
SIZES = {
    'full': {'calls': 2000, 'repeats': 7, 'pings': PING_COUNT, 'schedule': True,
             'lockstep': 8.0, 'lockstep_long': 60.0, 'paced': 60.0, 'realtime': 60.0,
             'ticker': 60.0, 'per_node': 20.0, 'whole_pairs': 5},
    'quick': {'calls': 300, 'repeats': 3, 'pings': 300, 'schedule': True,
              'lockstep': 8.0, 'lockstep_long': 10.0, 'paced': 10.0, 'realtime': 10.0,
              'ticker': 10.0, 'per_node': 5.0, 'whole_pairs': 2},
}
GRAPH_RUNS = ('lockstep_long', 'paced', 'realtime', 'ticker', 'per_node')


class BenchError(RuntimeError):
    """A benchmark step that could not be measured (a process failed); the message says why."""


class ShortRun(BenchError):
    """A run that ended before the probe saw enough of it (its subscriptions came late)."""


# Longer runs after a ShortRun. A probe started before the graph is matched only when the
# graph's participant hears of it: up to the probe's announcement period (250 ms under the
# graph's Fast DDS profile, which the bench's probes take; 3 s under a profile of your own),
# while a quick machine runs a 36 s lockstep bicycle in 5 s wall; 27x the asked duration
# at the most.
RETRIES = 3
LONGER = 3.0         # each retry runs this many times longer


def long_enough(name, duration, run):
    """
    Return `run(duration)`, run again LONGER times as long after each ShortRun (RETRIES).

    A probe's subscriptions are matched only some time after a graph starts (discovery:
    seconds on a loaded machine) and a lockstep run is as short as the machine is fast, so
    the run length follows the machine: figures say which duration they are of.
    """
    for attempt in range(RETRIES + 1):
        try:
            return run(duration, attempt)
        except ShortRun as short:
            if attempt == RETRIES:
                raise
            log(f'{name}: {short}; again, {LONGER:g}x as long (--duration '
                f'{duration * LONGER:g})')
            duration *= LONGER
    raise AssertionError('unreachable')


@dataclass
class Row:
    """One line of the table: a measured value beside its reference and their ratio."""

    item: str
    label: str
    value: float
    unit: str
    reference: str = ''
    reference_value: float = math.nan
    ratio: float = math.nan
    note: str = ''

    def as_dict(self):
        """Return the row as a JSON-ready dict (NaN as None)."""
        out = dict(self.__dict__)
        for key in ('value', 'reference_value', 'ratio'):
            out[key] = None if not math.isfinite(out[key]) else float(out[key])
        return out


def row(item, label, value, unit, reference='', reference_value=math.nan, note=''):
    """Build a Row whose ratio is value / reference_value."""
    ratio = value / reference_value if reference_value and math.isfinite(
        reference_value) else math.nan
    return Row(item, label, float(value), unit, reference, float(reference_value), ratio, note)


def log(message):
    """Progress on stderr (the table goes to stdout)."""
    print(f'bench: {message}', file=sys.stderr, flush=True)


# -- the machine ---------------------------------------------------------------------------
def machine():
    """Return CPU model, core counts, load and the versions that the figures depend on."""
    import scipy
    cpu = platform.processor() or 'unknown'
    try:
        for line in pathlib.Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                cpu = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {
        'cpu': cpu, 'cores': os.cpu_count(), 'usable_cores': usable,
        'load_average': list(os.getloadavg()),
        'python': platform.python_version(), 'numpy': np.__version__,
        'scipy': scipy.__version__, 'platform': platform.platform(),
    }


def machine_lines(info):
    """Return the lines printed above the table."""
    load = ', '.join(f'{v:.2f}' for v in info['load_average'])
    return [f'- CPU: {info["cpu"]}',
            f'- cores: {info["cores"]} ({info["usable_cores"]} usable by this process); '
            f'load average at start {load}',
            f'- Python {info["python"]}, numpy {info["numpy"]}, scipy {info["scipy"]}; '
            f'{info["platform"]}']


# -- setup ---------------------------------------------------------------------------------
def setup():
    """
    Return the paper's model (leaning rider), the default controller settings, params.

    Loads the compiled kernels first (numba's cache) and the design of the graph's
    controller (`control.designs`), so that no timing includes compiling or designing.
    """
    seconds = warm_up.warm_up()
    log(f'compiled kernels ready in {seconds:.1f} s')
    parameters = BicycleParameters.from_yaml(paths.config_file('bicycle.yaml'))
    settings = config.load(paths.config_file('controller.yaml'))
    model = Bicycle(parameters)
    designs.designed(model, settings)
    return model, dict(settings, mode='lqr'), parameters


def paper_scenario(parameters, duration=PAPER_DURATION):
    """Return the paper scenario, run for `duration` [s]."""
    play = scenarios.load(paths.config_file('scenarios/paper.yaml'), parameters['rR'])
    play.duration = duration
    return play


def best_per_call(functions, number, repeats):
    """Seconds per call of each function: best of `repeats` runs of `number`, interleaved."""
    best = [math.inf] * len(functions)
    for _ in range(repeats):
        for i, function in enumerate(functions):
            start = time.perf_counter()
            for _ in range(number):
                function()
            best[i] = min(best[i], (time.perf_counter() - start) / number)
    return best


def timed(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


# -- the table -------------------------------------------------------------------------------
def fmt(value):
    """Format a number for the table (3 significant digits, no exponent above 1e-3)."""
    if value is None or not math.isfinite(value):
        return '-'
    magnitude = abs(value)
    if magnitude == 0:
        return '0'
    if magnitude >= 100:
        return f'{value:.0f}'
    if magnitude >= 0.001:
        return f'{value:.3g}'
    return f'{value:.2e}'


def table(rows):
    """Return the Markdown table of the rows."""
    lines = ['| # | measured | value | unit | reference (measured in this run unless noted) | '
             'reference | ratio | notes |', '|---|---|---:|---|---|---:|---:|---|']
    for r in rows:
        lines.append(f'| {r.item} | {r.label} | {fmt(r.value)} | {r.unit} | {r.reference} | '
                     f'{fmt(r.reference_value)} | {fmt(r.ratio)} | {r.note} |')
    return '\n'.join(lines)
