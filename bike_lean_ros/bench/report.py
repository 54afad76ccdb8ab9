"""The whole benchmark: run the items, print the table, write bench.md and bench.json."""

import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile
import time

from bike_lean_ros.bench import processes
from bike_lean_ros.bench.common import BenchError, fmt, FREE_DURATION, GRAPH_RUNS, GROWTH_GRID, \
    log, machine, machine_lines, PAPER_DURATION, row, setup, SIZES, SOAK_DURATION, table
from bike_lean_ros.bench.fleet import fleet_rows, plot_fleet, target_lines as fleet_target_lines
from bike_lean_ros.bench.graph import ros_rows, SHUTDOWN_TARGET, STARTUP_TARGET
from bike_lean_ros.bench.learning import learning_rows
from bike_lean_ros.bench.micro import bench_growth, bench_paper_scenario, bench_state_derivative, \
    bench_torque_free, plot_growth
from bike_lean_ros.bench.soak import soak, soak_rows
import numpy as np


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
                note='target: at most 2x the reference; '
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


TIMER_LATE_TARGET = 1.2   # realtime late ticks at most this many times the bare timer's
FACTOR_TOLERANCE = 0.005  # realtime: |achieved factor - 1| over the ticking window


def target_lines(ros):
    """Return one line per target of the graph rows: the figure, the limit, met or not."""
    lockstep = ros['lockstep']['runs']
    floor = float(np.median(ros['lockstep']['round_trips_s']['events']))
    timing = ros['timing']['runs']
    realtime = timing['realtime']['ticks_at_probe']
    ticker = ros['timing']['ticker']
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
        (f'start-up to the first tick <= {STARTUP_TARGET:g} s',
         lockstep['lockstep_events_one']['startup_s'], STARTUP_TARGET, 's', True),
        (f'shut-down, the last tick answered to the exit, <= {SHUTDOWN_TARGET:g} s',
         lockstep['lockstep_events_one']['shutdown_s'], SHUTDOWN_TARGET, 's', True),
        ('whole lockstep process <= 2x `simulate`, paired', ros['lockstep']['whole']['ratio'],
         2.0, 'x', True),
        ('whole lockstep process <= 2.0 s (quiet)', ros['lockstep']['whole']['graph_s'], 2.0,
         's', True),
        ('paced, quiet: falls 0', int(timing['paced']['fell']), 0, '', True),
        ('paced, quiet: zero-torque ticks 0', timing['paced']['zero_torque_ticks'], 0, '', True),
        ('paced, busy: falls 0', int(timing['paced_busy']['fell']), 0, '', True),
        ('paced, busy: zero-torque ticks 0', timing['paced_busy']['zero_torque_ticks'], 0, '',
         True),
        ('realtime late ticks < 0.5 %', realtime['late_percent'], 0.5, '%', True),
        (f"realtime late ticks <= {TIMER_LATE_TARGET:g}x the bare timer's (its "
         f'{ticker["late_percent"]:.3g} %)', realtime['late_percent'],
         TIMER_LATE_TARGET * ticker['late_percent'], '%', True),
        (f'realtime {timing["realtime"]["duration"]:g} s: |achieved factor - 1| over its '
         f'ticking window <= {FACTOR_TOLERANCE:g} (factor '
         f'{timing["realtime"]["factor"]:.4f})', abs(timing['realtime']['factor'] - 1.0),
         FACTOR_TOLERANCE, '', True),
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
    info, (model, settings, parameters) = machine(), setup()
    started = time.monotonic()
    rows, raw = ros_free_rows(model, settings, parameters, sizes, grid)
    with tempfile.TemporaryDirectory(prefix='bike_bench_') as tmp:
        tmp = pathlib.Path(tmp)
        if ros:
            ros_part, raw['ros'] = ros_rows(tmp, sizes, model, settings, parameters)
            rows = rows[:-len(raw['growth'])] + ros_part + rows[-len(raw['growth']):]
        rows += bench_cli_startup()
        fleet_part, raw['fleet'] = fleet_rows(tmp, size, ros)
        rows += fleet_part
        rows += learning_rows(size, raw)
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
        notes += target_lines(raw['ros']) + fleet_target_lines(raw['fleet'])
    notes += raw['learning']['targets']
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
        extra = ''
        if 'lockstep' in raw['fleet']:
            plot_fleet(raw['fleet']['lockstep'], out / 'fleet_lockstep.png',
                       title=f'{info["cpu"]}, {info["cores"]} cores')
            extra = '\n![lockstep ticks per second against bicycles](fleet_lockstep.png)\n'
        (out / 'bench.md').write_text(text + f'\n![cost against simulated ticks]({png.name})\n'
                                      + extra)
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
    except KeyboardInterrupt:     # what the runs started, stopped (cli says the rest)
        processes.stop_started()
        raise
    print(text, end='')
    if args.out:
        log(f'wrote {pathlib.Path(args.out) / "bench.md"}, bench.json, bench_growth.png')
    return 0
