"""
summary.md of `bike-lean figures`: the measured numbers beside the paper's, in six tables.

Every number of ours is of `measure.measure` (computed in the run); the paper's are PAPER's.
"""

import pathlib

from bike_lean_ros.analysis.figures.paper import DESIGN_SPEED, fmt, fmt_complex, fmt_error, \
    LONG_DURATION, PAPER, PAPER_DURATION, SPEEDS, TABLE_HEADINGS
from bike_lean_ros.core import names, paths
import numpy as np


def summary_markdown(measured, step_time, sources):
    """Return summary.md: the measured numbers beside the paper's, in six tables."""
    lines = [
        '# Peterson & Hubbard 2008, reproduced',
        '',
        f'Parameters: `{_shown(sources["params"])}`; controller settings: '
        f'`{_shown(sources["controller"])}`; control and sampling rate {sources["rate"]:g} Hz. '
        'Benchmark signs (x forward, y right, z down; a positive yaw rate turns right; '
        'a negative rear wheel rate rolls forward), SI units. Every number of ours below '
        'was computed in this run.',
    ]
    lines += _gains_table(measured['gains'])
    lines += _critical_speeds_table(measured['critical_speeds'])
    lines += _pole_zero_table(measured['pole_zero_7mps'], measured['bode_7mps'])
    lines += _closed_loop_table(measured['paper_scenario'], step_time)
    lines += _torques_table(measured['torques'], sources['actuator'])
    lines += _speed_change_table(measured['speed_change'], sources['speed_change'])
    return '\n'.join(lines) + '\n'


def _shown(path):
    """Return a file as the summary names it: the package's own by its config/ name."""
    path = pathlib.Path(path).resolve()
    config = paths.config_dir().resolve()
    return f'config/{path.relative_to(config)}' if path.is_relative_to(config) else path.name


def _section(number, paper, header):
    """Return the lines that open table `number` (0-based): heading, paper's source, header."""
    columns = header.count('|') - 1
    return ['', TABLE_HEADINGS[number], '', paper, '', header, '|' + '---|' * columns]


def _entry(matrix, rows, columns, row, column):
    """Return the entry (row, column) of a matrix whose rows and columns are named."""
    return float(np.asarray(matrix)[rows.index(row), columns.index(column)])


def _gain_rows(gains):
    """Return a row per entry of K, N and F that the paper prints: ours, its, agreed."""
    tables = (('K', names.INPUTS, names.STATES), ('N', names.INPUTS, names.OUTPUTS),
              ('F', names.STATES, names.OUTPUTS))
    lines = []
    for key, rows, columns in tables:
        for (row, column), printed, decoded in PAPER[key]:
            ours = _entry(gains[key], rows, columns, row, column)
            digits = len(printed.split('.')[1]) if '.' in printed else 0
            agrees = round(abs(ours), digits) == round(decoded, digits)
            lines.append(f'| {key}[{row}, {column}] | {fmt(ours)} | `{printed}` | '
                         f'{decoded:g} | {"yes" if agrees else "**no**"} |')
    return lines


def _lobe_text(lobes, unit):
    """Return sign lobes in words: sign, start, extreme and its time of each."""
    return '; '.join(f'{lobe["sign"]} from {fmt(lobe["start"], 3)} s, extreme '
                     f'{fmt(lobe["peak"])} {unit} at {fmt(lobe["peak_time"], 3)} s'
                     for lobe in lobes)


def _sign(value):
    """Return '+', '-' or '0'."""
    return '+' if value > 0 else '-' if value < 0 else '0'


def _fell(outcome):
    """Return 'upright' or when the run fell."""
    return f'fell at {fmt(outcome["fall_time"], 3)} s' if outcome['fell'] else 'upright'


