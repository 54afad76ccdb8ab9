"""
Item 9 of `bike-lean bench`: the markers' cost, a fleet of bicycles, and the sweep on Dask.

    python -m bike_lean_ros.bench.fleet [--quick] [--out DIR]

runs only these rows (`bike-lean bench` runs them after the others). Each figure is printed
beside a reference measured in the same run:

- lockstep ticks per second of one graph with the markers node, against the same graph
  with `--no-markers`, in alternating rounds (the best of each counts);
- lockstep ticks per second of the whole fleet (`bringup --bicycles N`) against N, in the
  window where all N graphs tick (from the last first status to the first finished one,
  the plants' diagnostics interpolated), beside N times the one-bicycle figure (linear
  scaling) and as a PNG with --out;
- how many bicycles hold a real-time factor of at least 0.98 in paced mode (each bicycle's
  achieved factor over the window where all tick): N = 1, 2, 3, 4, 6, 8, 12, ... until the
  slowest bicycle's falls below it, then halving between the last N that held and it; beside
  the capacity that one bicycle's CPU per simulated second predicts for this machine's
  cores, and the target line of FLEET_TARGET bicycles;
- the sweep (`analysis.sweep_bench`): runs per second on 1 and 2 workers and the overhead
  per run, against the bare ROS-free loop.
"""

import argparse
import math
import os
import pathlib
import sys
import tempfile
import time

from bike_lean_ros.bench.common import BenchError, log, long_enough, row, ShortRun, table
from bike_lean_ros.bench.processes import bringup_command, Probe, ros_env, start, stop, \
    stop_started, tail
from bike_lean_ros.core import reports
from bike_lean_ros.core.arguments import check_output_dir, UsageError
from bike_lean_ros.core.errors import EXIT_BAD_INPUT, EXIT_INTERRUPTED
import numpy as np
import psutil

TARGET_FACTOR = 0.98
FLEET_TARGET = 3      # bicycles that hold TARGET_FACTOR in paced mode on this 2-core machine
CPU_SAMPLE = 0.5      # [s wall] between CPU samples of the fleet's processes
MIN_WINDOW = 2.0      # [s wall] all bicycles ticking, at least (statuses come at 1 Hz)
WINDOW = 5.0          # [s wall] the lockstep fleets' runs are made this long, at least
PACED_STEPS = (1, 2, 3, 4, 6, 8, 12, 16, 24)   # paced fleets tried, then halving between
SIZES = {
    'full': {'markers': 20.0, 'markers_rounds': 2, 'lockstep': 20.0,
             'fleets': (1, 2, 3, 4, 6), 'paced': 15.0, 'paced_max': 24,
             'sweep_points': 16, 'sweep_duration': 4.0, 'sweep_rounds': 3},
    'quick': {'markers': 4.0, 'markers_rounds': 1, 'lockstep': 4.0, 'fleets': (1, 2),
              'paced': 4.0, 'paced_max': 2, 'sweep_points': 4, 'sweep_duration': 1.0,
              'sweep_rounds': 1},
}


class FleetProbe(Probe):
    """A probe on the diagnostics of every bicycle: (arrival, ticks, sim time) per plant."""

    def __init__(self, namespaces):
        super().__init__('bench_fleet_probe')
        from diagnostic_msgs.msg import DiagnosticArray
        self.samples = {ns: [] for ns in namespaces}
        self.finished = {}
        for ns in namespaces:
            self.node.create_subscription(
                DiagnosticArray, f'{ns}/diagnostics',
                lambda msg, ns=ns: self.on_status(ns, msg), 100)

    def on_status(self, ns, msg):
        now = time.perf_counter()
        for _, report in reports.read_array(msg, reports.PlantReport):
            if report.message.startswith('waiting'):
                continue
            self.samples[ns].append((now, report.ticks, report.time))
            if report.finished:
                self.finished.setdefault(ns, now)


def _tree_cpu(pid):
    """CPU seconds of a process and all its descendants (nan once gone)."""
    try:
        parent = psutil.Process(pid)
        processes = [parent] + parent.children(recursive=True)
    except psutil.Error:
        return math.nan
    total = 0.0
    for process in processes:
        try:
            times = process.cpu_times()
        except psutil.Error:
            continue
        total += times.user + times.system
    return total


