"""
The simulation time at which a message that carries no stamp was sent, for a recorder.

A node on /clock knows the simulation time only as far as the /clock messages it has
taken, and DDS keeps no order between topics: a recorder that falls behind may take a
reference sent at t = 3.000 s while /clock messages sent before it still wait in its
queue, and its own clock would say 2.645 s. Wall time orders them: every message carries
the wall time its writer sent it (`source_timestamp`, rmw's message info). So a message
was sent at the simulation time of the last /clock sent at or before it: the bag's log
time of a message without a stamp, as a stamped one's is its stamp.

`ReceiveClock` holds that rule, ROS-free. The /clock messages come from one writer, in
order: once one sent after a message is taken, every /clock sent before it is in, and the
message is settled. Until then it is held, at most `hold` wall seconds (a plant that is
paused or has finished sends no /clock); then, and when the recorder closes, it gets the
last /clock taken. Every time is at least the `floor` given with the message (the run's
first /clock): across hosts whose wall clocks differ the mapping is off by their offset,
and the floor and the hold bound how far.
"""

import collections
import time

HOLD = 0.5      # [s wall] at most a message waits for the /clock sent after it
KEEP = 4096     # /clock messages remembered (a lockstep run on a loaded machine: ~1 s)


class ReceiveClock:
    """Simulation receive times [ns] from wall times [ns]; `clock()` gives wall seconds."""

    def __init__(self, hold=HOLD, keep=KEEP, clock=time.monotonic):
        self.hold = hold
        self.clock = clock
        self.clocks = collections.deque(maxlen=keep)   # (sent [wall ns], simulation [ns])
        self.held = []     # (sent [wall ns], floor [ns], item, held since [wall s])

    def take_clock(self, sent, simulation):
        """Take a /clock sent at wall time `sent`; return the held messages it settles."""
        self.clocks.append((sent, simulation))
        settled = [entry for entry in self.held if entry[0] < sent]
        if settled:
            self.held = [entry for entry in self.held if entry[0] >= sent]
        return [(self.time_at(received, floor), item) for received, floor, item, _ in settled]

    def take_message(self, received, floor, item):
        """
        Take a message sent at wall time `received`, never before `floor` [ns].

        Return [(simulation time, item)] for it if it is settled, else [] and hold it.
        """
        if self.clocks and self.clocks[-1][0] > received:
            return [(self.time_at(received, floor), item)]
        self.held.append((received, floor, item, self.clock()))
        return []

    def due(self):
        """Return the held messages that waited `hold` seconds, on the last /clock taken."""
        now = self.clock()
        late = [entry for entry in self.held if now - entry[3] >= self.hold]
        if late:
            self.held = [entry for entry in self.held if now - entry[3] < self.hold]
        return [(self.time_at(received, floor), item) for received, floor, item, _ in late]

    def flush(self):
        """Return every held message, on the last /clock taken, and hold none."""
        held, self.held = self.held, []
        return [(self.time_at(received, floor), item) for received, floor, item, _ in held]

    def time_at(self, received, floor):
        """Return the simulation time of the last /clock sent at or before `received`."""
        for sent, simulation in reversed(self.clocks):
            if sent <= received:
                return max(floor, simulation)
        return floor
