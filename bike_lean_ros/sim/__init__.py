"""
The ROS-free simulation: the plant's step, and the closed loop that the ROS graph reproduces.

- `plant`: `Plant` (one control period of the nonlinear model, DOP853, torques held),
  `initial_state`, the fall limits and tolerances;
- `loop`: `run` (a controller at a rate), `closed_loop` (a scenario), `Run` (the result);
- `columns`: `CSV_COLUMNS`, `record` (one row), the CSV header and lines.

The names below are the package's interface: `from bike_lean_ros import sim`, then
`sim.closed_loop(...)`.
"""

from bike_lean_ros.sim.columns import CSV_COLUMNS, csv_header, csv_line, record
from bike_lean_ros.sim.loop import check_steps, closed_loop, measured_outputs, \
    paper_states, Run, run
from bike_lean_ros.sim.plant import ATOL, DEFAULT_LEAN_LIMIT, DEFAULT_RIDER_LEAN_LIMIT, \
    initial_state, Plant, RTOL

__all__ = ['ATOL', 'CSV_COLUMNS', 'DEFAULT_LEAN_LIMIT', 'DEFAULT_RIDER_LEAN_LIMIT', 'Plant',
           'RTOL', 'Run', 'check_steps', 'closed_loop', 'csv_header', 'csv_line',
           'initial_state', 'measured_outputs', 'paper_states', 'record', 'run']
