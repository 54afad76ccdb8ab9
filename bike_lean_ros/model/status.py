"""How one integration of the plant ended (`Bicycle.integrate`, `dop853.integrate`)."""

import collections
import enum


class Status(enum.IntEnum):
    """The end of `integrate`: the whole duration, a fall, or a step that became too small."""

    OK = 0
    FELL = 1
    STEP_TOO_SMALL = -1

    def __str__(self):
        """Return the status as words ('step too small')."""
        return self.name.lower().replace('_', ' ')


# What `dop853.integrate` returns (the extension of `ahead.py`: the same as a plain tuple).
Advanced = collections.namedtuple('Advanced', [
    'state',          # (12,) at the end, or where the bicycle fell
    'step_size',      # [s] the step to try first next time
    'pitch_guess',    # [rad] the last pitch found
    'status',         # int(Status): numba returns the plain int
    'end_time',       # [s from the start] duration, or the fall time
    'evaluations',    # derivative evaluations
    'end_slope',      # d(state)/dt at the end (NaN unless OK)
    'end_input',      # d(end_slope)/d(torques) (NaN unless OK)
    'end_energies',   # kernels.energies at the end: q, dq/dt, kinetic, potential (NaN unless OK)
])
