"""
`bike-lean bench`: one table of how fast and how steady the simulator is on this machine.

Every figure is measured in the same run, each timing beside a reference measured alongside
it (or, where the reference is a definition such as real time, that definition), and the
ratio of the two:

1. the state derivative against a `sympy.lambdify(..., cse=True)` evaluation of the same
   equations of motion, freshly derived with `codegen.generate_eom.derive()` (nothing is
   cached across runs), both through the same numeric elimination;
2. the 8 s paper scenario without ROS (lqr at 200 Hz), one LQR design, the 91-point
   gain schedule;
3. the 10 s torque-free simulation of the rigid-rider bicycle at 5 m/s;
4. the lockstep graph (bringup, one process on EventsExecutor, the default): wall time per
   control tick against the bare rclpy round trip of one JointState between two processes
   on EventsExecutor (and on SingleThreadedExecutor, for context; the graph on that
   executor and with a process per node too); the wall time of `bash scripts/main`
   (`bringup --mode lockstep --duration 8`) and of a 60 s run, start-up included, against
   real time; the start-up, bringup's start to the plant's first tick;
5. the paced graph at 200 Hz, quiet and beside two CPU-bound processes (the achieved real
   time factor, falls, zero-torque and late ticks), and the realtime graph: late ticks and
   jitter of its /clock against a bare rclpy 200 Hz wall timer in its own process,
   measured the same way;
6. the whole graph's resident memory (one process: bringup's; a process per node for
   comparison) and CPU per simulated second, of the one process and of each node's own;
7. how cost grows with control rate and duration (and a log-log PNG with --out);
8. the start of the command line: `bike-lean --help` against `python -c 'import rclpy'`.

`--soak` adds the 10-minute realtime soak of issue 6 (random seeded cmd_vel references,
memory sampled every 10 s). ROS processes run with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
(unless set) in the ROS_DOMAIN_ID of the environment (default 0), and are always stopped
by their process ids. The references of items 4-6 are bare rclpy processes (HELPER: rclpy
and the message packages only, none of this package). `--quick` and `--graph-seconds`
shorten the graph runs.
"""

import contextlib
from dataclasses import dataclass
import json
import math
import os
import pathlib
import platform
import random
import re
import signal
import subprocess
import sys
import tempfile
import time

from bike_lean_ros import bags, paths, sim
from bike_lean_ros.control import config, modes
from bike_lean_ros.control import scenario as scenarios
from bike_lean_ros.control.lqr import design_lqr
from bike_lean_ros.model import _generated_eom as eom
from bike_lean_ros.model import bicycle, linear
from bike_lean_ros.model.bicycle import Bicycle, kernels
from bike_lean_ros.model.parameters import BicycleParameters
import control
import numpy as np

PAPER_DURATION = 8.0        # [s] the paper scenario
FREE_DURATION = 10.0        # [s] torque-free run of issue 2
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
GRAPH_NODES = ('plant', 'controller', 'reference')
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
# timer (ticker), per_node (the paced run with a process per node, for RSS and CPU).
SIZES = {
    'full': {'calls': 2000, 'repeats': 7, 'pings': PING_COUNT, 'schedule': True,
             'lockstep': 8.0, 'lockstep_long': 60.0, 'paced': 60.0, 'realtime': 60.0,
             'ticker': 30.0, 'per_node': 20.0},
    'quick': {'calls': 300, 'repeats': 3, 'pings': 300, 'schedule': True,
              'lockstep': 8.0, 'lockstep_long': 10.0, 'paced': 10.0, 'realtime': 10.0,
              'ticker': 5.0, 'per_node': 5.0},
}
GRAPH_RUNS = ('lockstep_long', 'paced', 'realtime', 'ticker', 'per_node')


