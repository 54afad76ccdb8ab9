"""How one integration of the plant ended (`Bicycle.integrate`, `dop853.integrate`)."""

import enum


class Status(enum.IntEnum):
    """The end of `integrate`: the whole duration, a fall, or a step that became too small."""

    OK = 0
    FELL = 1
    STEP_TOO_SMALL = -1

    def __str__(self):
        """Return the status as words ('step too small')."""
        return self.name.lower().replace('_', ' ')
