"""
`bike-lean figures --out DIR`: run the paper's analysis and simulations, write every file.

Checks the rate first (it must divide every run into whole control periods), then runs the
paper scenario (lqr, lqi, lqr with actuator limits; 20 s, of which Figures 3-4 show the
first 8 s) and the speed change (fixed and scheduled gains) on the ROS-free loop.
"""

import math
import pathlib
from typing import NamedTuple

from bike_lean_ros import sim
from bike_lean_ros.analysis import run_figures
from bike_lean_ros.analysis.figures.drawing import plot_controllers, plot_fig5, plot_fig6, \
    plot_fig7, plot_scheduled
from bike_lean_ros.analysis.figures.linear_analysis import bode_numbers, model_analysis
from bike_lean_ros.analysis.figures.measure import head, measure
from bike_lean_ros.analysis.figures.paper import DESIGN_SPEED, FiguresError, FILES, \
    LONG_DURATION, PAPER_DURATION
from bike_lean_ros.analysis.figures.summary import summary_markdown
from bike_lean_ros.analysis.plotting import pyplot
from bike_lean_ros.control import config, modes
from bike_lean_ros.control import scenario as scenarios
from bike_lean_ros.core import paths
from bike_lean_ros.model import catalog
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters


class Inputs(NamedTuple):
    """What the figures are made of: the files read, the bicycle, settings and scenarios."""

    params_path: str
    controller_path: str
    parameters: object          # BicycleParameters
    base: dict                  # the controller settings of the file
    rate: float                 # [Hz]
    paper: object               # the paper's scenario (write_figures runs it 20 s)
    change: object              # scenarios/speed_change


def _settings(base, rate, **overrides):
    """Return the validated settings `base` at `rate` [Hz] with `overrides`."""
    values = dict(base)
    values.update(rate=rate, **overrides)
    return config.validate(values)


def _run(model, settings, mode, scenario, rate):
    """Return the sim.Run of `mode` designed with `settings` on a scenario."""
    return sim.closed_loop(model, modes.build(model, settings, mode), scenario, rate)


def _describe(scenario, radius):
    """Describe a scenario's first step in words, e.g. '4 -> 9 m/s and 0.2 rad/s at 1 s'."""
    _, _, wheel0 = scenario.steps[0]
    time, yaw_rate, wheel = scenario.steps[1]
    return (f'{-wheel0 * radius:.3g} -> {-wheel * radius:.3g} m/s and yaw rate 0 -> '
            f'{yaw_rate:g} rad/s at {time:g} s')


def _whole_periods(duration, rate, tolerance):
    """Refuse a rate that does not divide `duration` [s] into whole control periods."""
    if abs(duration * rate - round(duration * rate)) > tolerance:
        raise FiguresError(f'rate: {rate:g} Hz does not divide {duration:g} s into '
                           'whole control periods')


def _inputs(params_path, controller_path, rate):
    """Check the rate and read the files; return the Inputs (FiguresError if unusable)."""
    rate = float(rate)
    if not (math.isfinite(rate) and rate > 0):
        raise FiguresError(f'rate: expected a positive number of Hz, got {rate!r}')
    for duration in (PAPER_DURATION, LONG_DURATION):
        _whole_periods(duration, rate, 1e-9 * duration * rate)
    if isinstance(params_path, BicycleParameters):     # a bicycle of model/catalog.py
        parameters = catalog.require_rider(params_path)
        rider = getattr(parameters, 'rider', None)
        params_path = getattr(parameters, 'name', parameters.source) + (
            f' with {rider}' if rider else '')
    else:
        params_path = str(params_path or paths.config_file('bicycle.yaml'))
        parameters = BicycleParameters.from_yaml(params_path)
    controller_path = str(controller_path or paths.config_file('controller.yaml'))
    base = config.load(controller_path)
    radius = parameters['rR']
    paper = scenarios.load(paths.config_file('scenarios/paper.yaml'), radius)
    change = scenarios.load(paths.config_file('scenarios/speed_change.yaml'), radius)
    _whole_periods(change.duration, rate, 1e-9)
    return Inputs(params_path, controller_path, parameters, base, rate, paper, change)