def run_fleet(tmp, name, count, mode, duration, extra=()):
    """
    Run `bringup --bicycles count` to its end; return the common window's figures.

    A window too short to measure (a fast machine, a late probe) runs again, longer
    (common.long_enough); 'duration' in the figures is the run's.
    """
    return long_enough(name, duration, lambda duration, attempt: dict(_run_fleet_once(
        tmp, f'{name}_{attempt}' if attempt else name, count, mode, duration, extra),
        duration=duration))


def _run_fleet_once(tmp, name, count, mode, duration, extra):
    """One run of run_fleet."""
    namespaces = [f'/bike{k}' for k in range(count)]
    command = bringup_command(mode, duration, ['--bicycles', str(count), *extra])
    log_path = tmp / f'{name}.log'
    process = start(command, log_path)
    cpu = []
    probe = None
    try:
        # Made just after the graph's process started: discovered at once (graph.py:
        # _probe_after_start).
        probe = FleetProbe(namespaces)
        deadline = time.monotonic() + 120.0 + 30.0 * duration * count
        while process.poll() is None:
            if time.monotonic() > deadline:
                raise BenchError(f'{name}: the fleet did not finish:\n{tail(log_path)}')
            probe.spin(0.05)
            now = time.perf_counter()
            if all(probe.samples.values()) and not probe.finished and (
                    not cpu or now - cpu[-1][0] >= CPU_SAMPLE):
                cpu.append((now, _tree_cpu(process.pid)))
        for _ in range(10):
            probe.spin(0.02)
    finally:
        stop(process)
        if probe is not None:
            probe.close()
    if process.returncode != 0:
        raise BenchError(f'{name}: bringup exited {process.returncode}:\n{tail(log_path)}')
    return window_figures(probe.samples, cpu, name)


def window_figures(samples, cpu, name):
    """Return ticks/s, the slowest factor and CPU/sim-s over the window where all tick."""
    if not all(len(s) >= 2 for s in samples.values()):
        raise ShortRun(f'{name}: too few plant statuses ({[len(s) for s in samples.values()]})')
    start = max(s[0][0] for s in samples.values())
    end = min(s[-1][0] for s in samples.values())
    if end - start < MIN_WINDOW:
        raise ShortRun(f'{name}: the bicycles ticked together for {end - start:.2f} s only')
    ticks, factors, simulated = 0.0, [], 0.0
    for series in samples.values():
        t, k, s = (np.array(c) for c in zip(*series))
        ticks += np.interp(end, t, k) - np.interp(start, t, k)
        advanced = np.interp(end, t, s) - np.interp(start, t, s)
        simulated += advanced
        factors.append(advanced / (end - start))
    inside = [(t, c) for t, c in cpu if start <= t <= end and math.isfinite(c)]
    cpu_per_s = ((inside[-1][1] - inside[0][1]) / simulated
                 if len(inside) >= 2 and simulated > 0 else math.nan)
    return {'window_s': end - start, 'ticks_per_s': ticks / (end - start),
            'slowest_factor': min(factors), 'factors': factors,
            'cpu_per_simulated_s': cpu_per_s}


def bench_markers(tmp, sizes):
    """Lockstep ticks/s of one graph with and without the markers node, alternating."""
    best = {'with': math.nan, 'without': math.nan, 'factor': math.nan}
    for round_ in range(sizes['markers_rounds']):
        for label, extra in (('with', ()), ('without', ('--no-markers',))):
            log(f'9. markers round {round_ + 1}: lockstep {sizes["markers"]:g} s {label} the '
                'markers node')
            figures = run_fleet(tmp, f'markers_{label}_{round_}', 1, 'lockstep',
                                sizes['markers'], extra)
            best[label] = np.nanmax([best[label], figures['ticks_per_s']])
            if label == 'without':
                best['factor'] = np.nanmax([best['factor'], figures['slowest_factor']])
    return [row('9', f'lockstep ticks per second, one graph with the markers node, nobody '
                f'subscribed to markers (best of {sizes["markers_rounds"]})', best['with'],
                'ticks/s', 'the same graph, --no-markers (alternating rounds)', best['without'],
                note='the markers node runs in a process of its own; ratio 1 = no cost')], best


