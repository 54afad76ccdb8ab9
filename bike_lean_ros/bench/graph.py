"""Items 4-6: the lockstep, paced and realtime graph, memory and CPU, against bare rclpy."""

import json
import math
import subprocess
import sys
import time

from bike_lean_ros.bench import run_log
from bike_lean_ros.bench.common import BenchError, BUSY, EXECUTOR_NAMES, LATE, log, \
    long_enough, PING_COUNT, row, ShortRun
from bike_lean_ros.bench.processes import bringup_command, busy_processes, cpu_seconds, \
    helper_command, node_pids, Probe, ros_env, rss_mb, start, stop, tail
from bike_lean_ros.core import names
import numpy as np


# -- 4. lockstep and start-up --------------------------------------------------------------
STARTUP_TARGET = 0.6     # [s] bringup's start to the plant's first tick
SHUTDOWN_TARGET = 0.3    # [s] the last tick answered to bringup's exit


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


def bench_bare_start(tmp, repeats=3):
    """
    Median [s] from the spawn of a bare rclpy process to its node built, numpy imported too.

    The floor under the graph's start-up on this machine, as it is during the run: the
    interpreter, rclpy and numpy imported, rclpy.init, one node.
    """
    log(f'4. reference: a bare rclpy process that imports numpy, to its node built '
        f'({repeats} runs)')
    starts = []
    for k in range(repeats):
        out_path = tmp / f'bare_start_{k}.json'
        began = time.time()
        with open(out_path, 'wb') as out, open(tmp / 'bare_start.log', 'ab') as err:
            status = subprocess.run(helper_command('start'), stdout=out, stderr=err,
                                    env=ros_env(), timeout=120).returncode
        try:
            built = float(json.loads(out_path.read_text()))
        except ValueError:
            built = None
        if status != 0 or built is None:
            raise BenchError(f'the bare start process exited {status}:\n'
                             f'{tail(tmp / "bare_start.log")}')
        starts.append(built - began)
    return float(np.median(starts))


def run_graph(tmp, name, mode, duration, extra=(), busy=0, clock=False, per_node=False,
              rate=200.0, sample=0.5):
    """
    Run one bringup to its end with a probe on its diagnostics (and /clock); return figures.

    A run that ended before the probe saw a status after its start (or a realtime run's
    ticks) is run again, longer (common.long_enough); `duration` in the figures is the run's.
    """
    return long_enough(name, duration, lambda duration, attempt: _run_graph_once(
        tmp, f'{name}_{attempt}' if attempt else name, mode, duration, extra, busy, clock,
        per_node, rate, sample))


def _run_graph_once(tmp, name, mode, duration, extra, busy, clock, per_node, rate, sample):
    """
    One run of run_graph.

    The window of the per-tick and CPU figures runs from the plant's start (its log line
    'started: publishing tick 0', tick 0 at simulated time 0, read from the run's own
    output) to its 'finished' status (the last tick answered) as the probe saw it; CPU is
    sampled all along and interpolated at the start; RSS is sampled every `sample` s wall.
    """
    command = bringup_command(mode, duration, list(extra) + (
        ['--processes', 'per-node'] if per_node else []))
    log_path = tmp / f'{name}.log'
    window, pids = {}, {}

    def on_plant(now, report):
        if report.message.startswith('waiting') or 'end' in window:
            return
        window['last'] = (now, report.time, {n: cpu_seconds(p) for n, p in pids.items()})
        if report.finished:
            window['end'] = window['last']
    with busy_processes(busy):
        wall_start = time.time()
        process = start(command, log_path)
        pids['bringup'] = process.pid
        probe = None
        try:
            probe = _probe_after_start(name, clock, on_plant)
            if per_node:
                pids.update(node_pids(process))
            wall, exited, rss, cpu = _watch(process, probe, pids, name, log_path,
                                            120.0 + 20.0 * duration, sample)
        finally:
            stop(process, [p for n, p in pids.items() if n != 'bringup'])
            if probe is not None:
                probe.close()
    if process.returncode != 0:
        raise BenchError(f'{name}: bringup exited {process.returncode}:\n{tail(log_path)}')
    started = run_log.started_at(log_path)
    if started is None:
        raise BenchError(f"{name}: no 'started: publishing tick 0' in the log:\n"
                         f'{tail(log_path)}')
    # The log's stamps are the system clock's; the probe's, perf_counter's.
    begin = started - time.time() + time.perf_counter()
    if 'last' not in window or not window['last'][1] > 0.0:
        raise ShortRun(f'the probe saw no plant status after the start ({len(probe.plant)} '
                       'plant statuses): its subscription came after the run')
    if clock and len([a for a in probe.arrivals if a[1] > 0]) < 10:
        raise ShortRun(f'the probe saw {len(probe.arrivals)} ticks on /clock only')
    window['start'] = (begin, 0.0, {n: _interpolate(cpu[n], begin) for n in pids})
    figures = _window_figures(window, probe, pids, rate)
    figures.update({
        'wall_total_s': wall, 'startup_s': started - wall_start,
        'startup_parts': {} if per_node else run_log.startup_parts(log_path, wall_start, started),
        'shutdown_s': exited - window['end'][0], 'rss_mb': rss, 'processes': sorted(pids),
        'busy': busy, 'mode': mode, 'duration': duration})
    if clock:
        figures['arrivals'] = [a for a in probe.arrivals if a[1] > 0]
    return figures


