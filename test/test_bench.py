"""
Smoke test of bike-lean bench: every item at tiny sizes, no timing thresholds.

Items 1-3 and 7 run through the functions of bench/; the table must have every row, and
every figure must be positive and finite (ratios too, where a reference exists). The graph
items 4-6 run their bringup runs and bare rclpy references for a fraction of a second each,
in a ROS domain of their own, and leave no process behind.
"""

import math
import os
import subprocess

from bike_lean_ros import cli
from bike_lean_ros.bench import common, graph, micro, report, run_log
from bike_lean_ros.model.bicycle import Bicycle
import domains
import pytest

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
SIZES = {'calls': 20, 'repeats': 1, 'schedule': True, 'paper_duration': 0.2,
         'free_duration': 0.2}
GRID = {'rates': (100.0, 200.0), 'durations': (0.1, 0.2)}


def test_ros_free_items_give_every_row_with_positive_finite_figures(tmp_path, derived):
    model, settings, parameters = common.setup()
    rows, raw = report.ros_free_rows(model, settings, parameters, SIZES, GRID)

    items = [r.item for r in rows]
    points = micro.growth_points(GRID)
    assert points == [(100.0, 0.1), (100.0, 0.2), (200.0, 0.1), (200.0, 0.2)]
    assert items == ['1'] * 2 + ['2'] * 4 + ['3'] + ['7'] * len(points)
    text = report.table(rows)
    lines = text.splitlines()
    assert len(lines) == 2 + len(rows)
    for r, line in zip(rows, lines[2:]):
        assert line.startswith(f'| {r.item} | {r.label} | {report.fmt(r.value)} |')
        assert math.isfinite(r.value) and r.value > 0, r
        assert math.isfinite(r.reference_value) and r.reference_value > 0, r
        assert math.isfinite(r.ratio) and r.ratio > 0, r
    for (rate, duration), measured in zip(points, raw['growth']):
        assert (measured['rate'], measured['duration']) == (rate, duration)
        assert measured['ticks'] == round(rate * duration)
        assert not measured['fallen']

    png = tmp_path / 'growth.png'
    micro.plot_growth(raw['growth'], png, title='smoke test')
    assert png.read_bytes().startswith(PNG_MAGIC)


def test_cli_startup_row_times_help_against_importing_rclpy():
    rows = report.bench_cli_startup(repeats=1)
    assert [r.item for r in rows] == ['8']
    r, = rows
    assert 'bike-lean --help' in r.label and 'import rclpy' in r.reference
    assert math.isfinite(r.value) and r.value > 0
    assert math.isfinite(r.ratio) and r.ratio > 0


def test_lambdified_reference_evaluates_the_same_terms(derived):
    model, _, _ = common.setup()
    reference, derive_seconds, lambdify_seconds = micro.lambdified_terms()
    state = micro.sample_state(model)
    python_model = Bicycle(model.parameters, compiled=False)
    ours = python_model.state_derivative(state, (1.0, 0.5))
    theirs = Bicycle(model.parameters, compiled=False, terms=reference).state_derivative(
        state, (1.0, 0.5))
    assert max(abs(ours - theirs)) <= 1e-12 * max(abs(ours))
    assert derive_seconds > 0 and lambdify_seconds > 0
    # The terms are the model's own, not a module global: ours are unchanged.
    assert python_model.terms is not reference
    # The compiled call (what the benchmark times as ours) evaluates the same equations.
    compiled = model.state_derivative(state, (1.0, 0.5))
    assert max(abs(compiled - ours)) <= 1e-12 * max(abs(ours))


def test_bench_subcommand_takes_its_options():
    args = cli.build_parser().parse_args(['bench', '--quick', '--out', 'x', '--soak',
                                          '--graph-seconds', '2.5'])
    assert cli.resolve(args) is report.cmd_bench
    assert (args.quick, args.out, args.soak, args.graph_seconds) == (True, 'x', True, 2.5)
    args = cli.build_parser().parse_args(['bench'])
    assert (args.quick, args.out, args.soak, args.graph_seconds) == (False, None, False, None)


# Short, but long enough (a few seconds of wall time) for the probe's diagnostics
# subscription to be matched while the run lasts: a lockstep tick takes about 2 ms.
GRAPH_SIZES = {'pings': 20, 'lockstep': 3.0, 'lockstep_long': 4.0, 'paced': 1.5,
               'realtime': 2.0, 'ticker': 0.3, 'per_node': 2.0, 'whole_pairs': 1}


def _children():
    out = subprocess.run(['ps', '-o', 'pid=,args=', '--ppid', str(os.getpid())],
                         capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if 'ps -o' not in line]