class BenchError(RuntimeError):
    """A benchmark step that could not be measured (a process failed); the message says why."""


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

    Loads the compiled kernels first (numba's cache), so that no timing includes that.
    """
    seconds = kernels().warm_up()
    log(f'compiled kernels ready in {seconds:.1f} s')
    parameters = BicycleParameters.from_yaml(paths.config_file('bicycle.yaml'))
    settings = config.load(paths.config_file('controller.yaml'))
    return Bicycle(parameters), dict(settings, mode='lqr'), parameters


def paper_scenario(parameters, duration=PAPER_DURATION):
    """Return the paper scenario, run for `duration` [s]."""
    play = scenarios.load(paths.config_file('scenarios/paper.yaml'), parameters['rR'])
    play.duration = duration
    return play


def _best_per_call(functions, number, repeats):
    """Seconds per call of each function: best of `repeats` runs of `number`, interleaved."""
    best = [math.inf] * len(functions)
    for _ in range(repeats):
        for i, function in enumerate(functions):
            start = time.perf_counter()
            for _ in range(number):
                function()
            best[i] = min(best[i], (time.perf_counter() - start) / number)
    return best


def _timed(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


# -- 1. the state derivative ---------------------------------------------------------------
def lambdified_terms():
    """
    Lambdify the generated terms from a fresh derivation, with common subexpressions.

    Returns the same functions, signatures and outputs (the non-zero entries, in the same
    order) as `_generated_eom.build(math...)`, but made by `sympy.lambdify(..., cse=True)`
    from `codegen.generate_eom.derive()`, and the seconds that derivation and lambdify took.
    """
    import sympy as sm
    from bike_lean_ros.codegen import generate_eom as gen

    start = time.perf_counter()
    model = gen.derive()
    derived = time.perf_counter()
    matrices = dict(zip(model['keys'], model['dynamics']))
    p = [sm.Symbol(n) for n in gen.PARAMETER_NAMES]
    yaw, lean, pitch, steer, rider = (sm.Symbol(n) for n in (
        'yaw', 'lean', 'pitch', 'steer', 'rider_lean'))
    configuration = [yaw, lean, pitch, steer, rider]
    rates = [sm.Symbol(n + '_d') for n in gen.COORDINATES]

    def entries(keys, nonzero):
        flat = [e for k in keys for e in matrices[k]]
        return [flat[i] for i in nonzero]

    def make(args, expressions):
        return sm.lambdify(args, expressions, modules='math', cse=True)

    height, slope = model['holonomic']
    terms = {
        'configuration_terms': make(configuration + [p], entries(
            ('J', 'K', 'constraint_matrix'), eom.CONFIGURATION_NONZERO)),
        'velocity_terms': make(configuration + rates + [p], entries(
            ('force_terms', 'constraint_rate'), eom.VELOCITY_NONZERO)),
        'holonomic': make([lean, pitch, steer, p], [height[0], slope[0]]),
        'heights': make([lean, pitch, steer, rider, p], list(model['heights'])),
    }
    return terms, derived - start, time.perf_counter() - derived


@contextlib.contextmanager
def terms_of(terms):
    """Run the model (real arithmetic) on other generated terms for the duration."""
    saved = bicycle._REAL
    bicycle._REAL = terms
    try:
        yield
    finally:
        bicycle._REAL = saved


def sample_state(model, speed=DESIGN_SPEED):
    """Return a state with every paper state non-zero (a turn at `speed`)."""
    state = model.upright_state(speed)
    for name, value in (('lean', 0.05), ('steer', 0.02), ('rider_lean', -0.03),
                        ('lean_rate', 0.1), ('steer_rate', -0.2), ('rider_lean_rate', 0.05),
                        ('yaw', 0.3)):
        state[sim.names.FULL_STATE_INDEX[name]] = value
    return state


def bench_state_derivative(model, number=2000, repeats=7):
    """Item 1: rows for the state derivative and the generated terms alone."""
    log('1. state derivative against sympy.lambdify(cse=True) of a fresh derivation')
    reference, derive_s, lambdify_s = lambdified_terms()
    # The reference evaluates lambdify's terms in the Python elimination (complex-step
    # capable, the model's reference path); ours is the call users make: compiled.
    python_model = Bicycle(model.parameters, rigid_rider=model.rigid_rider, compiled=False)
    state = sample_state(model)
    torques = (1.0, 0.5)
    ours = model.state_derivative(state, torques)
    with terms_of(reference):
        theirs = python_model.state_derivative(state, torques)

    def call_ours():
        model.state_derivative(state, torques)

    def call_python():
        python_model.state_derivative(state, torques)

    def call_reference():
        with terms_of(reference):
            python_model.state_derivative(state, torques)
    # The swap itself costs two attribute stores: time it too and take it off.

    def swap_only():
        with terms_of(reference):
            pass
    t_ours, t_python, t_ref, t_swap = _best_per_call(
        (call_ours, call_python, call_reference, swap_only), number, repeats)
    t_ref = max(t_ref - t_swap, 1e-12)
    agreement = float(np.max(np.abs(ours - theirs)) / np.max(np.abs(ours)))
    agreement = ('bitwise identical results' if agreement == 0.0 else
                 f'results agree to {agreement:.1e} (relative)')

    # The generated terms alone, at the same configuration and rates.
    q, rates = model.rates(state)
    c = bicycle._CONFIG_COORDINATES
    config_args = q[c].tolist()
    rate_args = rates.tolist()
    p = model._p
    gen = bicycle._REAL

    def terms(table):
        def evaluate():
            table['configuration_terms'](*config_args, p)
            table['velocity_terms'](*config_args, *rate_args, p)
        return evaluate
    g_ours, g_ref = _best_per_call((terms(gen), terms(reference)), number, repeats)
    best = f'best of {repeats} x {number} calls, interleaved'
    return [
        row('1', 'state derivative, one call (`Bicycle.state_derivative`)', t_ours * 1e6, 'us',
            'the terms from `sympy.lambdify(cse=True)` of `derive()` in the same numeric '
            'elimination, in Python', t_ref * 1e6,
            note=f'{best}; compiled with numba; {agreement}; the Python path with our '
            f'terms (complex step) {t_python * 1e6:.1f} us; issue 2 target < 50 us'),
        row('1', 'generated terms only (configuration + velocity terms)', g_ours * 1e6, 'us',
            'the same terms from `sympy.lambdify(cse=True)`', g_ref * 1e6,
            note=f'{best}; derive() took {derive_s:.1f} s, lambdify {lambdify_s:.1f} s'),
    ]


# -- 2. and 3. ROS-free simulation ---------------------------------------------------------
def bench_paper_scenario(model, settings, parameters, duration=PAPER_DURATION,
                         schedule=True):
    """Item 2: the paper scenario without ROS, one LQR design, the gain schedule."""
    log(f'2. the {duration:g} s paper scenario without ROS (lqr, '
        f'{settings["rate"]:g} Hz), LQR design, gain schedule')
    rate = settings['rate']
    controller = modes.build(model, settings)
    runs = [_timed(lambda: sim.closed_loop(model, controller, paper_scenario(
        parameters, duration), rate)) for _ in range(PAPER_REPEATS)]
    wall, result = min(runs, key=lambda run: run[0])
    ticks = len(result.rows) - 1
    rows = [
        row('2', f'paper scenario without ROS ({duration:g} s, lqr at {rate:g} Hz), wall time',
            wall, 's', 'real time (simulated time)', duration,
            note=f'best of {PAPER_REPEATS}; {ticks} ticks, {wall / ticks * 1e3:.3f} ms per tick; '
            f'{"FELL" if result.fallen else "upright"}'),
        row('2', 'paper scenario without ROS, multiple of real time', duration / wall,
            'x real time', 'target of issue 3 (not measured)', 100.0),
    ]
    repeats = 5
    design, bare = [], []
    for _ in range(repeats):
        seconds, lm = _timed(lambda: linear.linearize(model, DESIGN_SPEED))
        seconds_design, _ = _timed(lambda: design_lqr(lm, settings['output_weights'],
                                                      settings['input_weights']))
        design.append(seconds + seconds_design)
        q = np.diag(settings['output_weights'])
        qx = lm.G.T @ q @ lm.G
        bare.append(_timed(lambda: control.lqr(lm.A, lm.B, qx, np.diag(
            settings['input_weights'])))[0])
    one = min(design)
    rows.append(row('2', f'one LQR design at {DESIGN_SPEED:g} m/s (linearize + design_lqr)',
                    one * 1e3, 'ms', "`control.lqr` alone on the same A, B, G'QG, R",
                    min(bare) * 1e3, note=f'best of {repeats}'))
    if schedule:
        points = int(settings['schedule_speeds'][2])
        wall_schedule, gains = _timed(lambda: modes.design_schedule(model, settings))
        rows.append(row('2', f'gain schedule, {points} points (`modes.design_schedule`)',
                        wall_schedule, 's', f'{points} x one LQR design (above)',
                        points * one, note=f'{len(gains)} designs'))
    return rows, {'paper_wall': wall, 'paper_ticks': ticks}


def bench_torque_free(parameters, duration=FREE_DURATION, dt=FREE_DT):
    """Item 3: the torque-free rigid-rider run of issue 2."""
    log(f'3. {duration:g} s torque-free simulation (rigid rider, {FREE_SPEED:g} m/s, '
        f'dt {dt:g} s)')
    model = Bicycle(parameters, rigid_rider=True)
    state = model.upright_state(FREE_SPEED)
    state[sim.names.FULL_STATE_INDEX['lean_rate']] = 0.1
    wall, result = _timed(lambda: sim.run(model, state, duration, dt))
    energy = result.column('energy')
    drift = float(np.ptp(energy) / abs(energy[0]))
    return [row('3', f'torque-free simulation ({duration:g} s, rigid rider at {FREE_SPEED:g} '
                f'm/s, dt {dt:g} s), wall time', wall, 's', 'real time (simulated time)',
                duration, note=f'from lean rate 0.1 rad/s; energy drift {drift:.1e}; '
                f'{duration / wall:.1f}x real time')]


# -- 7. how cost grows ---------------------------------------------------------------------
def growth_points(grid):
    """Return the (rate [Hz], duration [s]) points of a growth grid: the full product."""
    return [(rate, duration) for rate in grid['rates'] for duration in grid['durations']]


def bench_growth(model, settings, parameters, grid):
    """Item 7: the ROS-free paper scenario over control rates and durations."""
    points = growth_points(grid)
    log(f'7. how cost grows: {len(points)} runs of the ROS-free paper scenario '
        f'({sum(r * d for r, d in points):.0f} ticks in all)')
    measured = []
    for rate, duration in points:
        controller = modes.build(model, dict(settings, rate=rate))
        log(f'   {rate:g} Hz, {duration:g} s')
        wall, result = _timed(lambda: sim.closed_loop(model, controller, paper_scenario(
            parameters, duration), rate))
        measured.append({'rate': rate, 'duration': duration,
                         'ticks': len(result.rows) - 1, 'wall': wall,
                         'fallen': bool(result.fallen)})
    base = min(measured, key=lambda m: (m['ticks'], m['rate']))
    per_tick = base['wall'] / base['ticks']
    rows = []
    for m in measured:
        note = (f'{m["ticks"]} ticks, {m["wall"] / m["ticks"] * 1e3:.3f} ms per tick, '
                f'{m["duration"] / m["wall"]:.1f}x real time'
                + ('; FELL' if m['fallen'] else ''))
        rows.append(row('7', f'growth: {m["rate"]:g} Hz, {m["duration"]:g} s simulated',
                        m['wall'], 's', f'{base["rate"]:g} Hz, {base["duration"]:g} s run '
                        'scaled by ticks', per_tick * m['ticks'], note=note))
    grid_note = (f'grid: every rate of {", ".join(f"{r:g}" for r in grid["rates"])} Hz '
                 f'at every duration of {", ".join(f"{d:g}" for d in grid["durations"])} s '
                 f'({sum(m["ticks"] for m in measured)} ticks in all)')
    return rows, measured, grid_note


def _plain(value, _=None):
    return f'{value:g}'


def _plain_minor(value, _=None):
    # Label the 2 and 5 of each decade only, so that labels never crowd.
    leading = round(value / 10 ** math.floor(math.log10(value))) if value > 0 else 0
    return f'{value:g}' if leading in (2, 5) else ''


def plot_growth(measured, path, title=''):
    """Write the log-log PNG of wall time against simulated ticks."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib import ticker

    fig, ax = plt.subplots(figsize=(7.5, 5.2), dpi=120)
    base = min(measured, key=lambda m: (m['ticks'], m['rate']))
    ticks = np.array([m['ticks'] for m in measured], dtype=float)
    span = np.array([ticks.min() / 1.5, ticks.max() * 1.5])
    ax.plot(span, span * base['wall'] / base['ticks'], color='0.6', linestyle='--',
            label=f'proportional to ticks (through {base["rate"]:g} Hz, '
            f'{base["duration"]:g} s)')
    for index, rate in enumerate(sorted({m['rate'] for m in measured})):
        chosen = sorted((m for m in measured if m['rate'] == rate), key=lambda m: m['ticks'])
        ax.plot([m['ticks'] for m in chosen], [m['wall'] for m in chosen], marker='os^D'[
            index % 4], color=f'C{index}', label=f'{rate:g} Hz control rate', markersize=7)
        # Equal tick counts meet (100 Hz x 80 s = 1000 Hz x 8 s): label the odd series
        # below right, the even ones above left.
        below = index % 2 == 0
        for m in chosen:
            ax.annotate(f'{m["duration"]:g} s', (m['ticks'], m['wall']),
                        textcoords='offset points', xytext=(6, -12) if below else (-6, 6),
                        ha='left' if below else 'right', fontsize=8, color=f'C{index}')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f'{v:,.0f}'))
    ax.xaxis.set_minor_formatter(ticker.NullFormatter())
    ax.yaxis.set_major_formatter(ticker.FuncFormatter(_plain))
    ax.yaxis.set_minor_formatter(ticker.FuncFormatter(_plain_minor))
    ax.set_xlabel('simulated control ticks (rate [Hz] x duration [s]; labels: duration)')
    ax.set_ylabel('wall time [s]')
    ax.set_title('ROS-free paper scenario (lqr): cost against simulated ticks'
                 + (f'\n{title}' if title else ''), fontsize=10)
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=8, loc='upper left')
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# -- processes -----------------------------------------------------------------------------
def ros_env():
    """Return the environment of every ROS process of the benchmark (and set ours)."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', '0')
    return dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_LOGGING_BUFFERED_STREAM='0')


def start(command, log_path):
    """Start a process in its own session, output to a log file."""
    with open(log_path, 'ab') as out:
        return subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, env=ros_env(),
                                start_new_session=True)


def stop(process, pids=(), timeout=20.0):
    """Stop a process by its id (SIGINT, then SIGTERM, SIGKILL), then any `pids` left."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        if process.poll() is not None:
            break
        with contextlib.suppress(ProcessLookupError):
            process.send_signal(sig)
        with contextlib.suppress(subprocess.TimeoutExpired):
            process.wait(wait)
    for pid in pids:
        for sig in (signal.SIGINT, signal.SIGKILL):
            if not alive(pid):
                break
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, sig)
            deadline = time.monotonic() + 5.0
            while alive(pid) and time.monotonic() < deadline:
                time.sleep(0.05)


