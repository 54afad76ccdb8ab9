"""
How a run ends, and that its figures are its own.

Two graphs on one domain, the summary after Ctrl-C against the bag, the end of a replay.

Each test leases a ROS domain of its own (test/domains.py) and stops what it started by
process id (bag_util.Processes).
"""

import re
import signal
import time

from bag_util import bike_lean, bringup, graph_env, PERIOD_NS
# The fixture: each test's argument `processes` is it (F811 there).
from bag_util import processes  # noqa: F401
from bike_lean_ros.analysis import bags
import pytest

pytestmark = pytest.mark.graph
TIMEOUT = 120.0     # [s wall] for a graph to start, run a few seconds and stop, loaded
SUMMARY = re.compile(r'simulated time\s+(?P<time>[\d.]+) s .*; (?P<ticks>\d+) ticks, '
                     r'(?P<mode>\w+)\).*RMS over (?P<states>\d+) states to t = '
                     r'(?P<answered>[\d.]+) s', re.S)


def wait_until(condition, process, what, timeout=TIMEOUT):
    """Poll `condition` until true; fail if `process` ends first or the time runs out."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, f'{what}: the process ended ({process.returncode})' \
            f'\n{process.communicate()}'
        assert time.monotonic() < deadline, f'no {what} within {timeout} s'
        time.sleep(0.05)


def test_two_graphs_in_one_namespace_and_domain_both_stop_naming_both_ways_out(
        processes):  # noqa: F811
    env = graph_env()
    first, second = (processes.start(bringup('--mode', 'lockstep', '--duration', '600',
                                             '--no-markers'), env) for _ in range(2))
    line = (f'another graph runs in namespace / on ROS_DOMAIN_ID {env["ROS_DOMAIN_ID"]} (')
    for process in (first, second):
        out, err = process.communicate(timeout=TIMEOUT)
        assert process.returncode == 1, (out, err)
        assert line in err and 'bringup --namespace) or ROS_DOMAIN_ID' in err, err
        assert 'Traceback' not in err
        # No figure of a spoiled run is printed as if it were fine.
        assert out.startswith('bike_lean_ros run summary: no figures, the run is spoiled')
        assert 'yaw-rate error' not in out and 'peak torques' not in out


@pytest.mark.parametrize('mode', ['lockstep', 'paced'])
def test_the_summary_after_ctrl_c_is_the_last_tick_stepped_and_the_bags(
        processes, tmp_path, mode):  # noqa: F811
    bag = tmp_path / 'bag'
    graph = processes.start(bringup('--mode', mode, '--duration', '600', '--record', str(bag),
                                    '--no-markers'), graph_env())
    # A few simulated seconds written: the recorder's file grows as the run goes.
    wait_until(lambda: sum(f.stat().st_size for f in bag.glob('*.mcap')) > 200_000, graph,
               'a growing bag')
    graph.send_signal(signal.SIGINT)
    out, err = graph.communicate(timeout=TIMEOUT)
    assert graph.returncode == 0, (out, err)
    summary = SUMMARY.search(out)
    assert summary, out
    ticks, end = int(summary['ticks']), round(float(summary['time']) * 1e9)
    # One tick everywhere in it: the plant's last, the controller's answer to it.
    assert summary['mode'] == mode and ticks > 200
    assert end == ticks * PERIOD_NS
    assert int(summary['states']) == ticks + 1
    assert round(float(summary['answered']) * 1e9) == end
    assert 'recorded ticks lost       none' in out
    # The bag ends on that tick: every per-tick topic, ticks 0 .. last, the last answered.
    recording = bags.read(bag)
    for name in ('clock', 'joint_states', 'odom', 'torque_cmd'):
        stamps = [t for t, _ in recording.messages[name]]
        assert len(stamps) == ticks + 1 and stamps[-1] == end, name


def test_replay_ends_the_run_it_drives_and_without_a_graph_gives_up(
        processes, tmp_path):  # noqa: F811
    recorded = tmp_path / 'recorded'
    env = graph_env()
    first = processes.start(bringup('--mode', 'lockstep', '--duration', '2', '--record',
                                    str(recorded), '--no-markers'), env)
    first.communicate(timeout=TIMEOUT)
    assert first.returncode == 0
    last_reference = max(bags.nanoseconds(m.header.stamp)
                         for _, m in bags.read(recorded).messages['reference'])
    # No --duration: the graph runs until the replay ends it, on the bag's last reference.
    graph = processes.start(bringup('--mode', 'lockstep', '--no-reference', '--no-markers'),
                            env)
    replay = processes.start(bike_lean('replay', str(recorded)), env)
    out, err = replay.communicate(timeout=TIMEOUT)
    assert replay.returncode == 0, err
    assert f'the run ends with the replay, at t = {last_reference * 1e-9:.3f} s' in err
    assert f'sent the last message (t = {last_reference * 1e-9:.3f} s)' in err
    out, err = graph.communicate(timeout=TIMEOUT)
    assert graph.returncode == 0, err
    summary = SUMMARY.search(out)
    assert summary and round(float(summary['time']) * 1e9) == last_reference, out
    assert round(float(summary['answered']) * 1e9) == last_reference
    # Nobody there: one line saying what it waited for, exit 1.
    alone = processes.start(bike_lean('replay', str(recorded), '--timeout', '1'), env)
    out, err = alone.communicate(timeout=TIMEOUT)
    assert alone.returncode == 1
    assert [line for line in err.splitlines() if 'INFO' not in line] == [
        f'bike-lean: error: replay: no graph after 1 s: waited for 1 subscriber(s) of '
        f'reference, speed_ref, yaw_rate_ref in namespace / on ROS_DOMAIN_ID '
        f'{env["ROS_DOMAIN_ID"]}']
