"""
The sweep's benchmark: runs per second on 1 and 2 workers beside the bare ROS-free loop.

    python -m bike_lean_ros.analysis.sweep_bench [--points 16] [--duration 4] [--rounds 3]

(`benchmarks/sweep` runs it in the project's .venv.) Every figure is measured in the same
run, in rounds: each round times the bare loop (`sim.closed_loop` of the same points in
this process, the model and the controller built once), a LocalCluster of 1 and of 2
one-thread worker processes, and the bare loop in 2 plain processes at once (what the
machine itself gives 2 processes at the time: on a loaded machine less than 2x); the best
round of each counts. The clusters are started and warmed up before the rounds (numba's
kernels loaded and the controller designed in every worker: a cost of a cluster's start,
reported as such, not of a run). A cluster row's wall time is from submitting the points
to the last row back. Overhead per run = (workers x wall / points) - the bare run time:
what a run costs on a worker beyond the loop itself (scheduling, pickling, the parameter
set and the model built per point). The target: 2 workers >= 1.7x 1 worker.
"""

import argparse
import statistics
import sys
import time

from bike_lean_ros.core import blas, paths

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
    controller = sweep.controller_of(context, points[0])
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


def _bare_share(points, context):
    return sum(bare(points, context))


def _batch(client, shared, points):
    """Return (wall [s], rows) of the points on a client, submitted at once."""
    from bike_lean_ros.analysis import sweep
    started = time.perf_counter()
    rows = client.gather(client.map(sweep.run_point, points, context=shared, pure=False))
    wall = time.perf_counter() - started
    assert all(r['error'] == '' and r['upright'] == 1 for r in rows)
    return wall, rows


def _warm(context):
    from bike_lean_ros.analysis import sweep
    point = sweep.Point(7.0, 7.0, 'lqr', 'turn', 0.2)
    return sweep.run_point(point, dict(context, duration=0.1))['error']


def _start(context, clusters):
    """
    Start and warm up a LocalCluster of 1 and of 2 workers; return their start-ups [s].

    Each goes into `clusters` (n -> client, cluster, the context scattered) as soon as it
    is started, so that the caller closes it whatever happens next.
    """
    from bike_lean_ros.analysis import sweep
    startup = {}
    for n in (1, 2):
        started = time.perf_counter()
        client, cluster = sweep.connect(n)
        clusters[n] = (client, cluster, None)
        client.wait_for_workers(n)
        warm = client.run(_warm, context)
        assert not any(warm.values()), warm
        clusters[n] = (client, cluster, client.scatter(context, broadcast=True, hash=False))
        startup[n] = time.perf_counter() - started
    return startup


def _rounds(points, context, clusters, rounds):
    """Return every configuration's results of each round: walls [s] (and rows)."""
    import multiprocessing
    shares = [points[k::2] for k in range(2)]
    with multiprocessing.get_context('spawn').Pool(2) as pool:
        pool.starmap(_bare_share, [(share[:1], context) for share in shares])  # warm up
        results = {'bare': [], 1: [], 2: [], 'plain': []}
        for _ in range(rounds):
            results['bare'].append(sum(bare(points, context)))
            for n in (1, 2):
                results[n].append(_batch(clusters[n][0], clusters[n][2], points))
            started = time.perf_counter()
            pool.starmap(_bare_share, [(share, context) for share in shares])
            results['plain'].append(time.perf_counter() - started)
    return results


def measure(count=16, duration=4.0, rounds=3, figures=None):
    """
    Run the benchmark; return its Markdown table (a string).

    Each round measures every configuration once, one after the other (the bare loop here,
    1 worker, 2 workers, 2 plain processes); the best of the rounds counts: on a shared
    machine the load changes by the minute, and the best round is the least disturbed one.
    `figures`, a dict, gets the figures by name (the bench's rows read them).
    """
    from bike_lean_ros.analysis import sweep
    points = _points(count)
    context = _context(duration)
    bare(points[:1], context)
    clusters = {}
    try:
        startup = _start(context, clusters)
        results = _rounds(points, context, clusters, rounds)
    finally:
        for client, cluster, _ in clusters.values():
            sweep.close(client, cluster)
    return _table(results, startup, count, duration, rounds, figures)