CPU_SAMPLE = 0.05     # [s wall] between CPU samples (the window's start is interpolated)


def _probe_after_start(name, clock, on_plant):
    """
    Return the run's probe, made just after its graph's process started.

    A participant that is new when the graph's comes up is discovered at once (its first
    announcements are still going out); one made before the graph is heard of at its next
    periodic announcement: within 250 ms under the graph's Fast DDS profile, which the
    bench's process takes too (`processes.ros_env`), 3 s under Fast DDS's defaults.
    """
    probe = Probe(f'bench_{name}')
    probe.follow_diagnostics()
    if clock:
        probe.follow_clock()
    probe.on_plant = on_plant
    return probe


def _interpolate(samples, at):
    """Return the CPU seconds at perf_counter `at` from (perf_counter, seconds) samples."""
    times, values = zip(*samples)
    return float(np.interp(at, times, values))


def _watch(process, probe, pids, name, log_path, timeout, sample):
    """
    Spin the probe until bringup exits; sample CPU and RSS.

    Returns its wall time, exit time, peak RSS and the CPU samples (per process:
    (perf_counter, seconds)).
    """
    perf_start = time.perf_counter()
    deadline = time.monotonic() + timeout
    next_sample = next_cpu = 0.0
    rss, cpu = {}, {n: [] for n in pids}
    while process.poll() is None:
        if time.monotonic() > deadline:
            raise BenchError(f'{name}: bringup did not finish:\n{tail(log_path)}')
        probe.spin(0.02)
        now = time.monotonic()
        if now >= next_cpu:
            for n, p in pids.items():
                value = cpu_seconds(p)
                if math.isfinite(value):
                    cpu[n].append((time.perf_counter(), value))
            next_cpu = now + CPU_SAMPLE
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
    return wall, exited, rss, cpu


def _window_figures(window, probe, pids, rate):
    """Return the figures of the window from the plant's first status to its last tick."""
    # The finished status can be lost with the graph that stops soon after it: then the
    # window ends at the last status seen (at most diagnostics_period before).
    end_seen = 'end' in window
    window.setdefault('end', window['last'])
    (t0, s0, cpu0), (t1, s1, cpu1) = window['start'], window['end']
    last = probe.plant[-1][1]
    factors = [report.achieved_factor for t, report in probe.plant
               if t0 < t <= t1]
    ticks = round((s1 - s0) * 1e9 / round(1e9 / rate))
    return {
        'window_s': t1 - t0, 'simulated_s': s1 - s0, 'ticks': ticks,
        'per_tick_s': (t1 - t0) / ticks if ticks else math.nan,
        'factor': (s1 - s0) / (t1 - t0) if t1 > t0 else math.nan,
        'reported_factors': factors,
        'late_ticks': last.late, 'zero_torque_ticks': last.zero_torque,
        'resent_states': last.resent, 'fell': last.fallen, 'final_ticks': last.ticks,
        'cpu_s': {n: cpu1[n] - cpu0[n] for n in pids},
        'cpu_per_simulated_s': {n: (cpu1[n] - cpu0[n]) / (s1 - s0) if s1 > s0 else math.nan
                                for n in pids},
        'finished_seen': end_seen,
    }


