"""
A sweep's rows as arrays, its (mode, scenario) panels, and its cells over the speeds.

What the heat maps and summary.md of a sweep both show: the rows of this spec's points by
column, grouped into one panel per mode and scenario, each aggregated over operating
speed x design speed (the values of the sweep, or bins where a drawn axis has many).
"""

import math
from typing import NamedTuple

from bike_lean_ros.analysis.sweep.rows import COLUMNS
from bike_lean_ros.analysis.sweep.spec import MODES

TEXT_COLUMNS = ('point', 'mode', 'scenario', 'error')
MAX_UNIQUE = 40                 # distinct values of an axis shown as they are; more: bins


class Cells(NamedTuple):
    """A panel's rows aggregated over operating speed x design speed."""

    speeds: object              # [m/s] the cells' operating speeds (centres)
    designs: object             # [m/s] the cells' design speeds ([nan]: the schedule's)
    grid: object                # [design, speed] the value of each cell (nan: no rows)
    counts: object              # [design, speed] the rows of each cell


def _number(text):
    """Return a CSV cell as a float (nan if empty or not a number)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def table(rows, keys):
    """Return the rows of this spec's points as arrays by column (numbers as floats)."""
    import numpy as np
    rows = [r for r in rows if r['point'] in keys]
    out = {}
    for column in COLUMNS:
        values = [r[column] for r in rows]
        if column in TEXT_COLUMNS:
            out[column] = np.array(values, dtype=object)
        else:
            out[column] = np.array([_number(v) for v in values], dtype=float)
    return out


def panels(data):
    """Return the (mode, scenario, mask of its rows) of a table, in the order of MODES."""
    pairs = sorted(set(zip(data['mode'], data['scenario'])),
                   key=lambda p: (MODES.index(p[0]) if p[0] in MODES else 9, p[1]))
    return [(mode, scenario, (data['mode'] == mode) & (data['scenario'] == scenario))
            for mode, scenario in pairs]


def _axis(values, bins=16):
    """Return (centres, index of each value): unique values, or bins if there are many."""
    import numpy as np
    finite = values[np.isfinite(values)]
    unique = np.unique(finite)
    if len(unique) <= MAX_UNIQUE:
        lookup = {v: i for i, v in enumerate(unique)}
        return unique, np.array([lookup.get(v, -1) for v in values])
    edges = np.linspace(unique[0], unique[-1], bins + 1)
    index = np.clip(np.searchsorted(edges, values, side='right') - 1, 0, bins - 1)
    index[~np.isfinite(values)] = -1
    return 0.5 * (edges[1:] + edges[:-1]), index


def cells(data, mask, value):
    """
    Aggregate a table's rows under `mask` over operating speed x design speed.

    `value(rows) -> float` of the row indices of one cell. Returns the Cells; scheduled
    rows (no design speed) are one row of them.
    """
    import numpy as np
    speeds, si = _axis(data['speed [m/s]'])
    design = data['design_speed [m/s]']
    if np.isfinite(design[mask]).any():
        designs, di = _axis(design)
    else:
        designs, di = np.array([math.nan]), np.zeros(len(design), dtype=int)
    grid = np.full((len(designs), len(speeds)), math.nan)
    counts = np.zeros(grid.shape, dtype=int)
    for d in range(len(designs)):
        for s in range(len(speeds)):
            rows = np.flatnonzero(mask & (si == s) & (di == d))
            counts[d, s] = len(rows)
            if len(rows):
                grid[d, s] = value(rows)
    return Cells(speeds, designs, grid, counts)


def fraction(values):
    """Return (mean of the finite values, how many there are); (nan, 0) if none."""
    import numpy as np
    known = values[np.isfinite(values)]
    return (float(known.mean()), len(known)) if len(known) else (math.nan, 0)
