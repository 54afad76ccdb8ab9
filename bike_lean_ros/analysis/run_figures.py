"""
Figures 3 and 4 of Peterson & Hubbard 2008 from the curves of one run.

One drawing for both sources: a simulated run (`bike-lean figures`, `sim.Run`) and a bag
(`bike-lean plot`, the curves of `bags.curves`). Figure 3: the yaw rate and the rear wheel
rate with their references; Figure 4: both torques, and the lean, steer and rider lean
angles. Benchmark signs (a positive yaw rate turns right, a negative rear wheel rate
rolls forward). What differs between the sources is only what the figures say (titles,
labels, where the legends go) and how a torque is drawn: `Labels`, made by
`of_simulation` and `of_bag`.
"""

from typing import NamedTuple

from bike_lean_ros.analysis.plotting import pyplot, save
from bike_lean_ros.core import names

# The curves a run gives (arrays of equal length, but the torques: of torque_time's).
CURVES = ('time', 'yaw_rate', 'yaw_rate_ref', 'rear_wheel_rate', 'rear_wheel_rate_ref',
          'torque_time', 'rider_lean_torque', 'rear_wheel_torque', 'lean', 'steer',
          'rider_lean')
ANGLES = ('lean', 'steer', 'rider_lean')
SIZE = (8.0, 6.4)               # [in] two panels
ZERO = {'color': '0.6', 'lw': 0.8}
BAG_SIGNS = 'benchmark signs'


class Labels(NamedTuple):
    """What Figures 3 and 4 of one source say, and how they draw its torques."""

    title_3: str
    title_4: str
    time: str                   # the time axis
    yaw_rate: str               # the legends of the measured yaw rate and wheel rate
    wheel_rate: str
    yaw_rate_axis: str
    wheel_rate_axis: str
    angles: tuple               # the legends of lean, steer and rider lean
    legends: tuple              # where the legends go: Figure 3 top, bottom, 4 top, bottom
    step_time: float = None     # [s] a grey line at the references' step (None: none)
    note: str = ''              # a line of text in Figure 3's lower panel
    torques_held: bool = False  # torques as steps held over each period
    torque_zero_line: bool = False


def axis_label(name, text=None):
    """Return an axis label: the name (or `text`) and the unit of names.UNITS."""
    return f'{text or name.replace("_", " ")} [{names.UNITS[name]}]'


def of_simulation(design_speed, step_time):
    """Return the Labels of a simulated run of the paper's scenario (lqr)."""
    return Labels(
        title_3=f'Figure 3: step to a right-hand turn (lqr at {design_speed:g} m/s); '
        'yaw rate goes +, -, + (two RHP zeros)',
        title_4='Figure 4: torques and angles of the run of Figure 3',
        time='time [s]', yaw_rate='yaw rate $\\dot\\psi$',
        wheel_rate='rear wheel rate $\\dot\\theta_R$', yaw_rate_axis=axis_label('yaw_rate'),
        wheel_rate_axis=axis_label('rear_wheel_rate'),
        angles=('lean $\\phi$', 'steer $\\delta$', 'rider lean $\\phi_R$'),
        legends=('lower right', 'upper right', 'upper right', 'upper right'),
        step_time=step_time, note='negative = forward (benchmark signs)')


def of_bag(name):
    """Return the Labels of the run recorded in the bag `name`."""
    return Labels(
        title_3=f'Figure 3 from bag {name}: yaw rate and rear wheel rate ({BAG_SIGNS})',
        title_4=f'Figure 4 from bag {name}: torques (torque_cmd, held over each step) '
        f'and angles ({BAG_SIGNS})',
        time='simulation time [s]', yaw_rate='yaw rate $\\dot\\psi$ (odom)',
        wheel_rate='rear wheel rate $\\dot\\theta_R$ (joint_states)',
        yaw_rate_axis='yaw rate [rad/s]\n(+ turns right)',
        wheel_rate_axis='rear wheel rate [rad/s]\n(negative = rolling forward)',
        angles=('lean $\\phi$ (+ right)', 'steer $\\delta$',
                'rider lean $\\phi_R$ (relative to the frame)'),
        legends=('best',) * 4, torques_held=True, torque_zero_line=True)


def curves_of_run(run):
    """Return the CURVES of a sim.Run (its torques at the stamps of its states)."""
    curves = {name: run.column(name) for name in CURVES if name != 'torque_time'}
    curves['torque_time'] = curves['time']
    return curves


def _finish(axes, step_time=None):
    """Mark the references' step (if given) and draw the grid on the panels of a figure."""
    for ax in axes:
        if step_time is not None:
            ax.axvline(step_time, color='0.8', lw=0.8, zorder=0)
        ax.grid(alpha=0.3)


def _figure_3(plt, curves, labels, path):
    """Write Figure 3: yaw rate (top) and rear wheel rate (bottom) and their references."""
    t = curves['time']
    fig, (top, bottom) = plt.subplots(2, 1, figsize=SIZE, sharex=True)
    top.plot(t, curves['yaw_rate'], label=labels.yaw_rate)
    top.plot(t, curves['yaw_rate_ref'], '--', label='reference $\\dot\\psi_{ref}$')
    top.axhline(0.0, **ZERO)
    top.set_ylabel(labels.yaw_rate_axis)
    top.set_title(labels.title_3, fontsize=10)
    top.legend(loc=labels.legends[0])
    bottom.plot(t, curves['rear_wheel_rate'], label=labels.wheel_rate)
    bottom.plot(t, curves['rear_wheel_rate_ref'], '--',
                label='reference $\\dot\\theta_{R,ref}$')
    bottom.set_ylabel(labels.wheel_rate_axis)
    bottom.set_xlabel(labels.time)
    bottom.legend(loc=labels.legends[1])
    if labels.note:
        bottom.annotate(labels.note, xy=(0.02, 0.08), xycoords='axes fraction', fontsize=8,
                        color='0.3')
    _finish((top, bottom), labels.step_time)
    save(fig, path)


def _figure_4(plt, curves, labels, path):
    """Write Figure 4: both torques (top) and the lean, steer and rider lean angles."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=SIZE, sharex=True)
    style = 'steps-post' if labels.torques_held else 'default'
    top.plot(curves['torque_time'], curves['rider_lean_torque'], drawstyle=style,
             label='rider lean torque $\\tau_{\\phi r}$')
    top.plot(curves['torque_time'], curves['rear_wheel_torque'], drawstyle=style,
             label='rear wheel torque $\\tau_{\\theta r}$')
    if labels.torque_zero_line:
        top.axhline(0.0, **ZERO)
    top.set_ylabel('torque [N m]')
    top.set_title(labels.title_4, fontsize=10)
    top.legend(loc=labels.legends[2])
    for name, label in zip(ANGLES, labels.angles):
        bottom.plot(curves['time'], curves[name], label=label)
    bottom.axhline(0.0, **ZERO)
    bottom.set_ylabel('angle [rad]')
    bottom.set_xlabel(labels.time)
    bottom.legend(loc=labels.legends[3])
    _finish((top, bottom))
    save(fig, path)


def plot_figures_3_and_4(curves, labels, paths):
    """Write Figures 3 and 4 of one run's `curves` (a mapping of CURVES) to two paths."""
    plt = pyplot()
    _figure_3(plt, curves, labels, paths[0])
    _figure_4(plt, curves, labels, paths[1])
    return list(paths)