def bench_lockstep_fleets(tmp, sizes, factor=math.nan):
    """
    Lockstep ticks/s of the whole fleet against N.

    The runs last sizes['lockstep'] simulated seconds, or longer, so that one bicycle at
    the real-time `factor` measured in lockstep (the markers rows) ticks WINDOW wall s.
    """
    measured = {}
    duration = sizes['lockstep']
    if math.isfinite(factor):
        duration = max(duration, float(np.ceil(WINDOW * factor)))
    for count in sizes['fleets']:
        log(f'9. fleet lockstep: bringup --bicycles {count} --mode lockstep --duration '
            f'{duration:g}')
        measured[count] = run_fleet(tmp, f'fleet_lockstep_{count}', count, 'lockstep',
                                    duration)
    one = measured[min(measured)]['ticks_per_s']
    rows = [row('9', f'lockstep, {n} bicycles: ticks per second of the whole fleet',
                m['ticks_per_s'], 'ticks/s', f'{n} x one bicycle (linear scaling)', n * one,
                note=f'{m["duration"]:g} s runs; window {m["window_s"]:.1f} s with all ticking; '
                f'slowest bicycle '
                f'x{m["slowest_factor"]:.2f} real time; markers on')
            for n, m in measured.items()]
    return rows, measured


def bench_paced_capacity(tmp, sizes):
    """
    How many bicycles hold real-time factor >= TARGET_FACTOR in paced mode.

    Fleets of PACED_STEPS bicycles (up to sizes['paced_max']) until one does not hold,
    then halving between the largest that held and it: the largest N that holds, in a
    few runs.
    """
    measured = {}

    def holds(count):
        log(f'9. fleet paced: bringup --bicycles {count} --duration {sizes["paced"]:g}')
        measured[count] = run_fleet(tmp, f'fleet_paced_{count}', count, 'paced',
                                    sizes['paced'])
        return measured[count]['slowest_factor'] >= TARGET_FACTOR
    held, failed = 0, None
    for count in [n for n in PACED_STEPS if n <= sizes['paced_max']]:
        if not holds(count):
            failed = count
            break
        held = count
    while failed is not None and failed - held > 1:
        middle = (held + failed) // 2
        if holds(middle):
            held = middle
        else:
            failed = middle
    cores = os.cpu_count() or 1
    per_bicycle = measured[1]['cpu_per_simulated_s']
    predicted = cores / per_bicycle if per_bicycle > 0 else math.nan
    # Each bicycle's factor is in the JSON (raw fleet paced N factors); the note gives the
    # slowest and the fastest of each N.
    factors = ', '.join(f'{n}: x{min(m["factors"]):.3f}-{max(m["factors"]):.3f}'
                        for n, m in sorted(measured.items()))
    rows = [row('9', f'paced: bicycles held at a real-time factor >= {TARGET_FACTOR} '
                '(slowest bicycle)', held, 'bicycles', f'{cores} cores / CPU per simulated '
                f'second of one bicycle ({per_bicycle:.3f} s/s, its processes)', predicted,
                note=f'real-time factors by N, slowest-fastest: {factors}; markers on')]
    return rows, measured


def target_lines(raw):
    """Return the paced fleet's target line (`raw`: fleet_rows' figures), if it ran."""
    if 'paced' not in raw:
        return []
    measured = raw['paced']
    held = 0
    for count in sorted(measured):
        if measured[count]['slowest_factor'] < TARGET_FACTOR:
            break
        held = count
    if held < FLEET_TARGET and max(measured) < FLEET_TARGET and held == max(measured):
        verdict = f'not measured: the runs went up to {max(measured)} (--quick)'
    else:
        verdict = 'met' if held >= FLEET_TARGET else 'NOT met'
    return [f'- target {FLEET_TARGET} bicycles in paced mode, each >= x{TARGET_FACTOR:g} real '
            f'time: {held} held ({verdict})']


