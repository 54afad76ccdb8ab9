"""The time rules of the graph (sim/ticker.py), each without ROS and with a fake clock."""

from bike_lean_ros.sim.ticker import Do, Phase, Ticker
import pytest

RATE = 200.0
PERIOD_NS = 5_000_000
TORQUES = (1.0, -2.0)


class FakeClock:
    """Wall time that moves only when the test says so."""

    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now

    def advance(self, seconds):
        self.now += seconds


def started(mode, **options):
    clock = FakeClock()
    ticker = Ticker(mode, RATE, clock=clock, **options)
    assert ticker.open_gate().do is Do.PUBLISH
    return ticker, clock


def answer(ticker, torques=TORQUES):
    """Answer the current tick as a controller would."""
    return ticker.on_command(ticker.stamp_ns, torques)


def test_time_holds_at_zero_until_the_gate_opens_and_tick_0_goes_out_once():
    clock = FakeClock()
    ticker = Ticker('lockstep', RATE, clock=clock)
    assert ticker.phase() is Phase.WAITING
    assert ticker.on_command(0, TORQUES).do is Do.NOTHING    # nothing was published yet
    assert ticker.counts.ignored == 1 and ticker.tick == 0
    clock.advance(0.25)
    assert ticker.open_gate().do is Do.PUBLISH
    assert ticker.open_gate().do is Do.NOTHING
    assert ticker.startup_seconds() == pytest.approx(0.25)
    assert ticker.phase() is Phase.RUNNING


def test_the_start_gives_up_after_start_timeout_and_never_with_0():
    clock = FakeClock()
    patient, impatient = (Ticker('lockstep', RATE, start_timeout=t, clock=clock)
                          for t in (0.0, 5.0))
    clock.advance(4.9)
    assert not impatient.gave_up()
    clock.advance(0.2)
    assert impatient.gave_up() and not patient.gave_up()
    impatient.open_gate()
    assert not impatient.gave_up()


def test_lockstep_steps_only_on_the_command_of_the_current_tick():
    ticker, clock = started('lockstep')
    assert ticker.wall_tick().do is Do.NOTHING          # no wall clock in lockstep
    assert ticker.on_command(PERIOD_NS, TORQUES).do is Do.NOTHING   # a tick ahead
    decision = answer(ticker)
    assert decision.do is Do.STEP and decision.torques == TORQUES
    assert ticker.tick == 1 and ticker.stamp_ns == PERIOD_NS
    assert ticker.on_command(0, TORQUES).do is Do.NOTHING  # the old tick, again
    assert ticker.counts.ignored == 2 and ticker.tick == 1
    assert answer(ticker, (3.0, 4.0)).torques == (3.0, 4.0)
    assert ticker.applied == (3.0, 4.0)


def test_paced_never_steps_before_the_ticks_wall_time():
    ticker, clock = started('paced')
    assert answer(ticker).do is Do.NOTHING               # answered, but not yet due
    assert ticker.tick == 0
    assert ticker.wall_tick().do is Do.STEP               # its wall time: it steps
    assert ticker.counts.late == 0


def test_paced_waits_for_a_late_command_and_never_applies_zero_torque():
    ticker, clock = started('paced')
    for _ in range(3):                                     # the controller is slow
        assert ticker.wall_tick().do is Do.NOTHING
    assert ticker.counts.late == 1                          # one late tick, counted once
    decision = answer(ticker)                              # it came: step at once
    assert decision.do is Do.STEP and decision.torques == TORQUES
    assert ticker.counts.zero_torque == 0 and ticker.tick == 1
    assert answer(ticker).do is Do.NOTHING                 # the next one waits again


def test_realtime_applies_zero_torque_after_watchdog_ticks_and_counts_it():
    ticker, clock = started('realtime', watchdog_ticks=3)
    assert ticker.wall_tick().do is Do.NOTHING              # the first step waits for it
    answer(ticker)
    steps = [ticker.wall_tick() for _ in range(5)]         # the controller went silent
    assert [s.torques for s in steps] == [TORQUES] * 3 + [(0.0, 0.0)] * 2
    assert ticker.counts.zero_torque == 2
    assert ticker.phase() is Phase.STALE
    answer(ticker, (5.0, 6.0))                             # it is back
    assert ticker.wall_tick().torques == (5.0, 6.0)
    assert ticker.phase() is Phase.RUNNING


def test_realtime_takes_a_late_answer_but_not_an_older_or_future_one():
    ticker, clock = started('realtime')
    answer(ticker)
    ticker.wall_tick()
    ticker.wall_tick()                                      # now at tick 2
    assert ticker.on_command(PERIOD_NS, (7.0, 8.0)).do is Do.NOTHING   # tick 1, late
    assert ticker.command == (PERIOD_NS, (7.0, 8.0))
    assert ticker.on_command(0, (9.0, 9.0)).do is Do.NOTHING          # older than taken
    assert ticker.on_command(10 * PERIOD_NS, (9.0, 9.0)).do is Do.NOTHING   # the future
    assert ticker.counts.ignored == 2
    assert ticker.wall_tick().torques == (7.0, 8.0)


