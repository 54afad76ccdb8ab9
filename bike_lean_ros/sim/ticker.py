"""
Simulation time of the graph: when the plant steps, with which torques, what it publishes.

The `Ticker` holds every time rule of the plant and none of its physics or its messages. It
is driven by plain calls (a command with its stamp, a tick of the wall clock, pause, reset,
housekeeping) and answers each with a `Decision`: step with these torques (then publish the
new state), publish the current state, or nothing. The ROS plant node wires it to its
subscription, timers and services; the ROS-free closed loop (`sim.loop`) drives the same
class, so the graph and the loop share the time rules as they share the step.

Time modes (`core.names.TIME_MODES`):

- lockstep: the plant steps when the command stamped for the current tick arrives, at once;
- paced: the same, but no earlier than the tick's wall time (a `wall_tick` call, from a
  timer at `rate x real_time_factor`); a wall tick that finds no command counts a late tick
  and the step follows the command at once when it comes: simulation time falls behind under
  load, the bicycle never gets a late or a zero torque;
- realtime: every wall tick steps with the latest command; one older than `watchdog_ticks`
  ticks gives zero torque (counted).

In every mode time holds at 0 until `open_gate` (the node's start gate: the controller and
the subscribers are there), which publishes tick 0; the first step waits for the first
command of the run. A command for a stamp that is not the current tick's (an answer to an
older state, or another graph's) is ignored and counted, and so is a command before the
start; each stamp is taken once. A second answer to a state the plant published once (its
stamp taken already) is `doubled`: two controllers answer this plant's states, as when two
graphs share a namespace on one ROS domain. A state nobody answered for `resend_period`
wall seconds is published again (lockstep and paced, and realtime before its first command).
The run ends at `end_time` (0: never; `end_at` moves it, and a time already past ends the
run at the current tick): no step past it, and it is `finished` once the command of that
last tick has come. Pause holds time; reset keeps it running.

A recorder holds lockstep and paced time (`hold_for`): while the plant is `recorder_lag`
ticks or more ahead of the last stamp the recorder has written of every per-tick topic
(`on_progress`), the step waits, and it follows at once when the progress comes; the run
is finished only once the recorder has written its last tick. A lockstep run is as fast as
its slowest recorder, never faster than the publishers' history (`topics.TICK_DEPTH`) can
hold for it. Realtime does not wait: the recorder keeps up or loses messages, counted.

Time is counted in ticks; a tick's stamp is `tick x period_ns`, `period_ns` the control
period rounded to a nanosecond, as every node of the graph counts it.
"""

import collections
from dataclasses import dataclass
import enum
import math
import time

from bike_lean_ros.core import names


class Do(enum.Enum):
    """What a decision asks of the plant."""

    NOTHING = 'nothing'
    PUBLISH = 'publish'    # publish the current state (tick 0, after a reset, a re-send)
    STEP = 'step'          # step one period with `torques` held, then publish the new state


@dataclass(frozen=True)
class Decision:
    """The ticker's answer to a call: what to do, and with which torques (model signs)."""

    do: Do
    torques: tuple = None

    def __bool__(self):
        return self.do is not Do.NOTHING


NOTHING = Decision(Do.NOTHING)
PUBLISH = Decision(Do.PUBLISH)


class Phase(enum.Enum):
    """Where the run is, as far as time goes (the plant adds 'fallen' from its physics)."""

    WAITING = 'waiting'          # before the start gate opened
    RUNNING = 'OK'
    PAUSED = 'paused'
    STALE = 'stale command'      # realtime: zero torque for want of a fresh command
    FINISHED = 'finished'        # at end_time, and its last tick answered


@dataclass
class Counts:
    """What the ticker counted over the run."""

    late: int = 0          # paced: wall ticks that found no command for their tick
    zero_torque: int = 0   # realtime: steps with zero torque (no fresh command)
    resent: int = 0        # states published again because nobody answered them
    ignored: int = 0       # commands for another stamp than the current tick's, or early
    doubled: int = 0       # second answers to a state published once: another controller
    rejected: int = 0      # commands the node could not read (counted by `reject`)
    resets: int = 0
    held: int = 0          # steps held back until the recorder caught up


# Ticks a lockstep or paced plant may run ahead of its recorder: well below the per-tick
# publishers' history (TICK_DEPTH, 1000), so that no tick falls out unread, and well above
# the recorder's progress period, so that a recorder that keeps up never holds a step.
RECORDER_LAG = 200
# Stamps remembered of the commands taken and of the states published again (re-sends,
# resets), for telling a second controller's answers (`Counts.doubled`) from re-answers.
RECENT_STAMPS = 64


