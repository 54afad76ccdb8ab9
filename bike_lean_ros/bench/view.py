"""
What `bringup --view` costs the graph: lockstep tick CPU of the graph's process.

`python -m bike_lean_ros.bench.view [--quick]` runs one lockstep graph with and without
`--view`, alternating rounds, and takes the CPU time of bringup's own process (the graph's
three nodes and its monitor; the viewer and Rerun's server are processes of their own) over
the window from the plant's first status after the start to its finished one, per tick. The
row's reference is the run without the view, measured in the same rounds; the target is at
most +5 %. With --view the run does not end by itself (the view stays open): the benchmark
stops it with SIGINT once the plant reported its last tick.
"""

import argparse
import math
import os
import pathlib
import sys
import tempfile
import time

from bike_lean_ros.bench.common import BenchError, log, row, table
from bike_lean_ros.bench.processes import bringup_command, cpu_seconds, Probe, ros_env, \
    start, stop, tail

SIZES = {'full': {'duration': 20.0, 'rounds': 3}, 'quick': {'duration': 4.0, 'rounds': 1}}
RATE = 200.0      # [Hz] of config/controller.yaml


def run_once(tmp, name, duration, view):
    """Return (CPU s, ticks) of bringup's process over one lockstep run's window."""
    probe = Probe(f'bench_{name}')
    probe.follow_diagnostics()
    window = {}
    process = start(bringup_command('lockstep', duration, ['--view'] if view else []),
                    tmp / f'{name}.log')

    def on_plant(now, plant):
        # A core.reports.PlantReport (Probe.follow_diagnostics reads them).
        if plant.message.startswith('waiting') or 'end' in window:
            return
        seen = (plant.time, cpu_seconds(process.pid))
        window.setdefault('start', seen)
        if plant.finished:
            window['end'] = seen
    probe.on_plant = on_plant
    deadline = time.monotonic() + 180.0 + 20.0 * duration
    try:
        while 'end' not in window:
            if process.poll() is not None or time.monotonic() > deadline:
                raise BenchError(f'{name}: no finished run (exit {process.returncode}):\n'
                                 f'{tail(tmp / f"{name}.log")}')
            probe.spin(0.02)
    finally:
        stop(process)
        probe.close()
    if process.returncode != 0:
        raise BenchError(f'{name}: bringup exited {process.returncode}:\n'
                         f'{tail(tmp / f"{name}.log")}')
    (s0, c0), (s1, c1) = window['start'], window['end']
    return c1 - c0, round((s1 - s0) * RATE)


def bench_view(tmp, sizes):
    """Return the row and the raw figures: CPU per tick with and without --view (best)."""
    runs = {'with': [], 'without': []}
    for round_ in range(sizes['rounds']):
        for label in ('without', 'with'):
            log(f'10. view round {round_ + 1}: lockstep {sizes["duration"]:g} s {label} '
                '--view')
            cpu, ticks = run_once(tmp, f'view_{label}_{round_}', sizes['duration'],
                                  label == 'with')
            runs[label].append(cpu / ticks * 1e3 if ticks else math.nan)
    best = {label: min(values) for label, values in runs.items()}
    return row('10', "lockstep tick CPU of the graph's own process with `--view` (best of "
               f'{sizes["rounds"]}, {sizes["duration"]:g} s)', best['with'], 'ms CPU/tick',
               'the same without --view (alternating rounds)', best['without'],
               note='the viewer and its Rerun server are processes of their own; target '
               'ratio <= 1.05'), runs


def main(argv=None):
    """Run item 10 alone and print its row."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--quick', action='store_true', help='short version')
    args = parser.parse_args(argv)
    from bike_lean_ros.view import live
    why = live.available()
    if why:
        print(f'bike-lean: error: bench: {why}', file=sys.stderr)
        return 2
    ros_env()
    with tempfile.TemporaryDirectory(prefix='bike_bench_view_') as tmp:
        try:
            result, runs = bench_view(pathlib.Path(tmp),
                                      SIZES['quick' if args.quick else 'full'])
        except BenchError as error:
            print(f'bike-lean: error: bench: {error}', file=sys.stderr)
            return 1
    print(table([result]))
    print(f'\n- every round [ms CPU/tick]: with {runs["with"]}, without {runs["without"]}; '
          f'load average at the end {", ".join(f"{v:.2f}" for v in os.getloadavg())}; '
          f'{os.cpu_count()} cores')
    return 0


if __name__ == '__main__':
    sys.exit(main())