def _gains_table(gains):
    """Return table 1: the gains at 7 m/s beside Eqn 13-15, then the full K."""
    lines = _section(
        0, 'Paper: Eqn 13-15 as extracted from the PDF (every 0 and minus sign lost), decoded '
        'in test/data/peterson_hubbard_2008.json; "agrees" compares |ours| rounded '
        'to the printed decimals with the decoded magnitude.',
        '| entry [row, column] | ours (signed) | paper as extracted | paper decoded | agrees |')
    lines += _gain_rows(gains)
    k = np.asarray(gains['K'])
    return lines + [
        '',
        'Full K (rows ' + ', '.join(names.INPUTS) + '; columns ' + ', '.join(names.STATES)
        + '):',
        '',
        '```',
        *(' '.join(f'{fmt(v):>10}' for v in row) for row in k),
        '```',
    ]


def _critical_speeds_table(crit):
    """Return table 2: the weave and capsize speeds, rigid and leaning rider."""
    lines = _section(
        1, 'Paper: Meijaard et al. 2007 (test/data/whipple_benchmark.json) for the rigid '
        'rider; Peterson & Hubbard 2008, Figure 7 caption ("4.53", "6.4", read as 6.04) for '
        'the leaning rider.',
        '| model | mode | ours [m/s] | reference [m/s] | difference [m/s] |')
    for mode in ('weave', 'capsize'):
        ours = crit['rigid'][mode]
        ref = PAPER['critical_speeds_meijaard'][mode]
        lines.append(f'| rigid rider | {mode} | {fmt(ours, 10)} | {ref} (Meijaard 2007) | '
                     f'{ours - ref:.2e} |')
    for mode in ('weave', 'capsize'):
        ours = crit['leaning'][mode]
        printed, decoded = PAPER['critical_speeds_leaning'][mode]
        lines.append(f'| leaning rider | {mode} | {fmt(ours)} | {decoded:g} (printed '
                     f'"{printed}") | {fmt(ours - decoded)} |')
    return lines


def _pole_zero_table(pz, bode):
    """Return table 3: the RHP zeros and poles at 7 m/s, the Bode ends, zeros over speed."""
    low, high = pz['rhp_zero_count_over_speed']
    return _section(
        2, 'Paper: Figure 5 and its caption (two real RHP zeros and two real RHP poles at '
        '7 m/s) and the text ("these zeros remain in the RHP for all forward velocities").',
        '| quantity | ours [1/s] | paper |') + [
        f'| real RHP zeros of tau_phi_r -> yaw rate | '
        f'{", ".join(fmt(z) for z in pz["rhp_zeros"])} | two real RHP zeros |',
        f'| real RHP poles | {", ".join(fmt(p) for p in pz["rhp_poles"])} | '
        'two real RHP poles |',
        f'| all zeros | {", ".join(fmt_complex(complex(*z)) for z in pz["zeros"])} | '
        'Figure 5 (real axis to about -100) |',
        f'| all poles | {", ".join(fmt_complex(complex(*p)) for p in pz["poles"])} | '
        'Figure 5 |',
        f'| Bode at {bode["frequency_low"]:g} rad/s | {fmt(bode["magnitude_low_db"], 2)} dB, '
        f'phase {fmt(bode["phase_low_deg"], 1)} deg (phase range '
        f'{fmt(bode["phase_range_deg"][0], 1)}..{fmt(bode["phase_range_deg"][1], 1)} deg) | '
        'Figure 6 (magnitude axis -20..-100 dB) |',
        f'| number of real RHP zeros, {fmt(SPEEDS[1], 2)}..{fmt(SPEEDS[-1], 2)} m/s '
        f'({len(SPEEDS) - 1} speeds) | {low}..{high} | 2 at all speeds |',
    ]


