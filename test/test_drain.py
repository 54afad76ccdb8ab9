"""The rule by which the recorder and the markers node end a drain (core/drain.py)."""

from bike_lean_ros.core.drain import Drain


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def drain(**kwargs):
    clock = FakeClock()
    return Drain(longest=10.0, quiet=0.3, settle=0.05, clock=clock, **kwargs), clock


def test_nothing_ends_before_a_stop_request():
    d, clock = drain()
    clock.now += 60
    assert not d.done(publishers_left=0)


def test_with_publishers_there_the_drain_waits_for_quiet():
    d, clock = drain()
    assert d.request()
    clock.now += 0.2
    d.took_message()
    clock.now += 0.29
    assert not d.done(publishers_left=3)
    clock.now += 0.02
    assert d.done(publishers_left=3)


def test_once_every_publisher_is_gone_it_ends_after_the_settle():
    d, clock = drain()
    assert d.request()
    d.took_message()
    clock.now += 0.04
    assert not d.done(publishers_left=0)
    clock.now += 0.02
    assert d.done(publishers_left=0)
    assert not d.done(publishers_left=1)    # a publisher left: quiet, not settle


def test_a_flood_ends_at_the_longest_drain():
    d, clock = drain()
    assert d.request()
    for _ in range(999):
        clock.now += 0.01
        d.took_message()
        assert not d.done(publishers_left=1)
    clock.now += 0.01
    d.took_message()
    assert d.done(publishers_left=1)      # 10 s after the request


def test_a_second_request_asks_to_stop_at_once():
    d, _ = drain()
    assert d.request()
    assert not d.request()
