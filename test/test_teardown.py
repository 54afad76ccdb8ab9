"""
The last of a process: rclpy's destroy and shutdown calls, bounded (runtime.teardown).

They hold the GIL and have no timeout; one that never returns (seen in Fast DDS: a node's
`destroy_when_not_in_use`, once in some hundreds of fleet stops) stops every Python thread.
faulthandler's watchdog, a thread of C, then prints the stacks and ends the process (1),
after everything the run gives: bringup's summary is out before its teardown.
"""

import subprocess
import sys
from types import SimpleNamespace

from bike_lean_ros.bringup import graph as bringup
from conftest import ROOT
import domains
import pytest

# A call that sleeps in C holding the GIL (ctypes.PyDLL does not release it), as the hang.
HANG = 'import ctypes; hang = lambda *args: ctypes.PyDLL(None).sleep(30)\n'

TEARDOWN = HANG + """
import sys, time
from bike_lean_ros.ros import runtime
print('before', flush=True)
with runtime.teardown(float(sys.argv[1])):
    if sys.argv[2] == 'hang':
        hang()
time.sleep(1.0)          # longer than the timeout: a watchdog left armed would fire here
print('after', flush=True)
"""


def teardown_run(seconds, what):
    return subprocess.run([sys.executable, '-c', TEARDOWN, str(seconds), what], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_a_teardown_that_never_returns_ends_the_process_with_every_threads_stack():
    result = teardown_run(0.5, 'hang')
    assert result.returncode == 1 and result.stdout == 'before\n', result
    assert 'Timeout (0:00:00.500000)!' in result.stderr, result.stderr
    assert 'in <lambda>' in result.stderr and 'in <module>' in result.stderr, result


def test_a_teardown_that_returns_leaves_no_watchdog_behind():
    result = teardown_run(0.5, 'quick')
    assert (result.returncode, result.stdout, result.stderr) == (0, 'before\nafter\n', '')


class Recorded:
    """A stand-in for a node, a child or the executor that writes down what is done to it."""

    def __init__(self, log, name, publishers=()):
        self.log, self.name, self.publishers = log, name, list(publishers)

    def destroy_publisher(self, publisher):
        self.publishers.remove(publisher)
        self.log.append(f'{self.name}: destroy {publisher}')

    def destroy_node(self):
        self.log.append(f'{self.name}: destroy_node')

    def shutdown(self):
        self.log.append(f'{self.name}: shutdown')


def test_a_stop_leaves_the_nodes_to_the_teardown_and_takes_only_their_publishers(monkeypatch):
    log = []
    g = bringup.Graph.__new__(bringup.Graph)
    g.args = SimpleNamespace(record=None)
    g.nodes = {'plant': Recorded(log, 'plant', ['clock', 'odom'])}
    g.children = {'markers': 'markers process', 'recorder': 'recorder process'}
    g.executor = Recorded(log, 'executor')
    g.monitor = SimpleNamespace(node=Recorded(log, 'monitor'))
    g.context = SimpleNamespace(try_shutdown=lambda: log.append('context: try_shutdown'))
    monkeypatch.setattr('bike_lean_ros.ros.runtime.flush', lambda nodes: log.append('flush'))
    monkeypatch.setattr(bringup.processes, 'signal_children',
                        lambda children: log.append(f'signal {sorted(children)}'))
    monkeypatch.setattr(bringup.processes, 'stop_children', lambda children, signalled=False:
                        log.append(f'stop {sorted(children)}'))
    g.stop()
    assert log == ['flush', "signal ['markers']", 'plant: destroy clock', 'plant: destroy odom',
                   "stop ['markers']", "stop ['markers', 'recorder']"]
    del log[:]
    g.teardown()
    assert log == ['plant: destroy_node', 'executor: shutdown', 'monitor: destroy_node',
                   'context: try_shutdown']


BRINGUP = HANG + """
import sys
import rclpy.node
from bike_lean_ros.ros import runtime
runtime.TEARDOWN_TIMEOUT = 1.0
rclpy.node.Node.destroy_node = hang
from bike_lean_ros.bringup import main
main.entry()
"""


@pytest.mark.graph
def test_bringup_says_its_summary_before_a_teardown_that_hangs_ends_it():
    result = subprocess.run(
        [sys.executable, '-c', BRINGUP, '--mode', 'lockstep', '--duration', '0.5',
         '--no-markers', '--quiet'], env=domains.ros_env(), cwd=ROOT, capture_output=True,
        text=True, timeout=240)
    assert result.returncode == 1, result
    assert result.stdout.startswith('bike_lean_ros run summary'), result
    assert 'simulated time           0.500 s' in result.stdout, result.stdout
    assert 'Timeout (0:00:01)!' in result.stderr and 'in teardown' in result.stderr, result