def _actuator_text(limited):
    """Describe the actuator limits and lag of `limited` settings in words."""
    return (f'limits {limited["torque_limits"][0]:g} N m (rider lean) and '
            f'{limited["torque_limits"][1]:g} N m (rear wheel), '
            f'{1000.0 * limited["actuator_time_constant"]:g} ms lag')


def write_figures(out_dir, params_path=None, controller_path=None, rate=200.0):
    """
    Write Figures 3-7, the two extra figures and summary.md into `out_dir`.

    `params_path` (a file, or the BicycleParameters of `catalog.load_bicycle`) and
    `controller_path` default to config/bicycle.yaml and
    config/controller.yaml; the controller file's mode and actuator switch are overridden
    per figure and its rate by `rate` [Hz]. Returns the measured numbers (a JSON-ready
    dict) plus 'files', the paths written.
    """
    given = _inputs(params_path, controller_path, rate)
    rate, radius = given.rate, given.parameters['rR']
    step_time = given.paper.step_times()[1]
    plt = pyplot()
    model = Bicycle(given.parameters)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    plain = _settings(given.base, rate, actuator_enabled=False, design_speed=DESIGN_SPEED)
    limited = _settings(given.base, rate, actuator_enabled=True, design_speed=DESIGN_SPEED)
    given.paper.duration = LONG_DURATION
    paper_runs = {
        'lqr': _run(model, plain, 'lqr', given.paper, rate),
        'lqi': _run(model, plain, 'lqi', given.paper, rate),
        'lqr_actuator': _run(model, limited, 'lqr', given.paper, rate),
    }
    change_runs = {'fixed': _run(model, plain, 'lqr', given.change, rate),
                   'scheduled': _run(model, plain, 'scheduled', given.change, rate)}
    analysis = model_analysis(model, Bicycle(given.parameters, rigid_rider=True))
    gains = modes.build(model, plain, 'lqr').gains

    # Figures 3 and 4 are the first 8 s of the 20 s run: the same steps, the same states.
    first = head(paper_runs['lqr'], PAPER_DURATION)
    run_figures.plot_figures_3_and_4(run_figures.curves_of_run(first),
                                     run_figures.of_simulation(DESIGN_SPEED, step_time),
                                     [out / FILES[0], out / FILES[1]])
    plot_fig5(plt, analysis['tf'], out / FILES[2])
    analysis['bode'] = bode_numbers(*plot_fig6(plt, analysis['tf'], out / FILES[3]))
    plot_fig7(plt, analysis, out / FILES[4])
    actuator = _actuator_text(limited)
    change_text = _describe(given.change, radius)
    plot_controllers(plt, paper_runs, actuator, out / FILES[5])
    plot_scheduled(plt, change_runs, radius, given.change.duration, change_text,
                   out / FILES[6])

    measured = measure(analysis, gains, paper_runs, step_time, change_runs,
                       given.change.step_times()[1])
    sources = {'params': given.params_path, 'controller': given.controller_path,
               'rate': rate, 'actuator': actuator, 'speed_change': change_text}
    (out / FILES[7]).write_text(summary_markdown(measured, step_time, sources))
    _write_still(first, given.parameters, out / FILES[8], rate)
    measured['files'] = [str(out / name) for name in FILES]
    return measured


def _write_still(first, parameters, path, rate):
    """Write a still of the animation (bike-lean animate): the paper's turn at its 8 s."""
    from bike_lean_ros.analysis import animation
    animation.still(animation.of_run(first), parameters, path, PAPER_DURATION,
                    title=f"the paper's run at {PAPER_DURATION:g} s (lqr, {rate:g} Hz)")


def cmd_figures(args):
    """Write the figures and summary.md; print where. ParameterError propagates (exit 2)."""
    import sys
    try:
        chosen = args.params if args.bicycle is None and args.rider is None else \
            catalog.from_arguments(args)
        measured = write_figures(args.out, chosen, args.controller_config, args.rate)
    except FiguresError as error:
        print(f'bike-lean: error: {error}', file=sys.stderr)
        return 2
    for path in measured['files']:
        print(path)
    return 0
