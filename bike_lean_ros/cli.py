"""
`bike-lean`: the ROS-free command line (linearize, simulate, ...).

Bad input (a parameter file, an option) exits with status 2 and one line naming what is
wrong; no traceback. Ctrl-C exits with 130 and one line (simulate keeps the CSV rows made
so far). Signs and units are the benchmark's (x forward, y right, z down).

Fast: building the parser imports only argparse and the light modules `errors`, `limits`
and `paths`; each subcommand imports what it needs (numpy, scipy, control, numba,
matplotlib, rclpy, rosbags) when it runs, so that --help and argument errors cost little
more than starting Python.
"""

import importlib
import os
import signal
import sys

from bike_lean_ros.core import blas, errors, limits, paths
from bike_lean_ros.core.arguments import check_output_dir, CONNECT_TIMEOUT, \
    CONTROLLER_MODES, DEFAULT_CONNECT_TIMEOUT, DESIGN_SPEED, DURATION, FPS, namespace, Parser, \
    RATE, SPEED, STEP, SUBSCRIBERS, WAIT_TIMEOUT, WORKERS
from bike_lean_ros.core.errors import BadInput, EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_FELL, \
    EXIT_INTERRUPTED, Interrupted

blas.single_threaded()     # before a subcommand loads numpy
TRACEBACK_VARIABLE = 'BIKE_LEAN_TRACEBACK'   # set to 1: show a traceback of internal errors


# -- the parser -------------------------------------------------------------------------
def build_parser():
    """Return the argument parser of bike-lean (imports nothing heavy)."""
    parser = Parser(prog='bike-lean', description=__doc__.splitlines()[1])
    command = _Commands(parser.add_subparsers(dest='command', required=True,
                                              metavar='COMMAND'))
    for add in (_add_model_commands, _add_simulate, _add_report_commands, _add_ros_commands,
                _add_bag_commands, _add_scale_commands):
        add(command)
    return parser


class _Commands:
    """Adds subcommands: `command(name, 'module:function', help)`, and common options."""

    def __init__(self, sub):
        self.sub = sub
        self.default_params = str(paths.config_file('bicycle.yaml'))
        self.default_controller = str(paths.config_file('controller.yaml'))

    def __call__(self, name, handler, help_text):
        p = self.sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(handler=handler)
        return p

    def with_params(self, p, what='bicycle parameter file'):
        p.add_argument('--params', default=self.default_params,
                       help=f'{what} (default {self.default_params})')
        return p

    def with_bicycle(self, p, what='bicycle parameter file'):
        """--params, and --bicycle/--rider (model/catalog.py: a name or a file, a rider)."""
        self.with_params(p, what)
        p.add_argument('--bicycle', metavar='NAME|FILE', default=None,
                       help='a bicycle of `bike-lean bicycles` (case-insensitive) or a file: '
                       'the config/bicycle.yaml layout, a <Name>Benchmark.txt or a '
                       'BicycleParameters parameter-set YAML (in place of --params)')
        p.add_argument('--rider', metavar='NAME', default=None,
                       help='a rider of `bike-lean bicycles` on the --bicycle (its upper body '
                       'leans; its legs ride in the rear frame)')
        return p

    def with_controller(self, p):
        p.add_argument('--controller-config', default=self.default_controller,
                       help=f'controller settings (default {self.default_controller})')
        return p


def _add_model_commands(command):
    """Add linearize, design and envelope."""
    with_params, with_controller = command.with_bicycle, command.with_controller
    p = with_params(command('linearize', 'bike_lean_ros.commands.design:cmd_linearize',
                            'linearize about the upright state'))
    p.add_argument('--speed', type=SPEED, required=True,
                   help=f'forward speed, {SPEED.bounds}')
    p.add_argument('--rigid-rider', action='store_true',
                   help='lock the rider lean (the Whipple bicycle); adds M, C1, K0, K2')
    p.add_argument('--steer-torque', action='store_true',
                   help='add the steer torque input: B gets the columns rider_lean_torque, '
                   'rear_wheel_torque, steer_torque')
    p.add_argument('--json', action='store_true', help='print one JSON object')

    p = with_controller(with_params(command('design', 'bike_lean_ros.commands.design:cmd_design',
                                            'design the LQR and print K, N, F')))
    p.add_argument('--speed', type=DESIGN_SPEED, default=None,
                   help=f'linearization speed, {DESIGN_SPEED.bounds} (default: design_speed '
                   'of the settings)')
    p.add_argument('--json', action='store_true', help='print one JSON object')

    p = with_controller(with_params(command(
        'envelope', 'bike_lean_ros.commands.design:cmd_envelope',
        'the speeds at which the closed loop of the controller is stable, and its yaw-rate '
        'limit there')))
    p.add_argument('--controller', choices=CONTROLLER_MODES,
                   help='controller mode (default: mode of the settings)')
    p.add_argument('--rate', type=RATE, default=None,
                   help=f'control rate, {RATE.bounds} (default: rate of the settings)')
    p.add_argument('--json', action='store_true', help='print one JSON object')