def _table(results, startup, count, duration, rounds, figures):
    """Return the Markdown table of the results (and fill `figures`), each beside its reference."""
    import os
    run = min(results['bare']) / count
    plain = min(results['plain'])
    lines = [
        f'sweep benchmark: {count} points of {duration:g} s simulated (the turn, lqr at '
        f'5..9 m/s), best of {rounds} rounds, {os.cpu_count()} cores, load average '
        f'{", ".join(f"{v:.2f}" for v in os.getloadavg())} at the end',
        '',
        '| measured | value | reference (same run) | ratio |',
        '| --- | --- | --- | --- |',
        f'| bare ROS-free loop (`sim.closed_loop`, this process), per run | {run:.4f} s '
        f'({1 / run:.2f} runs/s) | rounds: '
        f'{", ".join(f"{t / count:.4f}" for t in results["bare"])} s | |',
    ]
    walls = {}
    for n in (1, 2):
        wall, rows = min(results[n], key=lambda result: result[0])
        walls[n] = wall
        inside = statistics.mean(r['run_time [s]'] for r in rows)
        overhead = n * wall / count - run
        plural = 's' if n > 1 else ''
        lines.append(f'| LocalCluster, {n} worker{plural}: runs/s | {count / wall:.2f} runs/s '
                     f'({wall:.2f} s) | bare loop {1 / run:.2f} runs/s | '
                     f'{(count / wall) * run:.2f}x |')
        lines.append(f'| {n} worker{plural}: overhead per run (worker time per run - bare '
                     f'run) | {1000 * overhead:.1f} ms | bare run {1000 * run:.1f} ms | '
                     f'{overhead / run:.3f} |')
        lines.append(f'| {n} worker{plural}: run_point on the worker, per run; cluster '
                     f'start-up (warm-up included) | {1000 * inside:.1f} ms; '
                     f'{startup[n]:.2f} s | | |')
    lines.append(f'| the machine now: the bare loop in 2 plain processes at once | '
                 f'{count / plain:.2f} runs/s ({plain:.2f} s) | bare loop, 1 process '
                 f'{1 / run:.2f} runs/s | {(count / plain) * run:.2f}x |')
    speedup = walls[1] / walls[2]
    if figures is not None:
        figures.update(bare_run_s=run, runs_per_s={n: count / walls[n] for n in walls},
                       overhead_s={n: n * walls[n] / count - run for n in walls},
                       plain_x=(count / plain) * run)
    met = 'met' if speedup >= TARGET_SPEEDUP else 'NOT met'
    lines += ['', f'- target: 2 workers >= {TARGET_SPEEDUP}x 1 worker: {speedup:.2f}x ({met}); '
              f'the machine itself gave 2 plain processes {(count / plain) * run:.2f}x one '
              'in this run (2 workers can do no better than that)']
    return '\n'.join(lines) + '\n'


def main(argv=None):
    """Entry point: print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--points', type=int, default=16, help='points per row (default 16)')
    parser.add_argument('--duration', type=float, default=4.0,
                        help='simulated seconds a run (default 4)')
    parser.add_argument('--rounds', type=int, default=3, help='rounds (default 3)')
    args = parser.parse_args(argv)
    if not (2 <= args.points <= 1000 and 0.1 <= args.duration <= 60 and 1 <= args.rounds <= 20):
        parser.error('--points in [2, 1000], --duration in [0.1, 60] s, --rounds in [1, 20]')
    print(measure(args.points, args.duration, args.rounds), end='')
    return 0


if __name__ == '__main__':
    blas.single_threaded()
    sys.exit(main())