@pytest.mark.graph
@pytest.mark.slow
def test_graph_items_give_every_row_and_leave_no_process(tmp_path, monkeypatch):
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domains.of_this_test()))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    model, settings, parameters = common.setup()
    try:
        rows, raw = graph.ros_rows(tmp_path, GRAPH_SIZES, model, settings, parameters)
    finally:
        left = _children()
    assert not left, left
    labels = [r.label for r in rows]
    assert [r.item for r in rows] == ['4'] * 15 + ['5'] * 8 + ['6'] * 7, labels
    for r in rows:
        assert math.isfinite(r.value) and r.value >= 0, r
    # Every run reached its end, upright, on every tick asked for.
    runs = dict(raw['lockstep']['runs'], **raw['timing']['runs'],
                paced_per_node=raw['resources']['per_node'])
    assert sorted(runs) == sorted([
        'lockstep_events_one', 'lockstep_events_one_long', 'lockstep_single_one',
        'lockstep_events_per_node', 'paced', 'paced_busy', 'realtime', 'paced_per_node'])
    for name, run in runs.items():
        assert run['final_ticks'] == round(run['duration'] * settings['rate']), name
        assert not run['fell'], name
        # Lockstep and paced never apply zero torque; realtime does for a late command (a
        # loaded machine: the bench reports how many), and counts them.
        if run['mode'] == 'realtime':
            assert 0 <= run['zero_torque_ticks'] < run['final_ticks'] / 2, run
        else:
            assert run['zero_torque_ticks'] == 0, name
        assert run['ticks'] > 0 and run['per_tick_s'] > 0 and run['startup_s'] > 0, name
        assert run['rss_mb']['bringup'] > 0, name
        # A one-process start-up's parts, from the nodes' log lines, add up to it.
        parts = run['startup_parts']
        if run['processes'] != ['bringup']:
            assert parts == {}, name
            continue
        assert sorted(parts) == sorted(key for key, _ in run_log.STARTUP_PARTS), name
        assert all(v > 0 for v in parts.values()), parts
        assert sum(parts.values()) == pytest.approx(run['startup_s'], abs=1e-6), name
    assert runs['paced_busy']['busy'] == common.BUSY
    assert set(runs['paced_per_node']['rss_mb']) == {'bringup', 'plant', 'controller',
                                                     'reference'}
    for kind in ('events', 'single'):
        assert len(raw['lockstep']['round_trips_s'][kind]) == GRAPH_SIZES['pings']
    lines = report.target_lines(raw)
    assert len(lines) == 16, lines
    whole = raw['lockstep']['whole']
    assert len(whole['walls_s']['graph']) == len(whole['walls_s']['simulate']) == 1
    assert whole['ratio'] == whole['walls_s']['graph'][0] / whole['walls_s']['simulate'][0]
    assert all(x.endswith(' (met)') or x.endswith(' (NOT met)') for x in lines), lines


def test_target_lines_say_met_or_not_met_by_the_figure_and_its_limit():
    # Figures on both sides of each limit: which lines are met is known beforehand.
    def raw(good):
        one = {'per_tick_s': 1.5e-3 if good else 2.5e-3, 'duration': 10.0,
               'wall_total_s': 1.0 if good else 4.0, 'startup_s': 0.5 if good else 2.0,
               'shutdown_s': 0.2 if good else 0.4}
        paced = {'fell': not good, 'zero_torque_ticks': 0 if good else 3,
                 'rss_mb': {'bringup': 200.0 if good else 400.0}}
        realtime = {'ticks_at_probe': {'late_percent': 0.1 if good else 1.0,
                                       'jitter_p99': 0.5e-3 if good else 2e-3},
                    'duration': 60.0, 'factor': 0.997 if good else 1.006}
        whole = {'ratio': 1.5 if good else 2.5, 'graph_s': 1.8 if good else 2.2}
        return {'lockstep': {'runs': {'lockstep_events_one': one,
                                      'lockstep_events_one_long': one},
                             'round_trips_s': {'events': [1e-3] * 3}, 'whole': whole},
                'timing': {'runs': {'paced': paced, 'paced_busy': paced,
                                    'realtime': realtime},
                           'ticker': {'late_percent': 0.1 if good else 0.8}}}
    good, bad = report.target_lines(raw(True)), report.target_lines(raw(False))
    assert len(good) == len(bad) == 16
    assert all(line.endswith(' (met)') for line in good), good
    assert all(line.endswith(' (NOT met)') for line in bad), bad
    assert '- target lockstep tick <= 2x the bare EventsExecutor round trip: 1.5 x (met)' \
        in good, good


def test_arrival_statistics_count_late_ticks_and_jitter():
    period = 0.005
    stamps = [i * 5_000_000 for i in range(5)]
    times = [0.0, 0.005, 0.0101, 0.0185, 0.0235]   # one gap of 8.4 ms: late
    stats = graph.arrival_statistics(list(zip(times, stamps)), period)
    assert stats['intervals'] == 4
    assert stats['late_percent'] == 25.0
    assert stats['stamp_gaps'] == 0
    assert math.isclose(stats['max_gap'], 0.0084)
    assert 0 < stats['jitter_p50'] < stats['jitter_p99'] <= 0.0034 + 1e-12