def _add_simulate(command):
    """Add simulate."""
    with_params, with_controller = command.with_bicycle, command.with_controller
    p = with_controller(with_params(command(
        'simulate', 'bike_lean_ros.commands.simulate:cmd_simulate',
        'simulate the nonlinear model, free or under a controller')))
    p.add_argument('--duration', type=DURATION, default=None,
                   help=f"simulated time, {DURATION.bounds} (default: the scenario's)")
    p.add_argument('--dt', type=STEP, default=None,
                   help=f'output step without a controller, {STEP.bounds} (default '
                   f'{limits.FREE_RUN_STEP:g}; a controlled run steps at its --rate)')
    p.add_argument('--initial', default='',
                   help='JSON object of initial states by name, REP 103 signs as the '
                   'topics (missing states are zero; "speed" [m/s] sets the rear wheel rate)')
    p.add_argument('--output', help='CSV file to write as the run goes (a header names '
                   'columns and units); an existing file is refused without --force')
    p.add_argument('--force', action='store_true', help='replace an existing --output file')
    p.add_argument('--rigid-rider', action='store_true', help='lock the rider lean')
    p.add_argument('--controller', choices=CONTROLLER_MODES,
                   help='close the loop with this controller mode (lean_steer, steer: with '
                   'the steer torque)')
    p.add_argument('--scenario', help='scenario file of reference steps '
                   '(default with --controller: config/scenarios/paper.yaml)')
    p.add_argument('--path', help='follow this path file (config/paths/*.yaml) in place of '
                   'a scenario; adds the columns cross_track_error [m], heading_error [rad] '
                   'and to the summary RMS and maximum cross-track error and completion time '
                   '(default controller: lean_steer)')
    p.add_argument('--rate', type=RATE, default=None,
                   help=f'control rate, {RATE.bounds} (default: rate of the settings, 200)')
    p.add_argument('--fail-on-fall', action='store_true',
                   help=f'exit {EXIT_FELL} if the bicycle falls')


def _add_report_commands(command):
    """Add bicycles, figures, steer-report and bench."""
    with_params, with_controller = command.with_params, command.with_controller
    p = command('bicycles', 'bike_lean_ros.commands.bicycles:cmd_bicycles',
                'the bicycles and riders known by name, with their sources; --show NAME '
                'prints the values with their uncertainties')
    p.add_argument('--show', metavar='NAME|FILE', default=None,
                   help='print this bicycle (a name or a file) as read and as simulated')
    p.add_argument('--rider', metavar='NAME', default=None, help='with --show: on this rider')
    p.add_argument('--ride', metavar='OUT', default=None,
                   help="ride every bicycle with Jason under the paper's law re-designed for "
                   'it: write OUT/bicycles.md (a table) and OUT/bicycles_eigenvalues.png')
    p = with_controller(command.with_bicycle(command(
        'figures', 'bike_lean_ros.analysis.figures:cmd_figures',
        "write the paper's Figures 3-7, two extra figures and summary.md")))
    p.add_argument('--out', required=True, help='output directory (created if missing)')
    p.add_argument('--rate', type=RATE, default=200.0,
                   help=f'control and sampling rate, {RATE.bounds} (default 200)')

    p = with_controller(with_params(command(
        'steer-report', 'bike_lean_ros.analysis.steer_report:cmd_steer_report',
        'the steer torque: zeros to yaw rate of each input set over speed, and '
        "lqr, lean_steer and steer on the paper's scenario (PNG and Markdown)")))
    p.add_argument('--out', required=True, help='output directory (created if missing)')
    p.add_argument('--paths', action='store_true',
                   help='also follow every path of config/paths under each mode (about a '
                   'minute): the ground tracks and the cross-track table')

    p = command('bench', 'bike_lean_ros.bench.report:cmd_bench',
                'measure speed, timing and memory; print one Markdown table')
    p.add_argument('--quick', action='store_true',
                   help='short versions of every measurement (a smoke test, a few minutes)')
    p.add_argument('--out', metavar='DIR',
                   help='also write DIR/bench.md, bench.json and bench_growth.png')
    p.add_argument('--soak', action='store_true',
                   help='also run the 10-minute realtime soak (random cmd_vel, memory growth, '
                   'nodes that died)')
    p.add_argument('--graph-seconds', type=DURATION, metavar='S', default=None,
                   help='simulated seconds of the long graph runs (lockstep, paced, realtime, '
                   'the timer reference, per-node; default 60, 60, 60, 30, 20; the 8 s '
                   'lockstep run of `bash scripts/main` stays 8 s)')


