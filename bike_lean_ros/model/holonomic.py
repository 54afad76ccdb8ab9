"""
The rear frame pitch that grounds the front wheel: the Newton solve, written once.

`kernels.py` compiles it with numba for the plant's integrator; `bicycle.py` runs the same
code as Python, so that a process that only linearizes (the controller, the markers node,
`bike-lean design`) starts without numba.
"""

import math

ITERATIONS = 30
STEP_TOLERANCE = 1e-14      # [rad]: a Newton step below this ends the solve


def newton(holonomic):
    """
    Return pitch(lean, steer, guess, p) [rad] for the holonomic terms, NaN if none.

    `holonomic(lean, pitch, steer, p)` returns the front contact's height and its
    derivative in the pitch. A zero slope ends the solve with NaN, as the numba kernel's
    division (error model numpy) leads to after its last iteration.
    """
    def pitch(lean, steer, guess, p):
        value = guess
        for _ in range(ITERATIONS):
            height, slope = holonomic(lean, value, steer, p)
            if slope == 0.0:
                return math.nan
            step = height / slope
            value = value - step
            if abs(step) < STEP_TOLERANCE:
                return value
        return math.nan
    return pitch
