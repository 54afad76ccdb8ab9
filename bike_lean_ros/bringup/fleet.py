"""
A fleet: `bringup --bicycles N [--fleet FILE]` runs N graphs under /bike0 ... /bike{N-1}.

Each bicycle's graph (plant, controller, reference, markers) runs in a process of its own:
`python -m bike_lean_ros.bringup --namespace /bikeK --scenario <its scenario> ...`, i.e. the
graph's one-process mode (one executor, as a component container) once per bicycle. Why
that and not every graph in one process, or one process per role: a graph's tick is bound by
Python's CPU (messages taken and converted by rclpy), so one process holds one core at most
(its GIL), and a fleet in one process would use one of this machine's two cores; a process
per role splits every tick's five messages across processes, which the graph benchmark
measured as the slower layout (a process per node: more CPU per tick than one process).
One process per bicycle keeps each tick inside one process and lets the operating system
spread the bicycles over the cores; memory is the price (about 240 MB a bicycle).

The bicycles' scenarios come from the fleet file (`control.fleet`: initial states merged
over the scenario's), or without one the default scenario in lanes 4 m apart. Every option
is forwarded (mode, duration, params, processes, executor, markers, reference, fail-on-fall);
`--record PATH` makes PATH a directory with one bag per bicycle (PATH/bike0, ...). The
summary is one line per bicycle. SIGINT or SIGTERM stops every bicycle and exits 0; a
bicycle whose graph exits with an error stops the rest and exits 1 naming it.
"""

import contextlib
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

from bike_lean_ros.control import fleet
from bike_lean_ros.core.children import die_with_parent
from bike_lean_ros.core.errors import EXIT_FAILURE, EXIT_FELL, EXIT_STALLED

CHECK_PERIOD = 0.05   # [s wall] how often the bicycles' processes are looked at
STOP_WAIT = 20.0      # [s wall] for a bicycle's graph to stop on SIGINT before SIGKILL
STACKS_WAIT = 1.0     # [s wall] for a stuck graph to print its stacks (SIGUSR1)


def bicycles_of(args, bicycle_parameters):
    """Return the FleetBicycles of the options (--fleet, --bicycles, --scenario)."""
    prefix = args.namespace or ''
    if args.fleet:
        return fleet.load(args.fleet, bicycle_parameters['rR'], args.bicycles, prefix)
    return fleet.lanes(args.bicycles, args.scenario or None, prefix)


def bag_of(record, namespace):
    """Return the bag path of one bicycle under the fleet's --record directory."""
    return str(pathlib.Path(record) / namespace.strip('/').replace('/', '_'))


def child_command(args, namespace, scenario_path, params_dir):
    """Return the bringup command of one bicycle's graph."""
    command = [sys.executable, '-m', 'bike_lean_ros.bringup', '--quiet', '--summary-line',
               '--namespace', namespace, '--scenario', str(scenario_path),
               '--mode', args.mode, '--params', str(params_dir),
               '--processes', args.processes, '--executor', args.executor]
    if args.duration is not None:
        command += ['--duration', repr(float(args.duration))]
    if args.record:
        command += ['--record', bag_of(args.record, namespace)]
    command += ['--stall-timeout', repr(float(args.stall_timeout))]
    for flag in ('no_reference', 'no_markers', 'fail_on_fall', 'fail_on_stall'):
        if getattr(args, flag):
            command.append('--' + flag.replace('_', '-'))
    return command


class Fleet:
    """The bicycles' bringup processes, their outputs, and how they ended."""

    def __init__(self, bicycles, workdir):
        self.bicycles = bicycles
        self.workdir = pathlib.Path(workdir)
        self.processes = {}      # namespace -> Popen
        self.outputs = {}        # namespace -> path of its stdout (its summary line)

    def start(self, args, params_dir):
        """Start every bicycle's graph, each in a session of its own (we stop them)."""
        scenarios = fleet.write_scenarios(self.bicycles, self.workdir)
        if args.record:
            pathlib.Path(args.record).mkdir()
        for bicycle, scenario_path in zip(self.bicycles, scenarios):
            ns = bicycle.namespace
            self.outputs[ns] = scenario_path.with_suffix('.out')
            with open(self.outputs[ns], 'wb') as out:
                self.processes[ns] = subprocess.Popen(
                    child_command(args, ns, scenario_path, params_dir), stdout=out,
                    start_new_session=True, env=dict(os.environ),
                    preexec_fn=die_with_parent())

    def failed(self):
        """Return (namespace, status) of a bicycle whose graph exited with an error, or None."""
        for ns, process in self.processes.items():
            status = process.poll()
            if status not in (None, 0, EXIT_FELL, EXIT_STALLED):
                return ns, status
        return None

    def done(self):
        return all(p.poll() is not None for p in self.processes.values())

    def stop(self):
        """
        SIGINT every graph still running (each stops its nodes), SIGKILL what stays.

        A graph that has not stopped after STOP_WAIT gets SIGUSR1 first: bringup then
        prints the stack of each of its threads (faulthandler), which says where it hung.
        """
        for sig, wait in ((signal.SIGINT, STOP_WAIT), (signal.SIGKILL, 5.0)):
            alive = [p for p in self.processes.values() if p.poll() is None]
            if sig == signal.SIGKILL and alive:
                self._show_stacks(alive)
            for process in alive:
                with contextlib.suppress(ProcessLookupError):
                    process.send_signal(sig)
            deadline = time.monotonic() + wait
            for process in alive:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    process.wait(max(0.0, deadline - time.monotonic()))

    def _show_stacks(self, alive):
        """Ask each graph in `alive` for its threads' stacks (SIGUSR1), in the fleet's log."""
        names = [ns for ns, p in self.processes.items() if p in alive]
        print(f'bringup: {", ".join(names)} did not stop within {STOP_WAIT:g} s of SIGINT; '
              'the stacks of its threads follow, then SIGKILL', file=sys.stderr, flush=True)
        for process in alive:
            with contextlib.suppress(ProcessLookupError):
                process.send_signal(signal.SIGUSR1)
        time.sleep(STACKS_WAIT)

    def summary(self, wall):
        """Return the fleet's summary: a heading and one line per bicycle."""
        lines = [f'bike_lean_ros fleet summary: {len(self.bicycles)} bicycles in '
                 f'{wall:.2f} s wall']
        for ns, process in self.processes.items():
            try:
                text = self.outputs[ns].read_text(errors='replace').strip().splitlines()
            except OSError:
                text = []
            line = next((t for t in reversed(text) if t.startswith(ns)), None)
            lines.append(line or f'{ns}: no summary (its graph exited with status '
                         f'{process.returncode})')
        return '\n'.join(lines)


def run(args, stop):
    """Run the fleet until every graph ends, one fails or a signal comes; the exit status."""
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix='bike_fleet_') as workdir:
        group = Fleet(args.fleet_bicycles, workdir)
        status = 0
        try:
            group.start(args, args.params)
            while not stop and not group.done():
                failed = group.failed()
                if failed:
                    print(f'bringup: error: bicycle {failed[0]} exited with status '
                          f'{failed[1]}; stopping the fleet', file=sys.stderr)
                    status = EXIT_FAILURE
                    break
                time.sleep(CHECK_PERIOD)
        finally:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            group.stop()
            print(group.summary(time.monotonic() - started))
        for outcome in (EXIT_FELL, EXIT_STALLED):   # a fall first, as one bringup does
            if status == 0 and not stop and any(p.returncode == outcome
                                                for p in group.processes.values()):
                status = outcome
    return status