def alive(pid):
    """Whether a process exists and is not a zombie."""
    try:
        fields = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return False
    return fields[0] != 'Z'


def cpu_seconds(pid):
    """User + system CPU time [s] of a process from /proc/<pid>/stat (nan once gone)."""
    try:
        fields = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return math.nan
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def rss_mb(pid):
    """Resident memory [MB] of a process from /proc/<pid>/status (VmRSS; nan once gone)."""
    try:
        text = pathlib.Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return math.nan
    for line in text.splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024.0
    return math.nan


def node_pids(bringup, names=GRAPH_NODES, timeout=60.0):
    """Node name -> pid of the node processes that bringup started (its children)."""
    deadline = time.monotonic() + timeout
    found = {}
    while time.monotonic() < deadline and bringup.poll() is None:
        out = subprocess.run(['ps', '-o', 'pid=,args=', '--ppid', str(bringup.pid)],
                             capture_output=True, text=True).stdout
        for line in out.splitlines():
            pid, _, args = line.strip().partition(' ')
            for name in names:
                if f'bike_lean_ros.nodes.{name} ' in args + ' ':
                    found[name] = int(pid)
        if all(n in found for n in names):
            return found
        time.sleep(0.1)
    raise BenchError(f'bringup did not start its node processes (found {sorted(found)} of '
                     f'{list(names)})')


def tail(path, lines=15):
    """Return the last lines of a log file."""
    try:
        return '\n'.join(pathlib.Path(path).read_text(errors='replace').splitlines()[-lines:])
    except OSError:
        return ''


@contextlib.contextmanager
def busy_processes(count):
    """Run `count` CPU-bound processes (`while True: pass`) for the duration; kill by pid."""
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass'],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True) for _ in range(count)]
    try:
        yield busy
    finally:
        for process in busy:
            with contextlib.suppress(ProcessLookupError):
                process.kill()
            process.wait(10)


