"""Items 1-3 and 7: the state derivative, the ROS-free runs, and how cost grows."""

import math
import time

from bike_lean_ros import sim
from bike_lean_ros.bench.common import best_per_call, DESIGN_SPEED, FREE_DT, FREE_DURATION, \
    FREE_SPEED, log, PAPER_DURATION, PAPER_REPEATS, paper_scenario, row, timed
from bike_lean_ros.control import modes
from bike_lean_ros.control.lqr import design_lqr
from bike_lean_ros.core import names
from bike_lean_ros.model import _generated_eom as eom
from bike_lean_ros.model import linear
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.layout import CONFIG_COORDINATES
import control
import numpy as np


# -- 1. the state derivative ---------------------------------------------------------------
def lambdified_terms():
    """
    Lambdify the generated terms from a fresh derivation, with common subexpressions.

    Returns the same functions, signatures and outputs (the non-zero entries, in the same
    order) as `_generated_eom.build(math...)`, but made by `sympy.lambdify(..., cse=True)`
    from `codegen.generate_eom.derive()`, and the seconds that derivation and lambdify took.
    """
    import sympy as sm
    from bike_lean_ros.codegen import generate_eom as gen

    start = time.perf_counter()
    model = gen.derive()
    derived = time.perf_counter()
    matrices = dict(zip(model['keys'], model['dynamics']))
    p = [sm.Symbol(n) for n in gen.PARAMETER_NAMES]
    yaw, lean, pitch, steer, rider = (sm.Symbol(n) for n in (
        'yaw', 'lean', 'pitch', 'steer', 'rider_lean'))
    configuration = [yaw, lean, pitch, steer, rider]
    rates = [sm.Symbol(n + '_d') for n in gen.COORDINATES]

    def entries(keys, nonzero):
        flat = [e for k in keys for e in matrices[k]]
        return [flat[i] for i in nonzero]

    def make(args, expressions):
        return sm.lambdify(args, expressions, modules='math', cse=True)

    height, slope = model['holonomic']
    terms = {
        'configuration_terms': make(configuration + [p], entries(
            ('J', 'K', 'constraint_matrix'), eom.CONFIGURATION_NONZERO)),
        'velocity_terms': make(configuration + rates + [p], entries(
            ('force_terms', 'constraint_rate'), eom.VELOCITY_NONZERO)),
        'holonomic': make([lean, pitch, steer, p], [height[0], slope[0]]),
        'heights': make([lean, pitch, steer, rider, p], list(model['heights'])),
    }
    return terms, derived - start, time.perf_counter() - derived


def sample_state(model, speed=DESIGN_SPEED):
    """Return a state with every paper state non-zero (a turn at `speed`)."""
    state = model.upright_state(speed)
    for name, value in (('lean', 0.05), ('steer', 0.02), ('rider_lean', -0.03),
                        ('lean_rate', 0.1), ('steer_rate', -0.2), ('rider_lean_rate', 0.05),
                        ('yaw', 0.3)):
        state[names.FULL_STATE_INDEX[name]] = value
    return state


def bench_state_derivative(model, number=2000, repeats=7):
    """Item 1: rows for the state derivative and the generated terms alone."""
    log('1. state derivative against sympy.lambdify(cse=True) of a fresh derivation')
    reference, derive_s, lambdify_s = lambdified_terms()
    # The reference evaluates lambdify's terms in the Python elimination (complex-step
    # capable, the model's reference path); ours is the call users make: compiled.
    python_model = Bicycle(model.parameters, rigid_rider=model.rigid_rider, compiled=False)
    reference_model = Bicycle(model.parameters, rigid_rider=model.rigid_rider, compiled=False,
                              terms=reference)
    state = sample_state(model)
    torques = (1.0, 0.5)
    ours = model.state_derivative(state, torques)
    theirs = reference_model.state_derivative(state, torques)

    def call_ours():
        model.state_derivative(state, torques)

    def call_python():
        python_model.state_derivative(state, torques)

    def call_reference():
        reference_model.state_derivative(state, torques)
    t_ours, t_python, t_ref = best_per_call((call_ours, call_python, call_reference), number,
                                            repeats)
    agreement = float(np.max(np.abs(ours - theirs)) / np.max(np.abs(ours)))
    agreement = ('bitwise identical results' if agreement == 0.0 else
                 f'results agree to {agreement:.1e} (relative)')

    # The generated terms alone, at the same configuration and rates.
    q, rates = model.rates(state)
    c = list(CONFIG_COORDINATES)
    config_args = q[c].tolist()
    rate_args = rates.tolist()
    p = model.parameters.as_tuple
    gen = model.terms

    def terms(table):
        def evaluate():
            table['configuration_terms'](*config_args, p)
            table['velocity_terms'](*config_args, *rate_args, p)
        return evaluate
    g_ours, g_ref = best_per_call((terms(gen), terms(reference)), number, repeats)
    best = f'best of {repeats} x {number} calls, interleaved'
    return [
        row('1', 'state derivative, one call (`Bicycle.state_derivative`)', t_ours * 1e6, 'us',
            'the terms from `sympy.lambdify(cse=True)` of `derive()` in the same numeric '
            'elimination, in Python', t_ref * 1e6,
            note=f'{best}; compiled with numba; {agreement}; the Python path with our '
            f'terms (complex step) {t_python * 1e6:.1f} us; target < 50 us'),
        row('1', 'generated terms only (configuration + velocity terms)', g_ours * 1e6, 'us',
            'the same terms from `sympy.lambdify(cse=True)`', g_ref * 1e6,
            note=f'{best}; derive() took {derive_s:.1f} s, lambdify {lambdify_s:.1f} s'),
    ]


