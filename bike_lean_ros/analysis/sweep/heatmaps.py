"""
A sweep's heat maps: the upright fraction and the yaw-rate error over the speeds.

upright.png and yaw_rate_error.png: one panel per (mode, scenario), operating speed across
and design speed up (the schedule's gains one row), each cell from midway to midway
between the sweep's values, with its value written in it where the grid is small.
"""

import math
import pathlib
from typing import Callable, NamedTuple

from bike_lean_ros.analysis.sweep.table import cells, panels

FIGURES = ('upright.png', 'yaw_rate_error.png')
MAX_LABELLED_CELLS = 150        # a panel of more cells carries no numbers
MISSING = '0.85'                # the grey of a cell without a value


class HeatMap(NamedTuple):
    """What one heat-map figure shows: the value of a cell and how it is coloured."""

    title: str
    value: Callable             # the row indices of one cell -> its value
    colour: str                 # a matplotlib colormap
    label: str                  # of the colour bar
    vmin: float = None
    vmax: float = None
    norm: object = None         # a matplotlib Normalize, in place of vmin and vmax


def cell_edges(centres):
    """Return the cell edges around sorted cell centres (midpoints; ends half a gap out)."""
    import numpy as np
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    middle = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - middle[0]], middle, [2 * centres[-1] - middle[-1]]])


def _label_cells(ax, image, cmap, found, y):
    """Write each cell's value in it: dark text on light cells, white on dark ones."""
    import numpy as np
    for (d, s), v in np.ndenumerate(found.grid):
        if found.counts[d, s] and np.isfinite(v):
            r, g, b, _ = cmap(image.norm(v))        # the luminance of the cell
            light = 0.299 * r + 0.587 * g + 0.114 * b > 0.5
            ax.text(found.speeds[s], y[d], f'{v:.2g}', ha='center', va='center',
                    fontsize=7, color='black' if light else 'white')


def _panel(plt, ax, data, panel, heat_map):
    """Draw one (mode, scenario) panel; return its image (for the colour bar)."""
    import numpy as np
    mode, scenario, mask = panel
    found = cells(data, mask, heat_map.value)
    cmap = plt.get_cmap(heat_map.colour).copy()
    cmap.set_bad(MISSING)
    scheduled = not np.isfinite(found.designs).all()
    y = np.zeros(1) if scheduled else found.designs
    norm = heat_map.norm
    # Cells from midway to midway between the values: a grid need not be even.
    image = ax.pcolormesh(cell_edges(found.speeds), cell_edges(y),
                          np.ma.masked_invalid(found.grid), cmap=cmap,
                          vmin=None if norm else heat_map.vmin,
                          vmax=None if norm else heat_map.vmax, norm=norm)
    if found.grid.size <= MAX_LABELLED_CELLS:
        _label_cells(ax, image, cmap, found, y)
    ax.set_xlabel('operating speed [m/s]')
    if scheduled:
        ax.set_yticks([0.0], ['schedule'])
        ax.set_ylabel('gains')
    else:
        ax.set_ylabel('design speed [m/s]')
    samples = int(found.counts.max()) if found.counts.size else 0
    runs = f' ({samples} runs a cell)' if samples > 1 else ''
    ax.set_title(f'{mode}, {scenario}{runs}', fontsize=10)
    return image


def _heat_maps(plt, data, path, heat_map):
    """Write one heat-map figure: a panel per (mode, scenario), three a row."""
    groups = panels(data)
    columns = min(3, len(groups))
    rows_n = math.ceil(len(groups) / columns)
    fig, axes = plt.subplots(rows_n, columns, figsize=(4.6 * columns + 1.2, 3.9 * rows_n),
                             squeeze=False, constrained_layout=True)
    image = None
    for ax in axes.flat[len(groups):]:
        ax.set_visible(False)
    for ax, panel in zip(axes.flat, groups):
        image = _panel(plt, ax, data, panel, heat_map)
    if image is not None:
        fig.colorbar(image, ax=axes, label=heat_map.label, shrink=0.9)
    fig.suptitle(heat_map.title, fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(data, out, title):
    """Write upright.png and yaw_rate_error.png of a sweep's table into `out`."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.colors import LogNorm
    import matplotlib.pyplot as plt
    import numpy as np
    upright = data['upright']
    rms = data['yaw_rate_error_rms [rad/s]']
    known = np.isfinite(upright)
    out = pathlib.Path(out)
    _heat_maps(plt, data, out / FIGURES[0], HeatMap(
        f'upright fraction: {title}',
        lambda rows: np.mean(upright[rows][known[rows]]) if known[rows].any() else math.nan,
        'RdYlGn', 'upright fraction (runs that did not fall)', 0.0, 1.0))
    good = known & (upright == 1) & np.isfinite(rms) & (rms > 0)
    finite = rms[good]
    norm = (LogNorm(max(finite.min(), 1e-6), max(finite.max(), finite.min() * 10))
            if finite.size else None)
    _heat_maps(plt, data, out / FIGURES[1], HeatMap(
        f'yaw-rate error RMS of the runs upright: {title}',
        lambda rows: float(np.median(rms[rows][good[rows]])) if good[rows].any()
        else math.nan,
        'viridis', 'median yaw-rate error RMS [rad/s] (grey: none upright)', norm=norm))
    return [out / name for name in FIGURES]