def test_an_unanswered_state_is_resent_after_resend_period_and_each_stamp_taken_once():
    ticker, clock = started('lockstep', resend_period=1.0)
    clock.advance(0.9)
    assert ticker.housekeeping().do is Do.NOTHING
    clock.advance(0.2)
    assert ticker.housekeeping().do is Do.PUBLISH
    assert ticker.counts.resent == 1
    assert ticker.housekeeping().do is Do.NOTHING          # the period starts again
    assert answer(ticker).do is Do.STEP                    # the answer to the re-send
    assert ticker.on_command(0, TORQUES).do is Do.NOTHING  # the first answer, late
    assert ticker.tick == 1 and ticker.counts.ignored == 1


def test_an_answered_or_realtime_state_is_not_resent():
    ticker, clock = started('realtime')
    answer(ticker)
    clock.advance(5.0)
    assert ticker.housekeeping().do is Do.NOTHING           # realtime keeps its timer
    ticker, clock = started('lockstep', end_time=0.005)
    answer(ticker)
    answer(ticker)                                          # the last tick, answered
    clock.advance(5.0)
    assert ticker.finished and ticker.housekeeping().do is Do.NOTHING


def test_pause_holds_time_and_a_lockstep_command_that_came_meanwhile_steps_on_resume():
    ticker, clock = started('lockstep')
    ticker.pause(True)
    assert answer(ticker).do is Do.NOTHING and ticker.tick == 0
    clock.advance(10.0)
    assert ticker.housekeeping().do is Do.NOTHING           # no re-send while paused
    assert ticker.phase() is Phase.PAUSED
    assert ticker.pause(False).do is Do.STEP and ticker.tick == 1


def test_pause_holds_the_wall_clock_modes_too():
    for mode in ('paced', 'realtime'):
        ticker, clock = started(mode)
        answer(ticker)
        ticker.pause(True)
        assert ticker.wall_tick().do is Do.NOTHING and ticker.tick == 0
        assert ticker.pause(False).do is Do.NOTHING
        assert ticker.wall_tick().do is Do.STEP


def test_reset_keeps_time_running_and_republishes():
    ticker, clock = started('lockstep')
    answer(ticker)
    answer(ticker)
    assert ticker.reset().do is Do.PUBLISH
    assert ticker.tick == 2 and ticker.counts.resets == 1
    assert ticker.applied == (0.0, 0.0)
    assert answer(ticker).do is Do.STEP and ticker.tick == 3


def test_the_run_ends_on_the_last_ticks_command():
    ticker, clock = started('lockstep', end_time=0.01)     # two ticks of 5 ms
    answer(ticker)
    answer(ticker)
    assert ticker.at_end and not ticker.finished and ticker.tick == 2
    assert ticker.phase() is Phase.RUNNING
    assert answer(ticker).do is Do.NOTHING                 # no step past the end
    assert ticker.finished and ticker.phase() is Phase.FINISHED and ticker.tick == 2
    for mode in ('paced', 'realtime'):
        ticker, clock = started(mode, end_time=0.005)
        answer(ticker)
        ticker.wall_tick()
        assert ticker.at_end and ticker.wall_tick().do is Do.NOTHING
        answer(ticker)
        assert ticker.finished and ticker.tick == 1


def test_end_at_moves_the_end_and_a_time_already_past_ends_at_the_current_tick():
    ticker, clock = started('lockstep')
    for _ in range(5):
        answer(ticker)
    ticker.end_at(0.05)                                    # ahead: tick 10 is the last
    assert not ticker.at_end
    for _ in range(5):
        answer(ticker)
    assert ticker.tick == 10 and ticker.at_end and answer(ticker).do is Do.NOTHING
    assert ticker.finished
    ticker, clock = started('lockstep')
    for _ in range(7):
        answer(ticker)
    ticker.end_at(1e-9)                                    # passed: tick 7 is the last
    assert ticker.at_end and not ticker.finished and ticker.end_tick == 7
    assert answer(ticker).do is Do.NOTHING and ticker.tick == 7 and ticker.finished
    assert ticker.end_at(0.0).do is Do.STEP                # never: the answer steps
    assert not ticker.at_end and ticker.tick == 8
    ticker, clock = started('paced')
    answer(ticker)                                         # answered, its wall time to come
    ticker.end_at(1e-9)
    assert ticker.finished and ticker.wall_tick().do is Do.NOTHING and ticker.tick == 0