# -- 2. and 3. ROS-free simulation ---------------------------------------------------------
def bench_paper_scenario(model, settings, parameters, duration=PAPER_DURATION,
                         schedule=True):
    """Item 2: the paper scenario without ROS, one LQR design, the gain schedule."""
    log(f'2. the {duration:g} s paper scenario without ROS (lqr, '
        f'{settings["rate"]:g} Hz), LQR design, gain schedule')
    rate = settings['rate']
    controller = modes.build(model, settings)
    runs = [timed(lambda: sim.closed_loop(model, controller, paper_scenario(
        parameters, duration), rate)) for _ in range(PAPER_REPEATS)]
    wall, result = min(runs, key=lambda run: run[0])
    ticks = len(result.rows) - 1
    rows = [
        row('2', f'paper scenario without ROS ({duration:g} s, lqr at {rate:g} Hz), wall time',
            wall, 's', 'real time (simulated time)', duration,
            note=f'best of {PAPER_REPEATS}; {ticks} ticks, {wall / ticks * 1e3:.3f} ms per tick; '
            f'{"FELL" if result.fallen else "upright"}'),
        row('2', 'paper scenario without ROS, multiple of real time', duration / wall,
            'x real time', 'target (not measured)', 100.0),
    ]
    repeats = 5
    design, bare = [], []
    for _ in range(repeats):
        seconds, lm = timed(lambda: linear.linearize(model, DESIGN_SPEED))
        seconds_design, _ = timed(lambda: design_lqr(lm, settings['output_weights'],
                                                     settings['input_weights']))
        design.append(seconds + seconds_design)
        q = np.diag(settings['output_weights'])
        qx = lm.G.T @ q @ lm.G
        bare.append(timed(lambda: control.lqr(lm.A, lm.B, qx, np.diag(
            settings['input_weights'])))[0])
    one = min(design)
    rows.append(row('2', f'one LQR design at {DESIGN_SPEED:g} m/s (linearize + design_lqr)',
                    one * 1e3, 'ms', "`control.lqr` alone on the same A, B, G'QG, R",
                    min(bare) * 1e3, note=f'best of {repeats}'))
    if schedule:
        points = int(settings['schedule_speeds'][2])
        wall_schedule, gains = timed(lambda: modes.design_schedule(model, settings))
        rows.append(row('2', f'gain schedule, {points} points (`modes.design_schedule`)',
                        wall_schedule, 's', f'{points} x one LQR design (above)',
                        points * one, note=f'{len(gains)} designs'))
    return rows, {'paper_wall': wall, 'paper_ticks': ticks}


def bench_torque_free(parameters, duration=FREE_DURATION, dt=FREE_DT):
    """Item 3: the torque-free rigid-rider run."""
    log(f'3. {duration:g} s torque-free simulation (rigid rider, {FREE_SPEED:g} m/s, '
        f'dt {dt:g} s)')
    model = Bicycle(parameters, rigid_rider=True)
    state = model.upright_state(FREE_SPEED)
    state[names.FULL_STATE_INDEX['lean_rate']] = 0.1
    wall, result = timed(lambda: sim.run(model, state, duration, dt))
    energy = result.column('energy')
    drift = float(np.ptp(energy) / abs(energy[0]))
    return [row('3', f'torque-free simulation ({duration:g} s, rigid rider at {FREE_SPEED:g} '
                f'm/s, dt {dt:g} s), wall time', wall, 's', 'real time (simulated time)',
                duration, note=f'from lean rate 0.1 rad/s; energy drift {drift:.1e}; '
                f'{duration / wall:.1f}x real time')]