def _add_ros_commands(command):
    """Add replay (into a live graph)."""
    p = command('replay', 'bike_lean_ros.ros.replay:cmd_replay',
                'publish the reference topics of a bag into a live graph, on /clock')
    p.add_argument('bag', help='rosbag2 bag directory (as bringup --record writes)')
    p.add_argument('--namespace', type=namespace, default='',
                   help='ROS namespace of the graph')
    p.add_argument('--subscribers', type=SUBSCRIBERS, default=1,
                   help='play once every reference topic has this many subscribers '
                   f'(the controller; 2 with a recorder), {SUBSCRIBERS.bounds}')
    p.add_argument('--duration', type=DURATION, default=None, metavar='S',
                   help="replay the bag's first S simulated seconds (default: all of it); "
                   "the run it drives ends there (the plant's end_time, unless it ends "
                   'sooner)')
    p.add_argument('--timeout', type=WAIT_TIMEOUT, default=30.0, metavar='S',
                   help='give up after S wall seconds without the graph (0: wait forever; '
                   'default 30)')


def _add_bag_commands(command):
    """Add plot, compare and view (of bags)."""
    with_params = command.with_params
    bag_params = 'bicycle parameter file, for the rear wheel radius of the speed references'
    p = with_params(command('plot', 'bike_lean_ros.analysis.plots:cmd_plot',
                            "the paper's Figures 3 and 4 and the ground path from a bag "
                            '(PNG)'), bag_params)
    p.add_argument('bag', help='rosbag2 bag directory (as bringup --record writes)')
    p.add_argument('--out', required=True, help='output directory (created if missing); '
                   'figures of an earlier plot in it are refused without --force')
    p.add_argument('--force', action='store_true', help='replace the figures in --out')
    p = with_params(command('compare', 'bike_lean_ros.analysis.plots:cmd_compare',
                            'one Markdown table of tracking, torque, energy and falls per '
                            'bag'), bag_params)
    p.add_argument('bags', nargs='+', help='rosbag2 bag directories')
    p.add_argument('--out', default='', help='also write overlay PNGs into this directory '
                   '(overlays of an earlier compare in it are refused without --force)')
    p.add_argument('--force', action='store_true', help='replace the overlays in --out')
    p = with_params(command('view', 'bike_lean_ros.view.bag:cmd_view',
                            "the live view's 3D bicycle and plots of a bag, in a browser "
                            '(Rerun web viewer; needs the view extra)'), 'bicycle parameter file')
    p.add_argument('bag', help="rosbag2 bag directory, or a fleet's --record directory")
    p.add_argument('--view-port', default='0', metavar='PORT',
                   help='port of the web viewer (default 0: a free one)')
    p.add_argument('--view-host', default='127.0.0.1', metavar='HOST',
                   help='address to listen on (default 127.0.0.1: this machine only; '
                   '0.0.0.0 shows the run to every host that reaches this one)')


def _add_scale_commands(command):
    """Add sweep and animate."""
    with_params, with_controller = command.with_params, command.with_controller
    p = with_controller(command.with_bicycle(command(
        'sweep', 'bike_lean_ros.analysis.sweep:cmd_sweep',
        'many ROS-free closed-loop runs on dask.distributed (grid and Monte Carlo): CSV, '
        'heat maps, summary.md'), 'nominal bicycle parameter file'))
    p.add_argument('spec', help='sweep spec file (YAML; see config/sweeps/)')
    p.add_argument('--out', required=True, help='output directory (created if missing; '
                   "a sweep's own directory is resumed: points already in its sweep.csv are "
                   'skipped)')
    p.add_argument('--workers', type=WORKERS, default=None,
                   help=f'LocalCluster worker processes, {WORKERS.bounds} (default: the '
                   'number of cores)')
    p.add_argument('--scheduler', metavar='ADDRESS', default=None,
                   help='address of a running dask scheduler (e.g. tcp://127.0.0.1:8786) '
                   'instead of a LocalCluster')
    p.add_argument('--connect-timeout', type=CONNECT_TIMEOUT, default=None, metavar='SECONDS',
                   help=f'time to reach the --scheduler, {CONNECT_TIMEOUT.bounds} (default '
                   f'{DEFAULT_CONNECT_TIMEOUT:g} s)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')

    p = with_params(command('animate', 'bike_lean_ros.analysis.animation:cmd_animate',
                            'an animation of a run (3D view, ground track, torques) from a '
                            'bag or a simulate CSV: .gif, or .mp4 where ffmpeg is'))
    p.add_argument('input', help='rosbag2 bag directory or CSV of bike-lean simulate --output')
    # dest output: --out of the other subcommands is a directory, created before they run.
    p.add_argument('--out', dest='output', required=True, metavar='FILE',
                   help='animation file to write: .gif (Pillow) or .mp4 (needs ffmpeg)')
    p.add_argument('--fps', type=FPS, default=20.0, help=f'frames per second, {FPS.bounds} '
                   '(default 20)')
    p.add_argument('--force', action='store_true', help='replace an existing --out file')


