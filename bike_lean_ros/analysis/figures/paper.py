"""
The paper's numbers, the constants of its figures, and how summary.md prints a number.

PAPER holds the numbers of Peterson & Hubbard 2008 as printed and as decoded
(test/data/peterson_hubbard_2008.json) and the benchmark's critical speeds (Meijaard et
al. 2007); everything of ours beside them is computed in the run.
"""

from bike_lean_ros.core import names
from bike_lean_ros.core.errors import BadInput
import numpy as np

# The paper's numbers as printed and as decoded (test/data/peterson_hubbard_2008.json:
# its PDF extraction lost every digit 0 and every minus sign), and the benchmark's critical
# speeds (Meijaard et al. 2007, test/data/whipple_benchmark.json).
PAPER = {
    # Eqn 13: the non-zero magnitudes of K's tau_phi_r row, state order of names.STATES
    # without rear_wheel_rate; then K's tau_theta_r entry on rear_wheel_rate.
    'K': (
        (('rider_lean_torque', 'lean'), '185.2', 185.2),
        (('rider_lean_torque', 'steer'), '95.9', 95.9),
        (('rider_lean_torque', 'rider_lean'), '12.4', 120.4),
        (('rider_lean_torque', 'lean_rate'), '5.8', 5.8),
        (('rider_lean_torque', 'steer_rate'), '7.9', 7.9),
        (('rider_lean_torque', 'rider_lean_rate'), '34.8', 34.8),
        (('rear_wheel_torque', 'rear_wheel_rate'), '1.', 10.0),
    ),
    # Eqn 14: N[rider_lean_torque, yaw_rate]; Eqn 15: F's yaw-rate column and wheel entry.
    'N': ((('rider_lean_torque', 'yaw_rate'), '1.87', 10.87),),
    'F': (
        (('lean', 'yaw_rate'), '.734', 0.734),
        (('steer', 'yaw_rate'), '.153', 0.153),
        (('rider_lean', 'yaw_rate'), '.262', 0.262),
        (('rear_wheel_rate', 'rear_wheel_rate'), '1', 1.0),
    ),
    'critical_speeds_leaning': {'weave': ('4.53', 4.53), 'capsize': ('6.4', 6.04)},
    'critical_speeds_meijaard': {'weave': 4.2923825363, 'capsize': 6.0242620154},
}

DESIGN_SPEED = 7.0          # [m/s], the paper's linearization speed
LONG_DURATION = 20.0        # [s], the paper scenario extended for the steady state
PAPER_DURATION = 8.0        # [s], Figures 3-4
SPEEDS = np.linspace(0.0, 10.0, 201)   # [m/s], Figure 7
FREQUENCIES = np.logspace(-3.0, 3.0, 1201)  # [rad/s], Figure 6
REAL_TOLERANCE = 1e-9       # |imaginary part| below which an eigenvalue counts as real
SIGN_TOLERANCE = 1e-4       # [rad/s or rad], smaller values do not start a new sign lobe
RIDER_DOMINATED = 0.9       # rider_lean share of an eigenvector's angles for the rider pair
MIXED = 0.5                 # a capsize eigenvector with a larger rider_lean share is mixed

# The states of the lateral A of linear.lean_torque_to_yaw_rate (the wheel rate removed).
LATERAL = tuple(n for n in names.STATES if n != 'rear_wheel_rate')

FILES = (
    'fig3_yaw_rate_and_wheel_rate.png', 'fig4_torques_and_angles.png', 'fig5_pole_zero.png',
    'fig6_bode.png', 'fig7_eigenvalues_vs_speed.png', 'fig_controllers.png',
    'fig_scheduled.png', 'summary.md', 'fig_turn_still.png',
)
TABLE_HEADINGS = (
    '## 1. Gains at 7 m/s',
    '## 2. Critical speeds',
    '## 3. Right-half-plane zeros and poles at 7 m/s',
    '## 4. Closed loop on the paper scenario',
    '## 5. Peak torques without and with actuator limits',
    '## 6. Speed change: fixed gains against gain scheduling',
)


class FiguresError(BadInput):
    """An option of write_figures that cannot be used; the message says why."""


def fmt(value, digits=4):
    """Format a number as it appears in summary.md (fixed point, `digits` decimals)."""
    return f'{value:.{digits}f}'


def fmt_error(value):
    """Format an error as it appears in summary.md (three significant digits, exponent)."""
    return f'{value:.3e}'


def fmt_complex(value, digits=4):
    """Format a complex number as summary.md does ('a +- bj'; a real one as a number)."""
    if abs(value.imag) <= REAL_TOLERANCE:
        return fmt(value.real, digits)
    return f'{fmt(value.real, digits)} {"+-"[value.imag < 0]} {fmt(abs(value.imag), digits)}j'
