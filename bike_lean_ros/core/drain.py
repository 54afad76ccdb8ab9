"""
When a subscriber node that was asked to stop has taken everything sent to it.

The recorder and the markers node do not stop at a signal's instant: what is still queued
for them is written or drawn first. A `Drain` holds the rule, ROS-free (the node asks it
from a timer, with the count of publishers left on its topics):

- a first stop request starts the drain; a second one asks to stop at once;
- the drain is over when nothing has arrived for `quiet` seconds, or sooner, `settle`
  seconds after the last message once no publisher is left (the graph's nodes have
  stopped; each waited for its subscribers' acknowledgements first: `ros/runtime.flush`),
  and at the latest `longest` seconds after the request.
"""

import time

QUIET = 0.3     # [s wall] without a message, publishers still there: everything is in
SETTLE = 0.05   # [s wall] without a message once every publisher has gone
CHECK = 0.02    # [s wall] how often a node asks (its timer)


class Drain:
    """The drain of one node after a stop request; `clock()` gives wall seconds."""

    def __init__(self, longest, quiet=QUIET, settle=SETTLE, clock=time.monotonic):
        self.longest = longest
        self.quiet = quiet
        self.settle = settle
        self.clock = clock
        self.last_message = clock()
        self.requested = None        # wall time of the first stop request

    def took_message(self):
        """Note that a message arrived."""
        self.last_message = self.clock()

    def request(self):
        """Take a stop request; return False if one came before (then stop at once)."""
        if self.requested is not None:
            return False
        self.requested = self.clock()
        return True

    def done(self, publishers_left):
        """Return whether a requested drain is over (`publishers_left` on the node's topics)."""
        if self.requested is None:
            return False
        now = self.clock()
        silent = now - self.last_message
        return (silent >= self.quiet or (publishers_left == 0 and silent >= self.settle)
                or now - self.requested >= self.longest)