def bench_whole_run(tmp, duration, pairs):
    """
    Item 4: `bringup --mode lockstep` as a whole process against `bike-lean simulate`.

    The same physics and control without ROS, run in turn (A B A B ..., `pairs` of each) so
    that a drift of the machine's speed reaches both alike; returns its row and the figures
    (the median wall times [s], the median of the pairs' ratios).
    """
    log(f'4. whole process: bringup --mode lockstep --duration {duration:g} against '
        f'simulate --controller lqr --duration {duration:g}, {pairs} pairs')
    graph_command = bringup_command('lockstep', duration)      # markers included
    walls = {'graph': [], 'simulate': []}
    for k in range(pairs):
        simulate = [sys.executable, '-m', 'bike_lean_ros', 'simulate', '--controller', 'lqr',
                    '--duration', f'{duration:g}', '--out', str(tmp / f'whole_{k}.csv')]
        for name, command in (('graph', graph_command), ('simulate', simulate)):
            began = time.monotonic()
            with open(tmp / f'whole_{name}.log', 'ab') as out:
                status = subprocess.run(command, stdout=out, stderr=subprocess.STDOUT,
                                        env=ros_env(), timeout=300).returncode
            if status != 0:
                raise BenchError(f'whole process: {name} exited {status}:\n'
                                 f'{tail(tmp / f"whole_{name}.log")}')
            walls[name].append(time.monotonic() - began)
    ratios = [g / s for g, s in zip(walls['graph'], walls['simulate'])]
    whole = {'duration': duration, 'walls_s': walls, 'ratio': float(np.median(ratios)),
             'graph_s': float(np.median(walls['graph'])),
             'simulate_s': float(np.median(walls['simulate']))}
    return row('4', f'whole process: `bringup --mode lockstep --duration {duration:g}`, wall '
               'time (median)', whole['graph_s'], 's', '`bike-lean simulate --controller lqr '
               f'--duration {duration:g}` (no ROS), the same', whole['simulate_s'],
               note=f'{pairs} pairs run in turn; median ratio of the pairs '
               f'{whole["ratio"]:.2f}; targets <= 2x and <= 2.0 s quiet'), whole


def bench_lockstep(tmp, sizes, rate):
    """Item 4: lockstep runs (one process on each executor, per-node) and the references."""
    rows = []
    whole_row, whole = bench_whole_run(tmp, sizes['lockstep'], sizes['whole_pairs'])
    rows.append(whole_row)
    floors = {kind: bench_round_trip(tmp, sizes['pings'], kind) for kind in names.EXECUTORS}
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
                        note=f'{run["ticks"]} ticks from the plant start (its log line) to '
                        f'its finished status at a probe; {run["resent_states"]} '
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
    rows += _start_and_stop_rows(runs['lockstep_events_one'], runs['lockstep_events_per_node'],
                                 bench_bare_start(tmp))
    raw = {'round_trips_s': {k: v[1] for k, v in floors.items()},
           'runs': {n: _strip(r) for n, r in runs.items()}, 'whole': whole}
    return rows, raw, long_run


def _start_and_stop_rows(one, per_node, bare_start):
    """Return the rows of a lockstep run's start-up and shut-down, one process and per node."""
    parts = [row('4', f'start-up, part {k + 1} of {len(run_log.STARTUP_PARTS)} (one process)',
                 one['startup_parts'][key], 's', 'the whole start-up', one['startup_s'],
                 note=f'{what}; from the log lines of the nodes')
             for k, (key, what) in enumerate(run_log.STARTUP_PARTS) if one['startup_parts']]
    return [
        row('4', "start-up: bringup start to the plant's first tick (one process)",
            one['startup_s'], 's', 'the same with a process per node', per_node['startup_s'],
            note="from the plant's log line 'started: publishing tick 0'; "
            f'target <= {STARTUP_TARGET:g} s'),
        row('4', "start-up: bringup start to the plant's first tick (one process), against "
            'the floor', one['startup_s'], 's', 'a bare rclpy process importing numpy, spawn '
            'to its node built (median of 3)', bare_start,
            note='what the libraries alone take on this machine in this run'), *parts,
        row('4', "shut-down: the plant's finished status to bringup's exit (one process)",
            one['shutdown_s'], 's', 'the same with a process per node',
            per_node['shutdown_s'], note="from the probe's arrival of the status that says "
            f"the last tick was answered to the process's exit; target <= "
            f'{SHUTDOWN_TARGET:g} s')]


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
                        note="simulated / wall time from the plant's start (its log line) to "
                        f'its finished status at a probe; the plant reported '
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
