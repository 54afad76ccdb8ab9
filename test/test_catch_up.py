"""The end of a recorded run: bringup waits for the recorder (Graph.catch_up), without ROS."""

from types import SimpleNamespace

from bike_lean_ros.bringup import graph as bringup
import pytest


class FakeTime:
    """time.monotonic, advanced by the fake executor's spins."""

    def __init__(self):
        self.now = 0.0

    def monotonic(self):
        return self.now


class FakeExecutor:
    """Spins advance the clock; the recorder's progress comes at `progress` {wall: stamp}."""

    def __init__(self, clock, monitor, progress):
        self.clock, self.monitor, self.progress = clock, monitor, progress
        self.removed, self.spins = [], 0

    def remove_node(self, node):
        self.removed.append(node)

    def spin_once(self, timeout_sec):
        self.spins += 1
        self.clock.now += timeout_sec
        for wall, stamp in self.progress.items():
            if self.clock.now >= wall:
                self.monitor.recorded = max(self.monitor.recorded, stamp)


def graph(monkeypatch, progress, record=True, recorder_alive=True, last=5_000_000_000):
    clock = FakeTime()
    monkeypatch.setattr(bringup, 'time', clock)
    g = bringup.Graph.__new__(bringup.Graph)
    g.args = SimpleNamespace(record='bag' if record else None)
    g.monitor = SimpleNamespace(recorded=-1, plant=SimpleNamespace(stamp=0))
    g.nodes = {'plant': SimpleNamespace(ticker=SimpleNamespace(stamp_ns=last)),
               'controller': object()}
    g.executor = FakeExecutor(clock, g.monitor, progress)
    g.children = {'recorder': SimpleNamespace(poll=lambda: None if recorder_alive else 0)}
    return g, clock


def test_it_waits_until_the_recorder_has_the_plants_last_tick_with_the_nodes_out(monkeypatch):
    g, clock = graph(monkeypatch, {1.0: 4_000_000_000, 2.5: 5_000_000_000})
    g.catch_up()
    assert clock.now == pytest.approx(2.5, abs=0.06)            # a spin's 50 ms at most
    assert g.executor.removed == list(g.nodes.values())     # no tick while it waits


def test_a_recorder_that_does_not_catch_up_is_waited_for_catch_up_seconds(monkeypatch):
    g, clock = graph(monkeypatch, {1.0: 4_000_000_000})
    g.catch_up()
    assert clock.now == pytest.approx(bringup.CATCH_UP, abs=0.06)


def test_no_wait_when_caught_up_when_not_recording_or_when_the_recorder_is_gone(monkeypatch):
    g, clock = graph(monkeypatch, {0.0: 5_000_000_000})
    g.monitor.recorded = 5_000_000_000
    g.catch_up()
    assert g.executor.spins == 0
    for kwargs in ({'record': False}, {'recorder_alive': False}):
        g, clock = graph(monkeypatch, {}, **kwargs)
        g.catch_up()
        assert g.executor.spins == 0 and clock.now == 0.0, kwargs