def period_ns(rate):
    """Return the control period [ns] of `rate` [Hz], as every node counts it."""
    return round(1e9 / rate)


class Ticker:
    """The rules of simulation time, ROS-free; `clock()` gives wall seconds (monotonic)."""

    def __init__(self, mode, rate, end_time=0.0, real_time_factor=1.0, watchdog_ticks=3,
                 resend_period=1.0, start_timeout=0.0, inputs=len(names.INPUTS),
                 clock=time.monotonic):
        if mode not in names.TIME_MODES:
            raise ValueError(f'time mode: expected one of {", ".join(names.TIME_MODES)}, '
                             f'got {mode!r}')
        self.mode = mode
        self.period = 1.0 / rate            # [s] the step's length
        self.period_ns = period_ns(rate)
        self.real_time_factor = real_time_factor
        self.watchdog_ticks = watchdog_ticks
        self.resend_period = resend_period
        self.start_timeout = start_timeout
        self.clock = clock
        self.tick = 0
        self.counts = Counts()
        self.applied = (0.0,) * inputs      # the torques of the last step
        self.command = None                 # (stamp ns, torques) of the command taken last
        self.started = False
        self.paused = False
        self.stale = False
        self.due = False                    # paced: the current tick's wall time has come
        self.command_age = 0.0              # realtime: [s] simulated, of the command taken
        self.created = clock()
        self.start_wall = None              # wall time of tick 0
        self.last_step_wall = None
        self.last_publish = -math.inf
        self.recorder_lag = 0               # 0: no recorder to wait for (hold_for)
        self.recorded_ns = None             # the recorder's progress (on_progress)
        self.holding = False                # a step waits for the recorder
        self.taken = collections.deque(maxlen=RECENT_STAMPS)        # stamps answered
        self.republished = collections.deque(maxlen=RECENT_STAMPS)  # stamps sent again
        self.end_tick = None                # the last tick (None: none)
        self.end_at(end_time)

    # -- time ---------------------------------------------------------------------------------
    @property
    def stamp_ns(self):
        """Return the stamp [ns] of the current tick."""
        return self.tick * self.period_ns

    @property
    def time(self):
        """Return the simulation time [s] of the current tick."""
        return self.stamp_ns * 1e-9

    @property
    def at_end(self):
        """Return whether time has reached end_time (never when it is 0)."""
        return self.end_tick is not None and self.tick >= self.end_tick

    @property
    def answered(self):
        """Return whether the command of the current tick has come."""
        return self.command is not None and self.command[0] == self.stamp_ns

    @property
    def waits_for_recorder(self):
        """Return whether time waits for a recorder (lockstep and paced, with hold_for)."""
        return self.recorder_lag > 0 and self.mode != 'realtime'

    @property
    def recorder_behind(self):
        """Return how many ticks the recorder's progress is behind the current tick."""
        recorded = -1 if self.recorded_ns is None else self.recorded_ns // self.period_ns
        return self.tick - recorded

    @property
    def held(self):
        """Return whether the next step must wait for the recorder."""
        return self.waits_for_recorder and self.recorder_behind >= self.recorder_lag

    @property
    def finished(self):
        """Return whether the run is over: at end_time, its last tick answered (recorded)."""
        return (self.at_end and self.answered
                and not (self.waits_for_recorder and self.recorder_behind > 0))

    def phase(self):
        """Return where the run is (WAITING, RUNNING, PAUSED, STALE, FINISHED)."""
        if not self.started:
            return Phase.WAITING
        if self.paused:
            return Phase.PAUSED
        if self.stale:
            return Phase.STALE
        if self.finished:
            return Phase.FINISHED
        return Phase.RUNNING

    def ticking_seconds(self):
        """Return the wall seconds from tick 0 to the last step (0 before a step)."""
        if self.last_step_wall is None:
            return 0.0
        return self.last_step_wall - self.start_wall

    def startup_seconds(self):
        """Return the wall seconds from the ticker's creation to tick 0 (so far, if not yet)."""
        return (self.start_wall if self.started else self.clock()) - self.created

    # -- the calls that drive it --------------------------------------------------------------
    def end_at(self, end_time):
        """
        End the run at `end_time` [s] (0: never): the first tick whose stamp reaches it.

        A time the run has passed already ends it at the current tick, which is the last:
        no step past it, `finished` once its command has come. An end moved past the
        current tick lets a lockstep command that came meanwhile step, as a resume does.
        """
        # Within rounding to a ns; None: never.
        self.end_tick = None if end_time <= 0 else max(
            math.ceil(round(end_time * 1e9) / self.period_ns - 1e-6), 0)
        if self.end_tick is not None and self.tick > self.end_tick:
            self.end_tick = self.tick
        if (self.started and self.answered and not self.at_end and not self.paused
                and self.mode == 'lockstep'):
            return self._step_unless_held()
        return NOTHING

    def open_gate(self):
        """Open the start gate: publish tick 0 (once)."""
        if self.started:
            return NOTHING
        self.started = True
        self.start_wall = self.clock()
        return self._publish()

    def gave_up(self):
        """Return whether the start has waited longer than start_timeout (0: never)."""
        return (not self.started and bool(self.start_timeout)
                and self.clock() - self.created > self.start_timeout)

    def reject(self):
        """Count a command the node could not read."""
        self.counts.rejected += 1

    def on_command(self, stamp_ns, torques):
        """Take a command for the tick stamped `stamp_ns`; lockstep and paced may step."""
        latest = None if self.command is None else self.command[0]
        if (not self.started or stamp_ns > self.stamp_ns
                or (latest is not None and stamp_ns <= latest)
                or (self.mode != 'realtime' and stamp_ns != self.stamp_ns)):
            self.counts.ignored += 1
            if (latest is not None and stamp_ns <= latest and stamp_ns in self.taken
                    and stamp_ns not in self.republished):
                self.counts.doubled += 1
            return NOTHING
        self.command = (stamp_ns, tuple(float(t) for t in torques))
        self.taken.append(stamp_ns)
        if stamp_ns != self.stamp_ns or self.paused or self.at_end:
            return NOTHING
        if self.mode == 'lockstep' or (self.mode == 'paced' and self.due):
            return self._step_unless_held()
        return NOTHING

    def wall_tick(self):
        """Take a tick of the wall clock (paced, realtime): the current tick's wall time came."""
        if not self.started or self.paused or self.at_end or self.mode == 'lockstep':
            return NOTHING
        if self.mode == 'paced':
            if self.answered:
                self.due = True           # if held: step once the recorder caught up
                return self._step_unless_held()
            if not self.due:
                self.counts.late += 1
                self.due = True           # step as soon as the command comes
            return NOTHING
        if self.command is None:
            return NOTHING                # the first step waits for the first command
        age = self.stamp_ns - self.command[0]
        self.command_age = age * 1e-9
        fresh = age < self.watchdog_ticks * self.period_ns
        self.stale = not fresh
        if fresh:
            return self._step(self.command[1])
        self.counts.zero_torque += 1
        return self._step((0.0,) * len(self.command[1]))

    def housekeeping(self):
        """Re-send the current state if nobody answered it for resend_period (wall)."""
        if (not self.started or self.paused or self.at_end or self.answered
                or (self.mode == 'realtime' and self.command is not None)
                or self.clock() - self.last_publish < self.resend_period):
            return NOTHING
        self.counts.resent += 1
        self.republished.append(self.stamp_ns)
        return self._publish()

    def pause(self, paused):
        """Pause (True) or resume (False); a lockstep command that came meanwhile steps."""
        self.paused = bool(paused)
        if (not self.paused and self.started and self.answered and not self.at_end
                and self.mode == 'lockstep'):
            return self._step_unless_held()
        return NOTHING

    def reset(self):
        """Count a reset of the plant to its initial state; publish that state if started."""
        self.counts.resets += 1
        self.applied = (0.0,) * len(self.applied)
        if not self.started:
            return NOTHING
        self.republished.append(self.stamp_ns)
        return self._publish()

    def hold_for(self, lag_ticks):
        """Wait for a recorder: hold steps `lag_ticks` ahead of its progress (0: no recorder)."""
        self.recorder_lag = int(lag_ticks)
        return self._release()

    def on_progress(self, stamp_ns):
        """Take the recorder's progress: it has written every per-tick topic to `stamp_ns`."""
        self.recorded_ns = int(stamp_ns)
        return self._release()

    # -- decisions ------------------------------------------------------------------------------
    def _step_unless_held(self):
        """Step with the current tick's command (lockstep, paced) unless the recorder lags."""
        if self.held:
            if not self.holding:
                self.holding = True
                self.counts.held += 1
            return NOTHING
        return self._step(self.command[1])

    def _release(self):
        """Take the step a hold kept back, if it may go now."""
        if (not self.holding or self.held or not self.started or self.paused
                or self.at_end or not self.answered):
            return NOTHING
        if self.mode == 'lockstep' or (self.mode == 'paced' and self.due):
            return self._step_unless_held()
        return NOTHING

    def _step(self, torques):
        self.applied = torques
        self.tick += 1
        self.due = False
        self.holding = False
        self.last_step_wall = self.clock()
        self.last_publish = self.last_step_wall
        return Decision(Do.STEP, torques)

    def _publish(self):
        self.last_publish = self.clock()
        return PUBLISH
