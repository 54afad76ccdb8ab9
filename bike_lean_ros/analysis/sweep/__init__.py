"""
`bike-lean sweep SPEC.yaml --out DIR`: many ROS-free closed-loop runs on dask.distributed.

A spec file (`config/sweeps/*.yaml`) names a grid and/or a seeded Monte Carlo over the
operating speed, the design speed, the controller mode, the scenario, the turn's yaw-rate
reference and the rider's parameters::

    description: lqr and lqi over speed and design speed
    duration: 8.0                       # [s] each run (default: the scenario's)
    grid:                               # every combination of these
      speed: {from: 2.0, to: 10.0, step: 1.0}   # [m/s] or a list, or one number
      design_speed: [5.0, 7.0, 9.0]     # [m/s] (not an input of `scheduled`)
      mode: [lqr, lqi, scheduled]
      scenario: [turn]                  # `turn`, or a scenario file (relative to the spec)
      yaw_rate: [-0.2]                  # [rad/s] the turn's reference (REP 103: right)
    monte_carlo:                        # `samples` draws at every grid point
      samples: 20
      seed: 1
      rider_mass: 0.2                   # +-20 % (uniform) on the upper body's mass mBR
      hinge_height: 0.2                 # +-20 % on the hinge height hR
      rider_inertia: 0.2                # +-20 % on the upper body's inertia tensor
      speed: [4.0, 9.0]                 # an axis drawn uniformly instead of gridded

Every point is one `sim.closed_loop` run (the loop the ROS graph reproduces in lockstep)
whose figures are those of `control.tracking` over every tick; it gives one row of
`sweep.csv`. The `turn` scenario rides upright at the operating speed and at 1 s steps the
yaw-rate reference to `yaw_rate` at the same speed; a scenario file keeps its own steps with
every speed scaled so that it starts at the operating speed (without a speed axis, at its
own). The controller is designed on the nominal bicycle (`--params`) and the uncertainty is
the plant's: the question is how robust the design is to the rider it did not know. The
split stays physical: the mass and the inertia tensor (all entries scaled by one factor:
positive definite, triangle inequality kept) of the upper body change alone; the hinge
moves with the upper body riding on it (its mass centre keeps its height above the hinge),
so the hinge stays between the ground and that mass centre. Sample k is the same draw at
every grid point (common random numbers: cells differ by their inputs only).

dask.distributed runs the points: a LocalCluster of `--workers` processes of one thread by
default, or the scheduler at `--scheduler ADDRESS` (whose workers need this package). The
CSV is appended as rows arrive, so that a sweep interrupted (Ctrl-C: exit 130) or killed
resumes where it was: points already in DIR/sweep.csv are not run again. A point that fails
(an exception in its run, a worker that died) is a row with its error, never a crashed
sweep. At the end: heat maps of the upright fraction and of the yaw-rate error over
operating speed x design speed (upright.png, yaw_rate_error.png) and summary.md.

The modules: `spec` (the spec file, its points), `runs` (one point: rider, scenario,
controller, row), `rows` (sweep.csv and its directory), `cluster` (dask.distributed),
`table` (the rows as arrays, panels and cells), `heatmaps`, `summary` (summary.md) and
`command` (`cmd_sweep`). The names below are the sweep's interface.
"""

from bike_lean_ros.analysis.sweep.cluster import close, connect, run_sweep, SweepResult
from bike_lean_ros.analysis.sweep.command import cmd_sweep
from bike_lean_ros.analysis.sweep.heatmaps import cell_edges, FIGURES, write_figures
from bike_lean_ros.analysis.sweep.rows import COLUMNS, CSV_NAME, INPUT_COLUMNS, \
    prepare_output, read_rows, RESULT_COLUMNS, SPEC_NAME
from bike_lean_ros.analysis.sweep.runs import controller_of, failed_row, inputs_row, \
    perturbed, run_point, scenario_of, scenario_speed
from bike_lean_ros.analysis.sweep.spec import load_spec, MODES, Point, Spec, SweepError, TURN
from bike_lean_ros.analysis.sweep.summary import summary_markdown, SUMMARY_NAME
from bike_lean_ros.analysis.sweep.table import cells, table

__all__ = ['COLUMNS', 'CSV_NAME', 'FIGURES', 'INPUT_COLUMNS', 'MODES', 'Point',
           'RESULT_COLUMNS', 'SPEC_NAME', 'SUMMARY_NAME', 'Spec', 'SweepError', 'SweepResult',
           'TURN', 'cell_edges', 'cells', 'close', 'cmd_sweep', 'connect', 'controller_of',
           'failed_row', 'inputs_row', 'load_spec', 'perturbed', 'prepare_output',
           'read_rows', 'run_point', 'run_sweep', 'scenario_of', 'scenario_speed',
           'summary_markdown', 'table', 'write_figures']
