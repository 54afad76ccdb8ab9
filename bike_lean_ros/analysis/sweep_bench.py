"""
The sweep's benchmark: runs per second on 1 and 2 workers beside the bare ROS-free loop.

    python -m bike_lean_ros.analysis.sweep_bench [--points 24] [--duration 4]

(`benchmarks/sweep` runs it in the project's .venv.) Every figure is measured in the same
run: the bare loop (`sim.closed_loop` of the same points in this process, the model and
the controller built once, before and after the cluster rows, the mean of the two), then
a LocalCluster of 1 and of 2 one-thread worker processes, each warmed up first (numba's
kernels loaded and the controller designed in every worker: a cost of a cluster's start,
reported as such, not of a run). A cluster row's wall time is from submitting the points
to the last row back. Overhead per run = (workers x wall / points) - the bare run time:
what a run costs on a worker beyond the loop itself (scheduling, pickling, the parameter
set and the model built per point). Target of issue 13: 2 workers >= 1.7x 1 worker.
"""

import argparse
import statistics
import sys
import time

from bike_lean_ros import blas, paths

TARGET_SPEEDUP = 1.7


def _points(count):
    from bike_lean_ros.analysis import sweep
    # Upright runs of one cost: the paper's gains over speeds where they hold (5..9 m/s).
    return [sweep.Point(5.0 + 4.0 * k / max(count - 1, 1), 7.0, 'lqr', 'turn', 0.2)
            for k in range(count)]


def _context(duration):
    from bike_lean_ros.control import config
    from bike_lean_ros.model.parameters import BicycleParameters
    parameters = BicycleParameters.from_yaml(paths.config_file('bicycle.yaml'))
    settings = config.load(paths.config_file('controller.yaml'))
    return {'id': 'bench', 'parameters': dict(parameters.values), 'settings': settings,
            'scenarios': {'turn': None}, 'duration': duration}


def bare(points, context):
    """Return the wall time [s] of each point's `sim.closed_loop` here (models built once)."""
    from bike_lean_ros import sim
    from bike_lean_ros.analysis import sweep
    from bike_lean_ros.model.bicycle import Bicycle
    from bike_lean_ros.model.parameters import BicycleParameters
    model = Bicycle(BicycleParameters(context['parameters']))
    controller = sweep._controller(context, points[0])
    radius = context['parameters']['rR']
    rate = context['settings']['rate']
    sim.closed_loop(model, controller, sweep.scenario_of(points[0], None, radius, 0.1), rate)
    times = []
    for point in points:
        play = sweep.scenario_of(point, None, radius, context['duration'])
        started = time.perf_counter()
        run = sim.closed_loop(model, controller, play, rate, keep_rows=False)
        times.append(time.perf_counter() - started)
        assert not run.fallen, point
    return times


def _warm(context):
    from bike_lean_ros.analysis import sweep
    point = sweep.Point(7.0, 7.0, 'lqr', 'turn', 0.2)
    return sweep.run_point(point, dict(context, duration=0.1))['error']


def on_cluster(points, context, workers):
    """Return (start-up [s], wall [s] of the points, rows) on a LocalCluster of `workers`."""
    from bike_lean_ros.analysis import sweep
    started = time.perf_counter()
    client, cluster = sweep.connect(workers)
    try:
        client.wait_for_workers(workers)
        warm = client.run(_warm, context)
        assert not any(warm.values()), warm
        startup = time.perf_counter() - started
        shared = client.scatter(context, broadcast=True, hash=False)
        started = time.perf_counter()
        futures = client.map(sweep.run_point, points, context=shared, pure=False)
        rows = client.gather(futures)
        wall = time.perf_counter() - started
    finally:
        sweep.close(client, cluster)
    assert all(r['error'] == '' and r['upright'] == 1 for r in rows)
    return startup, wall, rows


def measure(count=24, duration=4.0):
    """Run the benchmark; return its Markdown table (a string)."""
    import os
    points = _points(count)
    context = _context(duration)
    before = bare(points, context)
    clusters = {n: on_cluster(points, context, n) for n in (1, 2)}
    after = bare(points, context)
    run = statistics.mean(before + after)
    one, two = clusters[1][1], clusters[2][1]
    lines = [
        f'sweep benchmark: {count} points of {duration:g} s simulated (the turn, lqr at '
        f'5..9 m/s), {os.cpu_count()} cores, load average '
        f'{", ".join(f"{v:.2f}" for v in os.getloadavg())} at the end',
        '',
        '| measured | value | reference (same run) | ratio |',
        '| --- | --- | --- | --- |',
        f'| bare ROS-free loop (`sim.closed_loop`, this process), per run | {run:.4f} s '
        f'({1 / run:.2f} runs/s) | before {statistics.mean(before):.4f} s, after '
        f'{statistics.mean(after):.4f} s | |',
    ]
    for n, (startup, wall, rows) in clusters.items():
        inside = statistics.mean(r['run_time [s]'] for r in rows)
        overhead = n * wall / count - run
        lines.append(f'| LocalCluster, {n} worker{"s" if n > 1 else ""}: runs/s | '
                     f'{count / wall:.2f} runs/s ({wall:.2f} s) | bare loop {1 / run:.2f} '
                     f'runs/s | {(count / wall) * run:.2f}x |')
        lines.append(f'| {n} worker{"s" if n > 1 else ""}: overhead per run (worker time '
                     f'per run - bare run) | {1000 * overhead:.1f} ms | bare run '
                     f'{1000 * run:.1f} ms | {overhead / run:.3f} |')
        lines.append(f'| {n} worker{"s" if n > 1 else ""}: run_point on the worker, per '
                     f'run; cluster start-up (warm-up included) | {1000 * inside:.1f} ms; '
                     f'{startup:.2f} s | | |')
    speedup = one / two
    met = 'met' if speedup >= TARGET_SPEEDUP else 'NOT met'
    lines += ['', f'- target: 2 workers >= {TARGET_SPEEDUP}x 1 worker: {speedup:.2f}x ({met})']
    return '\n'.join(lines) + '\n'


def main(argv=None):
    """Entry point: print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--points', type=int, default=24, help='points per row (default 24)')
    parser.add_argument('--duration', type=float, default=4.0,
                        help='simulated seconds a run (default 4)')
    args = parser.parse_args(argv)
    if not (2 <= args.points <= 1000 and 0.1 <= args.duration <= 60):
        parser.error('--points in [2, 1000], --duration in [0.1, 60] s')
    print(measure(args.points, args.duration), end='')
    return 0


if __name__ == '__main__':
    blas.single_threaded()
    sys.exit(main())