# -- 7. how cost grows ---------------------------------------------------------------------
def growth_points(grid):
    """Return the (rate [Hz], duration [s]) points of a growth grid: the full product."""
    return [(rate, duration) for rate in grid['rates'] for duration in grid['durations']]


def bench_growth(model, settings, parameters, grid):
    """Item 7: the ROS-free paper scenario over control rates and durations."""
    points = growth_points(grid)
    log(f'7. how cost grows: {len(points)} runs of the ROS-free paper scenario '
        f'({sum(r * d for r, d in points):.0f} ticks in all)')
    measured = []
    for rate, duration in points:
        controller = modes.build(model, dict(settings, rate=rate))
        log(f'   {rate:g} Hz, {duration:g} s')
        wall, result = timed(lambda: sim.closed_loop(model, controller, paper_scenario(
            parameters, duration), rate))
        measured.append({'rate': rate, 'duration': duration,
                         'ticks': len(result.rows) - 1, 'wall': wall,
                         'fallen': bool(result.fallen)})
    base = min(measured, key=lambda m: (m['ticks'], m['rate']))
    per_tick = base['wall'] / base['ticks']
    rows = []
    for m in measured:
        note = (f'{m["ticks"]} ticks, {m["wall"] / m["ticks"] * 1e3:.3f} ms per tick, '
                f'{m["duration"] / m["wall"]:.1f}x real time'
                + ('; FELL' if m['fallen'] else ''))
        rows.append(row('7', f'growth: {m["rate"]:g} Hz, {m["duration"]:g} s simulated',
                        m['wall'], 's', f'{base["rate"]:g} Hz, {base["duration"]:g} s run '
                        'scaled by ticks', per_tick * m['ticks'], note=note))
    grid_note = (f'grid: every rate of {", ".join(f"{r:g}" for r in grid["rates"])} Hz '
                 f'at every duration of {", ".join(f"{d:g}" for d in grid["durations"])} s '
                 f'({sum(m["ticks"] for m in measured)} ticks in all)')
    return rows, measured, grid_note


def _plain(value, _=None):
    return f'{value:g}'


def _plain_minor(value, _=None):
    # Label the 2 and 5 of each decade only, so that labels never crowd.
    leading = round(value / 10 ** math.floor(math.log10(value))) if value > 0 else 0
    return f'{value:g}' if leading in (2, 5) else ''


def plot_growth(measured, path, title=''):
    """Write the log-log PNG of wall time against simulated ticks."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib import ticker

    fig, ax = plt.subplots(figsize=(7.5, 5.2), dpi=120)
    base = min(measured, key=lambda m: (m['ticks'], m['rate']))
    ticks = np.array([m['ticks'] for m in measured], dtype=float)
    span = np.array([ticks.min() / 1.5, ticks.max() * 1.5])
    ax.plot(span, span * base['wall'] / base['ticks'], color='0.6', linestyle='--',
            label=f'proportional to ticks (through {base["rate"]:g} Hz, '
            f'{base["duration"]:g} s)')
    for index, rate in enumerate(sorted({m['rate'] for m in measured})):
        chosen = sorted((m for m in measured if m['rate'] == rate), key=lambda m: m['ticks'])
        ax.plot([m['ticks'] for m in chosen], [m['wall'] for m in chosen], marker='os^D'[
            index % 4], color=f'C{index}', label=f'{rate:g} Hz control rate', markersize=7)
        # Equal tick counts meet (100 Hz x 80 s = 1000 Hz x 8 s): label the odd series
        # below right, the even ones above left.
        below = index % 2 == 0
        for m in chosen:
            ax.annotate(f'{m["duration"]:g} s', (m['ticks'], m['wall']),
                        textcoords='offset points', xytext=(6, -12) if below else (-6, 6),
                        ha='left' if below else 'right', fontsize=8, color=f'C{index}')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f'{v:,.0f}'))
    ax.xaxis.set_minor_formatter(ticker.NullFormatter())
    ax.yaxis.set_major_formatter(ticker.FuncFormatter(_plain))
    ax.yaxis.set_minor_formatter(ticker.FuncFormatter(_plain_minor))
    ax.set_xlabel('simulated control ticks (rate [Hz] x duration [s]; labels: duration)')
    ax.set_ylabel('wall time [s]')
    ax.set_title('ROS-free paper scenario (lqr): cost against simulated ticks'
                 + (f'\n{title}' if title else ''), fontsize=10)
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=8, loc='upper left')
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
