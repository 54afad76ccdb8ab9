"""
Figures 3-7 of Peterson & Hubbard 2008, two figures past the paper, and a Markdown summary.

`write_figures(out_dir)` runs the linear analysis and the closed-loop simulations of the
ROS-free library and writes, into `out_dir`:

- fig3_yaw_rate_and_wheel_rate.png: the paper scenario (lqr), yaw rate and rear wheel rate;
- fig4_torques_and_angles.png: the same run, both torques and the lean, steer and rider
  lean angles;
- fig5_pole_zero.png: poles and zeros of tau_phi_r -> yaw rate at 7 m/s;
- fig6_bode.png: the frequency response of that transfer function;
- fig7_eigenvalues_vs_speed.png: the eigenvalues of the leaning-rider model over speed;
- fig_controllers.png: lqr, lqi and lqr with actuator limits on the paper scenario, 20 s;
- fig_scheduled.png: fixed 7 m/s gains against gain scheduling on scenarios/speed_change;
- summary.md: the measured numbers beside the paper's;
- fig_turn_still.png: a still of `bike-lean animate` of the paper's run at 8 s.

Every number in the summary is computed in the run; the paper's numbers are the decoded
values of test/data/peterson_hubbard_2008.json (`paper.PAPER`). Benchmark signs and
SI units throughout: x forward, y right, z down, a positive yaw rate turns right.

The modules: `paper` (the paper's numbers, the constants, number formats), `linear_analysis`
(transfer function, response, modes), `measure` (summary.md's numbers), `drawing`
(Figures 5-7 and the two extra; Figures 3-4 are `analysis.run_figures`'), `summary`
(summary.md) and `command` (`write_figures`, `cmd_figures`). The names below are the
interface.
"""

from bike_lean_ros.analysis.figures.command import cmd_figures, write_figures
from bike_lean_ros.analysis.figures.linear_analysis import classify_modes, frequency_response
from bike_lean_ros.analysis.figures.measure import sign_lobes
from bike_lean_ros.analysis.figures.paper import DESIGN_SPEED, FiguresError, FILES, fmt, \
    fmt_error, PAPER, TABLE_HEADINGS
from bike_lean_ros.analysis.figures.summary import summary_markdown

__all__ = ['DESIGN_SPEED', 'FILES', 'FiguresError', 'PAPER', 'TABLE_HEADINGS',
           'classify_modes', 'cmd_figures', 'fmt', 'fmt_error', 'frequency_response',
           'sign_lobes', 'summary_markdown', 'write_figures']