def bench_sweep(sizes):
    """Return the sweep rows: runs/s on 1 and 2 workers, overhead per run, the bare loop."""
    from bike_lean_ros.analysis import sweep_bench
    log(f'9. sweep: {sizes["sweep_points"]} points of {sizes["sweep_duration"]:g} s on 1 and 2 '
        'workers, and the bare loop')
    figures = {}
    sweep_bench.measure(sizes['sweep_points'], sizes['sweep_duration'],
                        sizes['sweep_rounds'], figures=figures)
    bare = figures['bare_run_s']
    rows = []
    for n in (1, 2):
        rows.append(row('9', f'sweep, LocalCluster of {n} worker{"s" if n > 1 else ""}: runs '
                        'per second', figures['runs_per_s'][n], 'runs/s',
                        'bare ROS-free loop (sim.closed_loop, one process)', 1.0 / bare,
                        note=f'{sizes["sweep_points"]} points of {sizes["sweep_duration"]:g} s'))
        rows.append(row('9', f'sweep, {n} worker{"s" if n > 1 else ""}: overhead per run '
                        '(worker time per run - bare run)', figures['overhead_s'][n] * 1e3,
                        'ms', 'bare run', bare * 1e3))
    rows.append(row('9', 'sweep: 2 workers against 1 (runs/s)',
                    figures['runs_per_s'][2] / figures['runs_per_s'][1], 'x',
                    'the bare loop in 2 plain processes at once against 1', figures['plain_x'],
                    note=f'target >= {sweep_bench.TARGET_SPEEDUP}x'))
    return rows, figures


def plot_fleet(measured, path, title=''):
    """Write the PNG of lockstep ticks/s against N (the fleet and linear scaling)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    counts = sorted(measured)
    ticks = [measured[n]['ticks_per_s'] for n in counts]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot(counts, ticks, 'o-', label='whole fleet (measured)')
    ax.plot(counts, [ticks[0] * n for n in counts], '--', color='grey',
            label='N x one bicycle (linear)')
    ax.plot(counts, [t / n for t, n in zip(ticks, counts)], 's-', label='per bicycle')
    ax.set_xlabel('bicycles N (bringup --bicycles N --mode lockstep)')
    ax.set_ylabel('lockstep ticks per second')
    ax.set_xticks(counts)
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper left')
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fleet_rows(tmp, size='full', ros=True):
    """Item 9: rows and raw figures (the ROS rows only with `ros`)."""
    sizes = SIZES[size]
    rows, raw = [], {}
    if ros:
        ros_env()
        marker_rows, raw['markers'] = bench_markers(tmp, sizes)
        lockstep_rows, raw['lockstep'] = bench_lockstep_fleets(tmp, sizes,
                                                               raw['markers']['factor'])
        paced_rows, raw['paced'] = bench_paced_capacity(tmp, sizes)
        rows += marker_rows + lockstep_rows + paced_rows
    sweep_rows, raw['sweep'] = bench_sweep(sizes)
    return rows + sweep_rows, raw


def main(argv=None):
    """Run item 9 alone; print its rows (and write DIR/fleet_lockstep.png with --out)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--quick', action='store_true', help='short versions')
    parser.add_argument('--out', metavar='DIR', help='write DIR/fleet_lockstep.png')
    args = parser.parse_args(argv)
    if args.out:
        try:
            check_output_dir(args.out)     # before the runs, not after them
        except UsageError as error:
            print(f'bench.fleet: error: {error}', file=sys.stderr)
            return EXIT_BAD_INPUT
    load_start = os.getloadavg()[0]      # at the end, it is the fleets' own load as well
    with tempfile.TemporaryDirectory(prefix='bike_bench_fleet_') as tmp:
        try:
            rows, raw = fleet_rows(pathlib.Path(tmp), 'quick' if args.quick else 'full')
        except BenchError as error:
            print(f'bike-lean: error: bench: {error}', file=sys.stderr)
            return 1
        except KeyboardInterrupt:     # its processes are stopped on the way out
            stop_started()
            print('bench.fleet: interrupted', file=sys.stderr)
            return EXIT_INTERRUPTED
    print(table(rows))
    for line in target_lines(raw):
        print(line)
    print(f'\n- load average {load_start:.2f} at the start; at the end '
          f'{", ".join(f"{v:.2f}" for v in os.getloadavg())} (the last fleets\' own); '
          f'{os.cpu_count()} cores')
    if args.out:
        out = pathlib.Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        plot_fleet(raw['lockstep'], out / 'fleet_lockstep.png',
                   title=f'{os.cpu_count()} cores, load average {load_start:.1f} at the start')
        log(f'wrote {out / "fleet_lockstep.png"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