def _closed_loop_table(paper, step_time):
    """Return table 4: the paper scenario's errors, sign sequences and final angles."""
    lines = _section(
        3, 'Paper: the text on Figures 3-4 (steady-state yaw-rate error, perfect wheel-rate '
        'tracking, yaw rate +, -, +, rider right then frame left, final lean > 0, steer > 0, '
        f'rider lean slightly < 0). The references step at {fmt(step_time, 1)} s; errors '
        'are output minus reference.',
        '| quantity | ours | paper |') + [
        f'| rear wheel rate error at {PAPER_DURATION:g} s (lqr) | '
        f'{fmt_error(paper["wheel_rate_error_8s"])} rad/s | perfect tracking |',
        f'| yaw rate error at {PAPER_DURATION:g} s (lqr) | '
        f'{fmt_error(paper["yaw_rate_error_lqr_8s"])} rad/s | a steady-state error |',
        f'| yaw rate error at {LONG_DURATION:g} s (lqr) | '
        f'{fmt_error(paper["yaw_rate_error_lqr_20s"])} rad/s | - |',
        f'| yaw rate error at {LONG_DURATION:g} s (lqi) | '
        f'{fmt_error(paper["yaw_rate_error_lqi_20s"])} rad/s | - (future work) |',
        f'| yaw rate sign sequence after the step | '
        f'{", ".join(lobe["sign"] for lobe in paper["yaw_rate_lobes"])}: '
        f'{_lobe_text(paper["yaw_rate_lobes"], "rad/s")} | +, -, + |',
        f'| steer sign sequence | '
        f'{", ".join(lobe["sign"] for lobe in paper["steer_lobes"])}: '
        f'{_lobe_text(paper["steer_lobes"], "rad")} | slight +, larger -, then + |',
        f'| first move of rider lean | {_lobe_text([paper["rider_lean_first"]], "rad")} | '
        '+ (rider leans right) |',
        f'| first move of lean | {_lobe_text([paper["lean_first"]], "rad")} | '
        '- (frame leans left) |',
    ]
    for name, expected in (('lean', '+'), ('steer', '+'), ('rider_lean', '- (slightly)')):
        value = paper['final_8s'][name]
        lines.append(f'| {name} at {PAPER_DURATION:g} s | {_sign(value)} ({fmt(value)} rad) '
                     f'| {expected} |')
    return lines


def _torques_table(torques, actuator):
    """Return table 5: the peak torques of lqr without and with actuator limits, and lqi."""
    unlimited, limited = torques['unlimited'], torques['limited']
    return _section(
        4, 'Paper: no numbers; it says the spikes of Figure 4 (torque axis about -20..20 N m) '
        'are "not achievable with any realistic actuator". Paper scenario, '
        f'{LONG_DURATION:g} s; {actuator}.',
        '| controller | peak rider lean torque [N m] | peak rear wheel torque [N m] | '
        'outcome |') + [
        f'| lqr, no limits | {fmt(unlimited["rider_lean_torque"])} | '
        f'{fmt(unlimited["rear_wheel_torque"])} | {_fell(unlimited)} |',
        f'| lqr, limits and lag | {fmt(limited["rider_lean_torque"])} | '
        f'{fmt(limited["rear_wheel_torque"])} | {_fell(limited)}, yaw rate error at '
        f'{LONG_DURATION:g} s {fmt_error(limited["yaw_rate_error_20s"])} rad/s |',
        f'| lqi, no limits | {fmt(torques["lqi"]["rider_lean_torque"])} | '
        f'{fmt(torques["lqi"]["rear_wheel_torque"])} | {_fell(torques["lqi"])} |',
    ]


def _speed_change_table(change, description):
    """Return table 6: fixed gains against gain scheduling on the speed change."""
    lines = _section(
        5, 'Paper: none (gain scheduling is its future work). scenarios/speed_change.yaml, '
        f'{description}; RMS over the samples from the step to the end of the '
        'run (or the fall).',
        '| controller | RMS yaw rate error after the step [rad/s] | final yaw rate error '
        '[rad/s] | final speed [m/s] | outcome |')
    for key, label in (('fixed', f'lqr, fixed gains of {DESIGN_SPEED:g} m/s'),
                       ('scheduled', 'scheduled lqr')):
        row = change[key]
        lines.append(f'| {label} | {fmt(row["rms_yaw_rate_error"])} | '
                     f'{fmt_error(row["final_yaw_rate_error"])} (at '
                     f'{fmt(row["final_time"], 3)} s) '
                     f'| {fmt(row["final_speed"])} | {_fell(row)} |')
    return lines
