"""The 10-minute realtime soak (random seeded cmd_vel references, memory every 10 s)."""

import math
import pathlib
import random
import time

from bike_lean_ros.analysis import bags
from bike_lean_ros.bench.common import BenchError, log, row, SOAK_DURATION, SOAK_INTERVAL, \
    SOAK_SAMPLE, SOAK_SEED, SOAK_SPEEDS, SOAK_YAW_RATES
from bike_lean_ros.bench.processes import alive, bringup_command, node_pids, Probe, rss_mb, \
    start, stop, tail
from bike_lean_ros.control import config
from bike_lean_ros.core import paths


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
    return {'died': sorted(died), 'status': process.returncode, 'commands': commands,
            'nodes': sorted(pids), 'bag': _bag_figures(bag_path),
            'samples': samples, 'growth_percent': _growth(samples, pids),
            'error_lines': _error_lines(tmp / 'soak.log'),
            'fell_at': fallen[0] if fallen else None,
            'simulated': probe.arrivals[-1][1] * 1e-9 if probe.arrivals else 0.0}


def _error_lines(log_path):
    """Count the lines of a log that report an error or a traceback."""
    text = pathlib.Path(log_path).read_text(errors='replace')
    return sum(1 for line in text.splitlines() if any(
        mark in line for mark in ('Traceback', '[ERROR]', 'error:')))


def _growth(samples, pids):
    """Growth [%] of each process's RSS from the first sample to the last."""
    if len(samples) < 2:
        return {}
    return {name: 100.0 * (samples[-1][name] - samples[0][name]) / samples[0][name]
            for name in pids}


def _bag_figures(bag_path):
    """Messages, ticks, missing ticks and cmd_vel count of the soak's bag."""
    try:
        recording = bags.read(bag_path)
        rate = config.load(paths.config_file('controller.yaml'))['rate']
        missing = bags.gaps(recording, round(1e9 / rate))
        return {'messages': sum(recording.count(t) for t in recording.messages),
                'ticks': recording.count('joint_states'),
                'missing': sum(len(m) for m in missing.values()),
                'cmd_vel': recording.count('cmd_vel')}
    except bags.BagError as error:
        return {'error': str(error)}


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
            'limit', 10.0, note=per_node),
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