def resolve(args):
    """Return the function that runs the parsed subcommand (importing its module)."""
    module, _, name = args.handler.partition(':')
    return getattr(importlib.import_module(module), name)


def _stdout_closed():
    """Say once, without a traceback, that stdout went away (`bike-lean ... | head`)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    print('bike-lean: error: standard output closed', file=sys.stderr)
    return EXIT_FAILURE


class _Interrupts:
    """
    SIGINT as Python's default handler takes it (a KeyboardInterrupt), remembered.

    A Ctrl-C that lands while an extension module loads does not always come out as a
    KeyboardInterrupt: numpy's PyCapsule_Import turns it into an ImportError, with no
    interrupt in the chain. Whatever fails after a SIGINT is the user's Ctrl-C.
    """

    REDELIVER = 0.01    # [s] after a dropped KeyboardInterrupt, the SIGINT again, and again
    REDELIVER_FOR = 5.0  # [s] at most, until one is raised outside the hook

    def __init__(self):
        self.count = 0
        self.in_hook = False

    def __call__(self, number, frame):
        if self.in_hook:    # raised in the hook it would be dropped too: the thread resends
            return
        self.count += 1
        raise KeyboardInterrupt

    def unraisable_hook(self, previous):
        """
        Return a sys.unraisablehook that takes up again a KeyboardInterrupt Python dropped.

        One raised inside a weakref callback or a __del__ (importlib's module locks have
        one, so a Ctrl-C during an import can land there) is printed as "Exception ignored"
        and lost, and the command would run on. The hook sends SIGINT again, from a thread,
        every REDELIVER seconds until a KeyboardInterrupt is raised (outside the hook: one
        that lands while the hook itself runs, starting that thread on a loaded machine, is
        let go), while this handler is still the one; anything else goes to `previous`.
        """
        import threading
        import time

        def again(count):
            deadline = time.monotonic() + self.REDELIVER_FOR
            while time.monotonic() < deadline:
                time.sleep(self.REDELIVER)
                if signal.getsignal(signal.SIGINT) is not self or self.count > count:
                    return
                signal.raise_signal(signal.SIGINT)

        def hook(unraisable):
            if not isinstance(unraisable.exc_value, KeyboardInterrupt):
                previous(unraisable)
                return
            self.in_hook = True
            try:
                threading.Thread(target=again, args=(self.count,), daemon=True).start()
            finally:
                self.in_hook = False
        return hook


def _say_interrupted(error):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    print(f'bike-lean: {error if isinstance(error, Interrupted) else "interrupted"}',
          file=sys.stderr)
    _forget_the_interrupt()
    return EXIT_INTERRUPTED


def _forget_the_interrupt():
    """
    Keep `python -m bike_lean_ros` from dying of SIGINT once the interrupt is handled.

    A KeyboardInterrupt that leaves code run by exec() or eval() of a string (dataclasses
    and namedtuple make their methods so, while a module loads) sets CPython's flag of an
    unhandled KeyboardInterrupt, even when this module catches it afterwards; after `-m`,
    CPython then ends the process by SIGINT instead of with its exit status (130). Each
    exec of a string starts by clearing that flag: an empty one does only that.
    """
    exec('')


def main(argv=None):
    """Entry point of bike-lean; returns the exit status."""
    interrupts = _Interrupts()
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, interrupts)
    previous_hook = sys.unraisablehook
    sys.unraisablehook = interrupts.unraisable_hook(previous_hook)
    try:
        args = build_parser().parse_args(argv)
        if getattr(args, 'out', None):
            check_output_dir(args.out)          # before anything long runs
        return resolve(args)(args)
    except BadInput as error:
        print(f'bike-lean: error: {errors.one_line(error)}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except (KeyboardInterrupt, Interrupted) as error:
        return _say_interrupted(error)
    except BrokenPipeError:
        return _stdout_closed()
    except Exception as error:     # a bug, not bad input: still one line, unless asked
        if interrupts.count:
            return _say_interrupted(error)
        if os.environ.get(TRACEBACK_VARIABLE):
            raise
        print(f'bike-lean: internal error: {type(error).__name__}: '
              f'{errors.one_line(error, 400)} (set {TRACEBACK_VARIABLE}=1 for the traceback)',
              file=sys.stderr)
        return EXIT_FAILURE
    finally:
        sys.unraisablehook = previous_hook
        if signal.getsignal(signal.SIGINT) is interrupts:
            signal.signal(signal.SIGINT, signal.default_int_handler)


if __name__ == '__main__':
    sys.exit(main())