def test_a_second_answer_to_a_state_sent_once_is_doubled_not_a_re_answer():
    # Two controllers on one plant (two graphs in one namespace): both answer each state.
    ticker, clock = started('lockstep')
    answer(ticker)
    assert ticker.on_command(0, TORQUES).do is Do.NOTHING
    assert ticker.counts.doubled == 1 and ticker.tick == 1
    # The answers to a state the plant sent again (a re-send, a reset) are not.
    ticker, clock = started('lockstep', resend_period=1.0)
    clock.advance(1.5)
    assert ticker.housekeeping().do is Do.PUBLISH
    answer(ticker)
    ticker.on_command(0, TORQUES)
    assert ticker.reset().do is Do.PUBLISH
    answer(ticker)
    ticker.on_command(ticker.stamp_ns - PERIOD_NS, TORQUES)
    answer(ticker)
    assert ticker.counts.doubled == 0 and ticker.counts.ignored == 2
    # Nor a command for a state never sent (a future stamp, someone's ros2 topic pub).
    assert ticker.on_command(10 ** 12, TORQUES).do is Do.NOTHING
    assert ticker.counts.doubled == 0 and ticker.counts.ignored == 3


def test_the_ticking_window_runs_from_tick_0_to_the_last_step():
    ticker, clock = started('lockstep')
    assert ticker.ticking_seconds() == 0.0
    clock.advance(0.5)
    answer(ticker)
    clock.advance(0.25)
    answer(ticker)
    clock.advance(3.0)                                     # nothing steps: not counted
    assert ticker.ticking_seconds() == pytest.approx(0.75)


def test_stamps_are_whole_periods_of_nanoseconds():
    ticker = Ticker('lockstep', 150.0)
    assert ticker.period_ns == 6_666_667
    ticker.open_gate()
    for _ in range(3):
        answer(ticker)
    assert ticker.stamp_ns == 3 * 6_666_667
    with pytest.raises(ValueError, match='time mode'):
        Ticker('fast', RATE)


# -- a recorder holds lockstep and paced time -----------------------------------------------
def recorded(ticker, ticks_behind=0):
    """Report the recorder written up to `ticks_behind` ticks before the current one."""
    return ticker.on_progress((ticker.tick - ticks_behind) * PERIOD_NS)


def test_lockstep_holds_a_step_lag_ticks_ahead_of_the_recorder_and_steps_on_its_progress():
    ticker, clock = started('lockstep')
    assert ticker.hold_for(3).do is Do.NOTHING
    for _ in range(2):                       # nothing written: ticks 0, 1, 2 may go out
        assert answer(ticker).do is Do.STEP
    assert answer(ticker).do is Do.NOTHING   # tick 3 would be the fourth unwritten: held
    assert ticker.tick == 2 and ticker.holding and ticker.counts.held == 1
    assert ticker.recorder_behind == 3
    assert ticker.housekeeping().do is Do.NOTHING and answer(ticker).do is Do.NOTHING
    decision = ticker.on_progress(0)         # tick 0 written: the step goes
    assert decision.do is Do.STEP and decision.torques == TORQUES and ticker.tick == 3
    assert ticker.on_progress(0).do is Do.NOTHING     # once
    assert answer(ticker).do is Do.NOTHING and ticker.counts.held == 2
    assert recorded(ticker).do is Do.STEP and ticker.counts.held == 2


def test_paced_holds_too_and_steps_on_progress_once_the_tick_is_due():
    ticker, clock = started('paced')
    ticker.hold_for(1)
    answer(ticker)
    assert ticker.wall_tick().do is Do.NOTHING and ticker.counts.held == 1
    assert ticker.on_progress(0).do is Do.STEP and ticker.tick == 1
    answer(ticker)
    assert ticker.on_progress(PERIOD_NS).do is Do.NOTHING     # answered, not due yet
    assert ticker.wall_tick().do is Do.STEP


def test_realtime_and_no_recorder_never_hold():
    ticker, clock = started('realtime')
    ticker.hold_for(1)
    answer(ticker)
    for _ in range(3):
        assert ticker.wall_tick().do is Do.STEP
    ticker, clock = started('lockstep')
    ticker.hold_for(1)
    answer(ticker)
    assert answer(ticker).do is Do.NOTHING
    assert ticker.hold_for(0).do is Do.STEP           # the recorder went: time goes on
    assert answer(ticker).do is Do.STEP


def test_a_paused_plant_stays_paused_when_the_recorder_catches_up():
    ticker, clock = started('lockstep')
    ticker.hold_for(2)
    answer(ticker)
    answer(ticker)
    ticker.pause(True)
    assert recorded(ticker).do is Do.NOTHING and ticker.tick == 1
    assert ticker.pause(False).do is Do.STEP


def test_a_recorded_run_is_finished_once_the_recorder_wrote_the_last_tick():
    ticker, clock = started('lockstep', end_time=0.01)
    ticker.hold_for(5)
    answer(ticker)
    answer(ticker)
    answer(ticker)
    assert ticker.at_end and ticker.answered and not ticker.finished
    assert ticker.phase() is Phase.RUNNING
    recorded(ticker, 1)
    assert not ticker.finished
    assert recorded(ticker).do is Do.NOTHING and ticker.finished and ticker.tick == 2
    ticker, clock = started('realtime', end_time=0.005)     # realtime waits for nobody
    ticker.hold_for(5)
    answer(ticker)
    ticker.wall_tick()
    answer(ticker)
    assert ticker.finished