class Probe:
    """A node in this process, in the benchmark's domain, that records what arrives."""

    def __init__(self, name='bench_probe'):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        ros_env()
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(args=['bench'], context=self.context,
                   domain_id=int(os.environ['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        # (arrival perf_counter [s], stamp [ns], source timestamp [ns, the publisher's
        # system clock]) of each new stamp
        self.arrivals = []
        self.plant = []        # (arrival perf_counter [s], values) of the plant's statuses
        self.controller = []   # the same of the controller's
        self.on_plant = None   # called with (arrival, values) of each plant status

    def follow_clock(self, topic='clock'):
        """Record the arrival (and source time) of every /clock message with a new stamp."""
        from rosgraph_msgs.msg import Clock

        def on_clock(msg, info):
            now = time.perf_counter()
            stamp = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
            if not self.arrivals or stamp > self.arrivals[-1][1]:
                self.arrivals.append((now, stamp, int(info['source_timestamp'])))
        self.node.create_subscription(Clock, topic, on_clock, 1000)

    def follow_diagnostics(self):
        """Record the plant's and the controller's diagnostics (1 Hz and on change)."""
        from diagnostic_msgs.msg import DiagnosticArray

        def on_diagnostics(msg):
            now = time.perf_counter()
            for status in msg.status:
                values = dict({v.key: v.value for v in status.values}, message=status.message)
                if status.name.endswith(': bicycle'):
                    self.plant.append((now, values))
                    if self.on_plant is not None:
                        self.on_plant(now, values)
                elif status.name.endswith(': tracking'):
                    self.controller.append((now, values))
        self.node.create_subscription(DiagnosticArray, 'diagnostics', on_diagnostics, 100)

    def spin(self, timeout):
        """Handle what arrived, waiting up to `timeout` [s]."""
        self.executor.spin_once(timeout_sec=timeout)

    def close(self):
        """Destroy the node and shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


# The bare rclpy processes of the references (rclpy and message packages only), each on the
# executor named: `echo` sends every JointState of `ping` back on `pong`; `ping COUNT` sends
# a JointState on `ping` and the next as soon as it is back on `pong`, COUNT times after 50
# warm-up trips, then prints the round trips [s] as JSON; `ticker` publishes a Clock on
# `tick` from a wall timer at RATE [Hz].
HELPER = """
import json
import sys
import time
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

kind, rate, executor_kind, count = sys.argv[1], float(sys.argv[2]), sys.argv[3], int(sys.argv[4])
WARM = 50
rclpy.init()
node = rclpy.create_node('bench_' + kind)
if executor_kind == 'events':
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor()
else:
    executor = SingleThreadedExecutor()
executor.add_node(node)
done = [False]
if kind == 'echo':
    pub = node.create_publisher(JointState, 'pong', 10)
    node.create_subscription(JointState, 'ping', pub.publish, 10)
elif kind == 'ping':
    pub = node.create_publisher(JointState, 'ping', 10)
    trips, state = [], {'index': -WARM, 'sent': 0.0}

    def send():
        msg = JointState(name=['steer', 'rider_lean', 'rear_wheel', 'front_wheel'],
                         position=[float(state['index']), 0.1, 0.1, 0.1],
                         velocity=[0.2] * 4, effort=[0.3] * 4)
        state['sent'] = time.perf_counter()
        pub.publish(msg)

    def on_pong(msg):
        now = time.perf_counter()
        if msg.position[0] != state['index']:
            return
        if state['index'] >= 0:
            trips.append(now - state['sent'])
        state['index'] += 1
        if len(trips) >= count:
            done[0] = True
        else:
            send()
    node.create_subscription(JointState, 'pong', on_pong, 10)

    def retry():    # until the echo is matched (and for a lost message)
        if not done[0] and time.perf_counter() - state['sent'] > 0.5:
            send()
    node.create_timer(0.1, retry)
else:
    pub = node.create_publisher(Clock, 'tick', 10)
    period_ns = round(1e9 / rate)
    ticks = [0]

    def tick():
        ticks[0] += 1
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(ticks[0] * period_ns, 1000000000)
        pub.publish(msg)
    node.create_timer(1.0 / rate, tick)
try:
    while not done[0] and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
if kind == 'ping':
    print(json.dumps(trips))
"""


def helper_command(kind, rate=200.0, executor='events', count=0):
    """Command line of a bare rclpy helper process (`echo`, `ping` or `ticker`)."""
    return [sys.executable, '-c', HELPER, kind, f'{rate:g}', executor, str(count)]


def bringup_command(mode, duration, extra=()):
    """Command line of bringup."""
    return [sys.executable, '-m', 'bike_lean_ros.bringup', '--mode', mode, '--duration',
            f'{duration:g}', '--quiet', *extra]


# -- 4. lockstep and start-up --------------------------------------------------------------
def bench_round_trip(tmp, count=PING_COUNT, executor='events'):
    """Median [s] of `count` JointState round trips between two bare rclpy processes."""
    log(f'4. reference: {count} JointState round trips between two bare rclpy processes '
        f'({EXECUTOR_NAMES[executor]})')
    echo = start(helper_command('echo', executor=executor), tmp / f'echo_{executor}.log')
    out_path = tmp / f'ping_{executor}.json'
    try:
        with open(out_path, 'wb') as out, open(tmp / f'ping_{executor}.log', 'ab') as err:
            ping = subprocess.Popen(helper_command('ping', executor=executor, count=count),
                                    stdout=out, stderr=err, env=ros_env(),
                                    start_new_session=True)
        try:
            ping.wait(120.0 + count * 0.05)
        except subprocess.TimeoutExpired:
            raise BenchError(f'the ping process did not finish {count} round trips:\n'
                             f'{tail(tmp / f"ping_{executor}.log")}') from None
        finally:
            stop(ping)
    finally:
        stop(echo)
    try:
        trips = json.loads(out_path.read_text())
    except ValueError:
        trips = []
    if len(trips) != count:
        raise BenchError(f'the ping process exited {ping.returncode} after {len(trips)} '
                         f'round trips:\n{tail(tmp / f"ping_{executor}.log")}')
    return float(np.median(trips)), trips


STARTED = re.compile(r'\[(\d+\.\d+)\] \[[^\]]*plant\]: started: publishing tick 0')


def started_at(log_path):
    """Return the wall time (time.time) of the plant's 'started: publishing tick 0', or None."""
    try:
        match = STARTED.search(pathlib.Path(log_path).read_text(errors='replace'))
    except OSError:
        return None
    return float(match.group(1)) if match else None


def _number(values, key, default=math.nan):
    try:
        return float(values.get(key, default))
    except (TypeError, ValueError):
        return default


def run_graph(tmp, name, mode, duration, extra=(), busy=0, clock=False, per_node=False,
              rate=200.0, sample=0.5):
    """
    Run one bringup to its end with a probe on its diagnostics (and /clock); return figures.

    The window of the per-tick and CPU figures runs from the plant's first status after its
    start (tick 0, sent at once on the change from waiting) to its 'finished' status (the
    last tick answered), both seen at the probe; RSS is sampled every `sample` s wall.
    """
    probe = Probe(f'bench_{name}')
    probe.follow_diagnostics()
    if clock:
        probe.follow_clock()
    command = bringup_command(mode, duration, list(extra) + (
        ['--processes', 'per-node'] if per_node else []))
    log_path = tmp / f'{name}.log'
    window = {}

    def cpu_now():
        return {n: cpu_seconds(p) for n, p in pids.items()}

    def on_plant(now, values):
        if values['message'].startswith('waiting') or 'end' in window:
            return
        seen = (now, _number(values, 'time [s]'), cpu_now())
        window.setdefault('start', seen)
        window['last'] = seen
        if values.get('finished') == 'true':
            window['end'] = seen
    probe.on_plant = on_plant
    pids = {}
    rss = {}
    with busy_processes(busy):
        wall_start, perf_start = time.time(), time.perf_counter()
        process = start(command, log_path)
        pids['bringup'] = process.pid
        try:
            if per_node:
                pids.update(node_pids(process))
            deadline = time.monotonic() + 120.0 + 20.0 * duration
            next_sample = 0.0
            while process.poll() is None:
                if time.monotonic() > deadline:
                    raise BenchError(f'{name}: bringup did not finish:\n{tail(log_path)}')
                probe.spin(0.02)
                now = time.monotonic()
                if now >= next_sample:
                    for n, p in pids.items():
                        value = rss_mb(p)
                        if math.isfinite(value):
                            rss[n] = max(rss.get(n, 0.0), value)
                    next_sample = now + sample
            wall = time.perf_counter() - perf_start
            exited = time.perf_counter()
            for _ in range(10):      # what is still on its way to the probe
                probe.spin(0.02)
        finally:
            stop(process, [p for n, p in pids.items() if n != 'bringup'])
            probe.close()
    if process.returncode != 0:
        raise BenchError(f'{name}: bringup exited {process.returncode}:\n{tail(log_path)}')
    if 'start' not in window or window['last'] is window['start']:
        raise BenchError(f'{name}: the probe saw no plant status after the start '
                         f'({len(probe.plant)} plant statuses)')
    # The finished status can be lost with the graph that stops at once when it sees it:
    # then the window ends at the last status seen (at most diagnostics_period before).
    end_seen = 'end' in window
    window.setdefault('end', window['last'])
    started = started_at(log_path)
    (t0, s0, cpu0), (t1, s1, cpu1) = window['start'], window['end']
    last = probe.plant[-1][1]
    factors = [_number(v, 'achieved real time factor') for t, v in probe.plant
               if t0 < t <= t1]
    ticks = round((s1 - s0) * 1e9 / round(1e9 / rate))
    figures = {
        'wall_total_s': wall, 'startup_s': (started - wall_start) if started else math.nan,
        'shutdown_s': exited - t1,
        'window_s': t1 - t0, 'simulated_s': s1 - s0, 'ticks': ticks,
        'per_tick_s': (t1 - t0) / ticks if ticks else math.nan,
        'factor': (s1 - s0) / (t1 - t0) if t1 > t0 else math.nan,
        'reported_factors': factors,
        'late_ticks': int(_number(last, 'late ticks', 0)),
        'zero_torque_ticks': int(_number(last, 'zero-torque ticks', 0)),
        'resent_states': int(_number(last, 're-sent states', 0)),
        'fell': bool(last.get('fall_time [s]')), 'final_ticks': int(_number(last, 'ticks', 0)),
        'cpu_s': {n: cpu1[n] - cpu0[n] for n in pids},
        'cpu_per_simulated_s': {n: (cpu1[n] - cpu0[n]) / (s1 - s0) if s1 > s0 else math.nan
                                for n in pids},
        'rss_mb': rss, 'processes': sorted(pids), 'busy': busy, 'mode': mode,
        'duration': duration, 'finished_seen': end_seen,
    }
    if clock:
        figures['arrivals'] = [a for a in probe.arrivals if a[1] > 0]
    return figures


def bench_lockstep(tmp, sizes, rate):
    """Item 4: lockstep runs (one process on each executor, per-node) and the references."""
    rows = []
    floors = {kind: bench_round_trip(tmp, sizes['pings'], kind) for kind in ('events', 'single')}
    floor = floors['events'][0]
    short, long_ = sizes['lockstep'], sizes['lockstep_long']
    runs = {}
    for name, duration, extra, per_node in (
            ('lockstep_events_one', short, (), False),
            ('lockstep_events_one_long', long_, (), False),
            ('lockstep_single_one', short, ('--executor', 'single'), False),
            ('lockstep_events_per_node', short, (), True)):
        log(f'4. {name}: bringup --mode lockstep --duration {duration:g} '
            f'{" ".join(extra)}{" --processes per-node" if per_node else ""}')
        runs[name] = run_graph(tmp, name, 'lockstep', duration, extra, per_node=per_node,
                               rate=rate)
    for kind, (median, trips) in floors.items():
        rows.append(row('4', f'reference: bare rclpy JointState round trip between two '
                        f'processes, {EXECUTOR_NAMES[kind]}', median * 1e3, 'ms',
                        '(the reference of the lockstep tick)' if kind == 'events' else
                        'the same on EventsExecutor', floor * 1e3 if kind != 'events'
                        else math.nan,
                        note=f'median of {len(trips)}; p10 {np.percentile(trips, 10) * 1e3:.3f}'
                        f' ms, p90 {np.percentile(trips, 90) * 1e3:.3f} ms'))
    long_run = runs['lockstep_events_one_long']
    for name, label in (('lockstep_events_one_long', 'one process, EventsExecutor'),
                        ('lockstep_events_one', 'one process, EventsExecutor'),
                        ('lockstep_single_one', 'one process, SingleThreadedExecutor'),
                        ('lockstep_events_per_node', 'a process per node, EventsExecutor')):
        run = runs[name]
        target = '; target <= 2x the EventsExecutor round trip' \
            if name == 'lockstep_events_one_long' else ''
        rows.append(row('4', f'lockstep tick: wall time per control tick ({run["duration"]:g} s'
                        f' at {rate:g} Hz, {label})', run['per_tick_s'] * 1e3, 'ms',
                        'bare EventsExecutor JointState round trip (above)', floor * 1e3,
                        note=f'{run["ticks"]} ticks between the first plant status after the '
                        f'start and the finished one, at a probe; {run["resent_states"]} '
                        f're-sent states{target}'))
    for name, limit in (('lockstep_events_one', 3.0), ('lockstep_events_one_long', 8.0)):
        run = runs[name]
        rows.append(row('4', f'`bringup --mode lockstep --duration {run["duration"]:g}`, wall '
                        'time from start to exit', run['wall_total_s'], 's',
                        'real time (simulated time)', run['duration'],
                        note=f'{run["duration"] / run["wall_total_s"]:.2f}x real time, start-up'
                        f' ({run["startup_s"]:.2f} s to the first tick) and shut-down '
                        f'({run["shutdown_s"]:.2f} s from the finished status to the exit) '
                        f'included; target >= {limit:g}x real time'))
    run = runs['lockstep_events_one']
    rows.append(row('4', "start-up: bringup start to the plant's first tick (one process)",
                    run['startup_s'], 's', 'the same with a process per node',
                    runs['lockstep_events_per_node']['startup_s'],
                    note="from the plant's log line 'started: publishing tick 0'; "
                    'target <= 1.5 s'))
    raw = {'round_trips_s': {k: v[1] for k, v in floors.items()},
           'runs': {n: _strip(r) for n, r in runs.items()}}
    return rows, raw, long_run


def _strip(run):
    """Return a run's figures without the per-tick arrivals (too long for the JSON)."""
    return {k: v for k, v in run.items() if k != 'arrivals'}


# -- 5. paced and realtime -------------------------------------------------------------------
def arrival_statistics(arrivals, period):
    """Late share [%], jitter p50 and p99 [s] of arrivals (perf_counter, stamp ns, ...)."""
    times = np.array([a[0] for a in arrivals])
    stamps = np.array([a[1] for a in arrivals], dtype=np.int64)
    gaps = np.diff(times)
    jitter = np.abs(gaps - period)
    lost = int(np.sum(np.diff(stamps) > round(period * 1.5e9)))
    return {'late_percent': float(100.0 * np.mean(gaps > LATE * period)),
            'jitter_p50': float(np.percentile(jitter, 50)),
            'jitter_p99': float(np.percentile(jitter, 99)),
            'intervals': int(gaps.size), 'stamp_gaps': lost,
            'max_gap': float(gaps.max())}


def tick_statistics(arrivals, period):
    """Arrival statistics at the probe, and of the publisher's own send times (source)."""
    at_probe = arrival_statistics(arrivals, period)
    sent = arrival_statistics([(a[2] * 1e-9, a[1]) for a in arrivals], period)
    keys = ('late_percent', 'jitter_p50', 'jitter_p99', 'max_gap')
    return dict(at_probe, source={k: sent[k] for k in keys})


def bench_ticker(tmp, duration, rate):
    """Measure the realtime rows' reference: a bare rclpy wall timer at `rate`, own process."""
    log(f'5. reference: bare rclpy {rate:g} Hz timer process (EventsExecutor) for '
        f'{duration:g} s')
    probe = Probe('bench_ticker_probe')
    probe.follow_clock('tick')
    process = start(helper_command('ticker', rate), tmp / 'ticker.log')
    try:
        deadline = time.monotonic() + 60.0 + 3.0 * duration
        while not probe.arrivals:
            if process.poll() is not None or time.monotonic() > deadline:
                raise BenchError(f'no tick from the timer process:\n{tail(tmp / "ticker.log")}')
            probe.spin(0.05)
        end = probe.arrivals[0][1] + round(duration * 1e9)
        cpu0, wall0 = cpu_seconds(process.pid), time.perf_counter()
        while probe.arrivals[-1][1] < end:
            if process.poll() is not None or time.monotonic() > deadline:
                raise BenchError('the timer process stopped')
            probe.spin(0.05)
        cpu = 100.0 * (cpu_seconds(process.pid) - cpu0) / (time.perf_counter() - wall0)
        rss = rss_mb(process.pid)
    finally:
        probe.close()
        stop(process)
    return dict(tick_statistics(probe.arrivals, 1.0 / rate), cpu=cpu, rss=rss)


def bench_timing(tmp, sizes, rate):
    """Item 5: paced quiet and beside busy processes, realtime quiet, the timer reference."""
    runs = {}
    for name, mode, duration, busy, clock in (
            ('paced', 'paced', sizes['paced'], 0, False),
            ('paced_busy', 'paced', sizes['paced'], BUSY, False),
            ('realtime', 'realtime', sizes['realtime'], 0, True)):
        log(f'5. {name}: bringup --mode {mode} --duration {duration:g}'
            + (f' beside {busy} CPU-bound processes' if busy else ''))
        runs[name] = run_graph(tmp, name, mode, duration, busy=busy, clock=clock,
                               rate=rate)
    ticker = bench_ticker(tmp, sizes['ticker'], rate)
    rows = []
    for name in ('paced', 'paced_busy'):
        run = runs[name]
        beside = f'beside {run["busy"]} CPU-bound processes' if run['busy'] else 'quiet'
        reported = [f for f in run['reported_factors'] if math.isfinite(f)]
        rows.append(row('5', f'paced {rate:g} Hz, {run["duration"]:g} s ({beside}): achieved '
                        'real time factor', run['factor'], 'x real time',
                        'real_time_factor asked for', 1.0,
                        note=f"simulated / wall time between the plant's first status after the "
                        f'start and its finished one; the plant reported '
                        f'{min(reported, default=math.nan):.3f}..'
                        f'{max(reported, default=math.nan):.3f} per second; falls '
                        f'{int(run["fell"])}, zero-torque ticks {run["zero_torque_ticks"]}, '
                        f'late ticks {run["late_ticks"]} of {run["final_ticks"]}'))
    run = runs['realtime']
    stats = tick_statistics(run['arrivals'], 1.0 / rate)
    run['ticks_at_probe'] = stats
    ref = f'bare rclpy {rate:g} Hz timer process, EventsExecutor ({sizes["ticker"]:g} s)'
    source = stats['source']
    rows += [
        row('5', f'realtime {rate:g} Hz, {run["duration"]:g} s (quiet): late ticks (/clock '
            f'inter-arrival at a probe > {LATE:g} periods)', stats['late_percent'], '%', ref,
            ticker['late_percent'], note=f'{stats["intervals"]} intervals, longest '
            f'{stats["max_gap"] * 1e3:.1f} ms, {stats["stamp_gaps"]} stamps missed at the '
            f'probe; zero-torque ticks {run["zero_torque_ticks"]}, falls {int(run["fell"])}; '
            'target < 0.5 %'),
        row('5', 'realtime: /clock jitter p50 (|inter-arrival - 5 ms| at the probe)',
            stats['jitter_p50'] * 1e3, 'ms', ref, ticker['jitter_p50'] * 1e3),
        row('5', 'realtime: /clock jitter p99 (at the probe)', stats['jitter_p99'] * 1e3, 'ms',
            ref, ticker['jitter_p99'] * 1e3, note='target < 1 ms'),
        row('5', "realtime: late ticks by the plant's own send times (source timestamps)",
            source['late_percent'], '%', ref + ', the same', ticker['source']['late_percent'],
            note=f'longest {source["max_gap"] * 1e3:.1f} ms'),
        row('5', 'realtime: jitter p50 of the send times', source['jitter_p50'] * 1e3, 'ms',
            ref + ', the same', ticker['source']['jitter_p50'] * 1e3),
        row('5', 'realtime: jitter p99 of the send times', source['jitter_p99'] * 1e3, 'ms',
            ref + ', the same', ticker['source']['jitter_p99'] * 1e3),
    ]
    return rows, {'runs': {n: _strip(r) for n, r in runs.items()}, 'ticker': ticker}, runs


# -- 6. memory and CPU -----------------------------------------------------------------------
def bench_resources(tmp, sizes, rate, one, ticker_rss):
    """Item 6: RSS of the graph, CPU per simulated second (one process, a process per node)."""
    duration = sizes['per_node']
    log(f'6. paced --processes per-node --duration {duration:g}: RSS and CPU per process')
    per_node = run_graph(tmp, 'paced_per_node', 'paced', duration, per_node=True,
                         rate=rate)
    rows = [row('6', "resident memory of the whole graph, one process (bringup's peak VmRSS "
                f'in the paced {one["duration"]:g} s run)', one['rss_mb']['bringup'], 'MB',
                'bare rclpy timer process', ticker_rss, note='target <= 300 MB')]
    total = sum(per_node['rss_mb'].values())
    rows.append(row('6', 'resident memory of the whole graph, a process per node (sum of peaks)',
                    total, 'MB', 'one process (above)', one['rss_mb']['bringup'],
                    note=', '.join(f'{n} {v:.0f} MB' for n, v in sorted(
                        per_node['rss_mb'].items()))))
    rows.append(row('6', 'CPU per simulated second, one process (bringup: all three nodes and '
                    'the monitor; paced)', one['cpu_per_simulated_s']['bringup'], 's/s',
                    'real time (1 s of CPU per simulated second: one core)', 1.0,
                    note=f'over {one["simulated_s"]:.1f} simulated s'))
    for name in ('plant', 'controller', 'reference', 'bringup'):
        label = 'bringup (its monitor node)' if name == 'bringup' else f'{name} node'
        rows.append(row('6', f'CPU per simulated second, a process per node: {label} (paced)',
                        per_node['cpu_per_simulated_s'][name], 's/s',
                        'one process, all nodes (above)', one['cpu_per_simulated_s']['bringup'],
                        note=f'over {per_node["simulated_s"]:.1f} simulated s; peak VmRSS '
                        f'{per_node["rss_mb"][name]:.0f} MB'))
    return rows, {'per_node': per_node}


def ros_rows(tmp, sizes, model, settings, parameters):
    """Items 4-6: rows of the graph and their references."""
    ros_env()     # our own probes too: discovery on this machine, in the bench's domain
    rate = settings['rate']
    rows, lockstep, _ = bench_lockstep(tmp, sizes, rate)
    timing_rows, timing, runs = bench_timing(tmp, sizes, rate)
    rows += timing_rows
    resource_rows, resources = bench_resources(tmp, sizes, rate, runs['paced'],
                                               timing['ticker']['rss'])
    rows += resource_rows
    return rows, {'lockstep': lockstep, 'timing': timing, 'resources': resources}


# -- soak ------------------------------------------------------------------------------------
def soak(tmp, duration=SOAK_DURATION, sample=SOAK_SAMPLE, seed=SOAK_SEED):
    """Run the realtime soak: random seeded cmd_vel changes, RSS sampled, deaths counted."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    log(f'soak: realtime graph for {duration:g} s, cmd_vel changed every '
        f'{SOAK_INTERVAL[0]:g}-{SOAK_INTERVAL[1]:g} s (seed {seed})')
    generator = random.Random(seed)
    probe = Probe('bench_soak')
    probe.follow_clock()
    pub = probe.node.create_publisher(Twist, 'cmd_vel', 10)
    fallen = []

    def on_diagnostics(msg):
        if any(status.message == 'fallen' for status in msg.status) and not fallen:
            fallen.append(probe.arrivals[-1][1] * 1e-9 if probe.arrivals else 0.0)
    probe.node.create_subscription(DiagnosticArray, 'diagnostics', on_diagnostics, 10)
    # No reference node: its once-a-second heartbeat would override cmd_vel.
    bag_path = tmp / 'soak_bag'
    process = start(bringup_command('realtime', duration, ['--no-reference', '--record',
                                                           str(bag_path)]),
                    tmp / 'soak.log')
    pids, samples, died, commands = {}, [], set(), 0
    try:
        # One process for the graph (bringup's default) and the recorder's own.
        pids = dict(node_pids(process, ('recorder',)), bringup=process.pid)
        while not probe.arrivals:
            if process.poll() is not None:
                raise BenchError(f'soak bringup exited:\n{tail(tmp / "soak.log")}')
            probe.spin(0.05)
        start_time = time.monotonic()
        next_sample, next_command = start_time + sample, start_time
        while process.poll() is None:
            probe.spin(0.05)
            now = time.monotonic()
            sim_time = probe.arrivals[-1][1] * 1e-9
            ending = sim_time >= duration - 1.0
            if now >= next_command and not ending:
                msg = Twist()
                msg.linear.x = generator.uniform(*SOAK_SPEEDS)
                msg.angular.z = generator.uniform(*SOAK_YAW_RATES)
                pub.publish(msg)
                commands += 1
                next_command = now + generator.uniform(*SOAK_INTERVAL)
            if now >= next_sample and not ending:
                samples.append({n: (rss_mb(p) if alive(p) else math.nan)
                                for n, p in pids.items()})
                died |= {n for n, p in pids.items() if not alive(p)}
                next_sample += sample
    finally:
        stop(process, [p for n, p in pids.items() if n != 'bringup'])
        probe.close()
    text = pathlib.Path(tmp / 'soak.log').read_text(errors='replace')
    errors = sum(1 for line in text.splitlines() if any(
        mark in line for mark in ('Traceback', '[ERROR]', 'error:')))
    growth = {}
    if len(samples) >= 2:
        for name in pids:
            first, last = samples[0][name], samples[-1][name]
            growth[name] = 100.0 * (last - first) / first
    try:
        recording = bags.read(bag_path)
        rate = config.load(paths.config_file('controller.yaml'))['rate']
        missing = bags.gaps(recording, round(1e9 / rate))
        bag = {'messages': sum(recording.count(t) for t in recording.messages),
               'ticks': recording.count('joint_states'),
               'missing': sum(len(m) for m in missing.values()),
               'cmd_vel': recording.count('cmd_vel')}
    except bags.BagError as error:
        bag = {'error': str(error)}
    return {'died': sorted(died), 'status': process.returncode, 'commands': commands,
            'nodes': sorted(pids), 'bag': bag,
            'samples': samples, 'growth_percent': growth, 'error_lines': errors,
            'fell_at': fallen[0] if fallen else None,
            'simulated': probe.arrivals[-1][1] * 1e-9 if probe.arrivals else 0.0}


def soak_rows(result, duration):
    """Rows of the soak."""
    growth = result['growth_percent']
    worst = max(growth.values()) if growth else math.nan
    per_node = ', '.join(f'{n} {g:+.1f} %' for n, g in growth.items())
    return [
        row('soak', f'soak ({duration:g} s realtime, {result["commands"]} random cmd_vel): '
            'nodes that died', len(result['died']), 'nodes', 'nodes started',
            len(result['nodes']), note=f'{", ".join(result["died"]) or "none"}; bringup exit '
            f'{result["status"]}; {result["error_lines"]} error lines in the log; '
            f'{result["simulated"]:.1f} s simulated; '
            + ('upright throughout' if result['fell_at'] is None else
               f'FELL at {result["fell_at"]:.1f} s')),
        row('soak', 'soak: memory growth (worst node, first to last sample)', worst, '%',
            'limit of issue 6', 10.0, note=per_node),
        bag_row(result['bag'], result['commands']),
    ]


def bag_row(bag, commands):
    """Return the soak's row of its bag: ticks missing in the plant's topics, cmd_vel."""
    if 'error' in bag:
        return row('soak', 'soak: the bag of the run', math.nan, 'missing ticks',
                   'ticks recorded', math.nan, note=bag['error'])
    return row('soak', 'soak: the bag of the run, ticks missing in clock, joint_states, odom',
               bag['missing'], 'ticks', 'ticks recorded', bag['ticks'],
               note=f'{bag["messages"]} messages; cmd_vel recorded {bag["cmd_vel"]} of '
               f'{commands} published')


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


def bike_lean_command():
    """Return the bike-lean command of this Python: its console script, else -m."""
    script = pathlib.Path(sys.executable).parent / 'bike-lean'
    return [str(script)] if script.is_file() else [sys.executable, '-m', 'bike_lean_ros']


def _wall(command, repeats):
    """Best wall time [s] of running `command` to its end `repeats` times."""
    best = math.inf
    for _ in range(repeats):
        started = time.perf_counter()
        subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       check=True)
        best = min(best, time.perf_counter() - started)
    return best


def bench_cli_startup(repeats=3):
    """Item 8: `bike-lean --help` against `python -c 'import rclpy'`, best of `repeats`."""
    command = bike_lean_command()
    reference = _wall([sys.executable, '-c', 'import rclpy'], repeats)
    value = _wall(command + ['--help'], repeats)
    return [row('8', '`bike-lean --help`, wall time (best of '
                f'{repeats})', value, 's', "`python -c 'import rclpy'`", reference,
                note='target of issue 10: at most 2x the reference; '
                + ' '.join(pathlib.Path(c).name for c in command[:1]))]


def ros_free_rows(model, settings, parameters, sizes, grid):
    """Items 1, 2, 3 and 7 (no ROS): rows and raw data."""
    rows = bench_state_derivative(model, sizes['calls'], sizes['repeats'])
    paper_rows, ros_free = bench_paper_scenario(
        model, settings, parameters, sizes.get('paper_duration', PAPER_DURATION),
        sizes['schedule'])
    rows += paper_rows
    rows += bench_torque_free(parameters, sizes.get('free_duration', FREE_DURATION))
    growth, measured, grid_note = bench_growth(model, settings, parameters, grid)
    rows += growth
    return rows, dict(ros_free, growth=measured, grid_note=grid_note)


def target_lines(ros):
    """Return one line per target of the graph rows: the figure, the limit, met or not."""
    lockstep = ros['lockstep']['runs']
    floor = float(np.median(ros['lockstep']['round_trips_s']['events']))
    timing = ros['timing']['runs']
    realtime = timing['realtime']['ticks_at_probe']
    one = timing['paced']
    checks = [
        ('lockstep tick <= 2x the bare EventsExecutor round trip',
         lockstep['lockstep_events_one_long']['per_tick_s'] / floor, 2.0, 'x', True),
        (f'`bringup --mode lockstep --duration {lockstep["lockstep_events_one"]["duration"]:g}` '
         '>= 3x real time, start-up included',
         lockstep['lockstep_events_one']['duration']
         / lockstep['lockstep_events_one']['wall_total_s'], 3.0, 'x', False),
        (f'{lockstep["lockstep_events_one_long"]["duration"]:g} s lockstep run >= 8x real time',
         lockstep['lockstep_events_one_long']['duration']
         / lockstep['lockstep_events_one_long']['wall_total_s'], 8.0, 'x', False),
        ('start-up to the first tick <= 1.5 s', lockstep['lockstep_events_one']['startup_s'],
         1.5, 's', True),
        ('paced, quiet: falls 0', int(timing['paced']['fell']), 0, '', True),
        ('paced, quiet: zero-torque ticks 0', timing['paced']['zero_torque_ticks'], 0, '', True),
        ('paced, busy: falls 0', int(timing['paced_busy']['fell']), 0, '', True),
        ('paced, busy: zero-torque ticks 0', timing['paced_busy']['zero_torque_ticks'], 0, '',
         True),
        ('realtime late ticks < 0.5 %', realtime['late_percent'], 0.5, '%', True),
        ('realtime jitter p99 < 1 ms', realtime['jitter_p99'] * 1e3, 1.0, 'ms', True),
        ('graph RSS (one process) <= 300 MB', one['rss_mb']['bringup'], 300.0, 'MB', True),
    ]
    lines = []
    for text, value, limit, unit, at_most in checks:
        met = value <= limit if at_most else value >= limit
        lines.append(f'- target {text}: {fmt(value)}{" " + unit if unit else ""} '
                     f'({"met" if met else "NOT met"})')
    return lines


def run_bench(quick=False, out=None, soak_run=False, ros=True, graph_seconds=None):
    """Run the benchmark; return (Markdown text, JSON-ready results)."""
    size = 'quick' if quick else 'full'
    sizes, grid = dict(SIZES[size]), GROWTH_GRID[size]
    if graph_seconds is not None:
        sizes.update(dict.fromkeys(GRAPH_RUNS, float(graph_seconds)))
    info = machine()
    model, settings, parameters = setup()
    started = time.monotonic()
    rows, raw = ros_free_rows(model, settings, parameters, sizes, grid)
    with tempfile.TemporaryDirectory(prefix='bike_bench_') as tmp:
        tmp = pathlib.Path(tmp)
        if ros:
            ros_part, raw['ros'] = ros_rows(tmp, sizes, model, settings, parameters)
            rows = rows[:-len(raw['growth'])] + ros_part + rows[-len(raw['growth']):]
        rows += bench_cli_startup()
        if soak_run:
            raw['soak'] = soak(tmp)
            rows += soak_rows(raw['soak'], SOAK_DURATION)
    info['load_average_end'] = list(os.getloadavg())
    info['bench_wall_s'] = time.monotonic() - started
    heading = ('bike_lean_ros benchmark' + (' (--quick: short versions)' if quick else '')
               + (' with the soak' if soak_run else ''))
    notes = [f'- item 7 {raw["grid_note"]}.',
             '- timings are wall clock (time.perf_counter); ratio = value / reference.']
    load = ', '.join(f'{v:.2f}' for v in info['load_average_end'])
    notes.append(f'- load average at the end {load}.')
    if ros:
        notes.append(f'- ROS: ROS_DOMAIN_ID {os.environ.get("ROS_DOMAIN_ID")}, '
                     f'ROS_AUTOMATIC_DISCOVERY_RANGE '
                     f'{os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")}; a probe node in the '
                     'benchmark process follows the diagnostics of every graph run (lockstep '
                     'and paced windows: from the first plant status it sees after the start '
                     'to the finished one) '
                     'and the realtime /clock (arrival times, and the source timestamps of the '
                     "plant's own sends); CPU and VmRSS from /proc.")
        notes += target_lines(raw['ros'])
    text = '\n'.join([f'## {heading}', ''] + machine_lines(info)
                     + [f'- benchmark wall time {info["bench_wall_s"]:.0f} s', '', table(rows),
                        ''] + notes) + '\n'
    results = {'machine': info, 'quick': quick, 'rows': [r.as_dict() for r in rows],
               'raw': raw}
    if out is not None:
        out = pathlib.Path(out)
        out.mkdir(parents=True, exist_ok=True)
        png = out / 'bench_growth.png'
        plot_growth(raw['growth'], png, title=f'{info["cpu"]}, {info["cores"]} cores')
        (out / 'bench.md').write_text(text + f'\n![cost against simulated ticks]({png.name})\n')
        (out / 'bench.json').write_text(json.dumps(_json_ready(results), indent=1,
                                                   default=float) + '\n')
    return text, results


def _json_ready(value):
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def cmd_bench(args):
    """Run `bike-lean bench`; print the table."""
    try:
        text, _ = run_bench(quick=args.quick, out=args.out, soak_run=args.soak,
                            graph_seconds=args.graph_seconds)
    except BenchError as error:
        print(f'bike-lean: error: bench: {error}', file=sys.stderr)
        return 1
    print(text, end='')
    if args.out:
        log(f'wrote {pathlib.Path(args.out) / "bench.md"}, bench.json, bench_growth.png')
    return 0
