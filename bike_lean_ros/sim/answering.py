"""
When a controller answers a tick, and with what: the rules of the handshake, without ROS.

The plant publishes a tick's state as two messages of one stamp (joint_states and odom) and
waits, in lockstep, for the torque_cmd stamped with it (sim/ticker.py: the plant's side). A
controller's side is the same for every controller (the package's node, `sim.closed_loop`,
your own through `ros/external.py`), and lives here:

- `StampPairs` pairs the two messages of a tick by their stamp (the controller, the markers
  and the viewer pair this way); a message waits for its partner among the last `keep`.
- `Answering` takes each tick's state and (in lockstep) the tick's stamped reference, and
  says when to answer and with which reference:
  - each new state is answered once, as soon as it is complete: at once when not in
    lockstep (with the latest reference, the caller's), in lockstep once the reference of
    its stamp has come too (whichever of the two comes last);
  - a state sent again (the plant re-sends one nobody answered: the controller may have
    restarted) gets the same answer again, unchanged;
  - a stamp below the last answered is time that went back (the plant restarted): the
    answer says so (`went_back`), so that the law's own state is reset; the events are
    counted (`went_back_count`), for a log line throttled and a report.

Stamps are integers (nanoseconds) or any numbers that increase within a run; the states,
references and answers are the caller's own objects, passed through untouched.
"""

from dataclasses import dataclass
import typing

KEEP_REFERENCES = 50      # stamped references kept waiting for the state of their tick
KEEP_UNPAIRED = 50        # messages of one topic kept waiting for the other's of their stamp


class StampPairs:
    """The two messages of a tick (first and second: joint_states and odom) paired by stamp."""

    def __init__(self, keep=KEEP_UNPAIRED):
        self.keep = keep
        self.waiting = ({}, {})      # stamp -> message, of the first and of the second kind

    def clear(self):
        """Forget every message that waits for its partner."""
        for waiting in self.waiting:
            waiting.clear()

    def first(self, stamp, message):
        """Take a message of the first kind; return (first, second) of its tick, or None."""
        return self._take(0, stamp, message)

    def second(self, stamp, message):
        """Take a message of the second kind; return (first, second) of its tick, or None."""
        return self._take(1, stamp, message)

    def _take(self, side, stamp, message):
        mine, other = self.waiting[side], self.waiting[1 - side]
        match = other.pop(stamp, None)
        if match is None:
            mine.pop(stamp, None)             # a message of this stamp again: the newest
            mine[stamp] = message
            while len(mine) > self.keep:      # the other topic lost its message of these
                mine.pop(next(iter(mine)))
            return None
        return (message, match) if side == 0 else (match, message)


@dataclass(frozen=True)
class Answer:
    """Answer the state of `stamp` now: evaluate the law, then `Answering.answered`."""

    stamp: typing.Any
    state: typing.Any         # the caller's state of the tick, as given
    reference: typing.Any     # lockstep: the tick's stamped reference; else None (latest)
    went_back: bool = False   # time went back: reset the law's own state first


@dataclass(frozen=True)
class Resend:
    """Publish the answer of `stamp` again, as it was: its state was sent again."""

    stamp: typing.Any
    command: typing.Any


class Answering:
    """The controller's side of the handshake: when and with what to answer each tick."""

    def __init__(self, lockstep, keep=KEEP_REFERENCES):
        self.lockstep = lockstep      # wait for each tick's stamped reference (may change)
        self.keep = keep
        self.references = {}          # stamp -> the tick's reference, not yet used
        self.pending = None           # (stamp, state) waiting for its reference (lockstep)
        self.last_stamp = None        # the stamp last answered
        self.last_command = None      # and its answer
        self.went_back_count = 0      # times a state's stamp went below the last answered

    def state(self, stamp, state):
        """Take a tick's complete state; return an Answer, a Resend or None (wait)."""
        if self.last_stamp is not None and stamp == self.last_stamp:
            self.pending = None
            return None if self.last_command is None else Resend(stamp, self.last_command)
        if not self.lockstep:
            return self._answer(stamp, state, None)
        if stamp in self.references:
            return self._answer(stamp, state, self.references.pop(stamp))
        self.pending = (stamp, state)
        return None

    def reference(self, stamp, reference):
        """Take a tick's stamped reference; return the Answer of a state it completes, or None."""
        if any(held > stamp for held in self.references):
            # Sent in stamp order within a run: one below those held starts a new run.
            self.references = {s: r for s, r in self.references.items() if s <= stamp}
        self.references[stamp] = reference
        while len(self.references) > self.keep:
            self.references.pop(min(self.references))
        if self.pending is not None and self.pending[0] == stamp:
            stamp, state = self.pending
            return self._answer(stamp, state, self.references.pop(stamp))
        return None

    def answered(self, stamp, command):
        """Keep the answer sent for the state of `stamp`: a re-sent state gets it again."""
        self.last_stamp, self.last_command = stamp, command

    def _answer(self, stamp, state, reference):
        self.pending = None
        went_back = self.last_stamp is not None and stamp < self.last_stamp
        if went_back:
            self.went_back_count += 1
        return Answer(stamp, state, reference, went_back)
