"""
One point of a sweep: its rider, its scenario, its controller, its run and its row.

`run_point` is what a dask worker runs: the controller designed on the nominal bicycle
(once per worker thread), the plant with the point's rider, the point's scenario through
`sim.closed_loop`, and the tracking figures of `control.tracking` over every tick. It
never raises for the run itself: a failing point is a row with its error.
"""

import math
import threading
import time

from bike_lean_ros.analysis.sweep.rows import COLUMNS
from bike_lean_ros.analysis.sweep.spec import TURN, TURN_DURATION, TURN_SPEED, \
    TURN_STEP_TIME
from bike_lean_ros.core import conventions
from bike_lean_ros.core.errors import BadInput, quote_text


def perturbed(values, rider_mass=1.0, hinge_height=1.0, rider_inertia=1.0):
    """
    Return bicycle parameter values with the rider's upper body (BR) scaled.

    `rider_mass` scales mBR; `rider_inertia` every entry of BR's inertia tensor (one factor:
    it stays positive definite and within the triangle inequality); `hinge_height` scales hR
    and moves BR's mass centre by as much, the upper body riding on the hinge, so that the
    hinge stays between the ground and that mass centre. Benchmark axes: z down, so the
    mass centre's height is -zBR.
    """
    out = dict(values)
    out['mBR'] = values['mBR'] * rider_mass
    for key in ('IBRxx', 'IBRyy', 'IBRzz', 'IBRxz'):
        out[key] = values[key] * rider_inertia
    out['hR'] = values['hR'] * hinge_height
    out['zBR'] = values['zBR'] - (out['hR'] - values['hR'])
    return out


def scenario_of(point, data, rear_wheel_radius, duration=None):
    """Return the Scenario of a point: the built-in turn, or a file's scaled to its speed."""
    from bike_lean_ros.control import scenario as scenarios
    if point.scenario == TURN:
        speed = TURN_SPEED if point.speed is None else point.speed
        data = {'signs': conventions.REP103,
                'duration': TURN_DURATION if duration is None else duration,
                'initial': {'speed': speed},
                'steps': [{'time': 0.0, 'yaw_rate': 0.0, 'speed': speed},
                          {'time': TURN_STEP_TIME, 'yaw_rate': point.yaw_rate}]}
        return scenarios.parse(data, rear_wheel_radius, source=TURN)
    play = scenarios.parse(data, rear_wheel_radius, source=point.scenario)
    if duration is not None:
        play.duration = duration
    if point.speed is not None:
        start = play.initial.get('rear_wheel_rate') or play.steps[0][2]
        if not start:
            raise ValueError(f'{point.scenario}: starts at rest; no speed to scale')
        scale = -point.speed / rear_wheel_radius / start
        play.initial = dict(play.initial, rear_wheel_rate=start * scale)
        play.steps = [(t, yaw, wheel * scale) for t, yaw, wheel in play.steps]
    return play


def scenario_speed(point, data, rear_wheel_radius):
    """Return the operating speed [m/s] of a point (a file's own initial speed if none)."""
    if point.speed is not None:
        return point.speed
    if point.scenario == TURN:
        return TURN_SPEED
    play = scenario_of(point, data, rear_wheel_radius)
    return -(play.initial.get('rear_wheel_rate') or play.steps[0][2]) * rear_wheel_radius


_local = threading.local()     # per worker thread: the nominal model and its controllers


def controller_of(context, point):
    """Return the controller of a point, designed once per worker thread (nominal bicycle)."""
    from bike_lean_ros.control import modes
    from bike_lean_ros.model.bicycle import Bicycle
    from bike_lean_ros.model.parameters import BicycleParameters
    cache = getattr(_local, 'cache', None)
    if cache is None or cache['id'] != context['id']:
        nominal = Bicycle(BicycleParameters(context['parameters'], source='--params',
                                            measured=context.get('measured', False)))
        cache = _local.cache = {'id': context['id'], 'nominal': nominal, 'controllers': {}}
    key = (point.mode, point.design_speed)
    if key not in cache['controllers']:
        settings = dict(context['settings'], mode=point.mode)
        if point.design_speed is not None:
            settings['design_speed'] = point.design_speed
        cache['controllers'][key] = modes.build(cache['nominal'], settings)
    return cache['controllers'][key]


def run_point(point, context):
    """
    Run one point; return its row (a dict of COLUMNS). Never raises for the run itself.

    `context`: {'id', 'parameters' (nominal values), 'settings' (controller), 'scenarios'
    (label -> file data), 'duration', 'measured' (a bicycle of the field's data set: its
    measured inertias may break the triangle inequality)}. An exception in the run is the
    row's error; a run whose integration failed is fallen and carries the integrator's
    message.
    """
    from bike_lean_ros import sim
    from bike_lean_ros.control.tracking import Tracking
    from bike_lean_ros.model.bicycle import Bicycle
    from bike_lean_ros.model.parameters import BicycleParameters
    values = context['parameters']
    row = inputs_row(point, values, context)
    started = time.perf_counter()
    try:
        controller = controller_of(context, point)
        plant_values = perturbed(values, point.rider_mass, point.hinge_height,
                                 point.rider_inertia)
        model = Bicycle(BicycleParameters(plant_values, source=f'point {point.key}',
                                          measured=context.get('measured', False)))
        play = scenario_of(point, context['scenarios'].get(point.scenario), values['rR'],
                           context['duration'])
        tracking = Tracking()
        index = [sim.CSV_COLUMNS.index(name) for name in (
            'yaw_rate', 'rear_wheel_rate', 'yaw_rate_ref', 'rear_wheel_rate_ref',
            'rider_lean_torque', 'rear_wheel_torque')]
        iy, iw, iyr, iwr, it0, it1 = index

        def take(r):
            tracking.update(r[iy], r[iw], (r[iyr], r[iwr]), (r[it0], r[it1]))
        result = sim.closed_loop(model, controller, play, context['settings']['rate'],
                                 on_row=take, keep_rows=False)
    except Exception as error:     # a failing point is a row, never a crashed sweep
        row.update({'error': f'{type(error).__name__}: {" ".join(str(error).split())}'[:400],
                    'run_time [s]': time.perf_counter() - started})
        return row
    row.update({
        'upright': int(not result.fallen),
        'fall_time [s]': math.nan if result.fall_time is None else result.fall_time,
        'yaw_rate_error_rms [rad/s]': tracking.rms_yaw_rate_error,
        'yaw_rate_error_final [rad/s] (REP 103)': conventions.rep103_value(
            'yaw_rate', tracking.final_yaw_rate_error),
        'peak_rider_lean_torque [N m]': tracking.peak_rider_lean_torque,
        'peak_rear_wheel_torque [N m]': tracking.peak_rear_wheel_torque,
        'ticks': tracking.ticks,
        'run_time [s]': time.perf_counter() - started,
        'error': result.failure or '',
    })
    return row


def inputs_row(point, values, context):
    """Return the input columns of a point's row (results empty)."""
    data = context['scenarios'].get(point.scenario)
    try:
        speed = scenario_speed(point, data, values['rR'])
    except (ValueError, BadInput):
        speed = math.nan
    row = dict.fromkeys(COLUMNS, '')
    row.update({
        'point': point.key, 'speed [m/s]': speed,
        'design_speed [m/s]': '' if point.design_speed is None else point.design_speed,
        'mode': point.mode, 'scenario': point.scenario,
        'yaw_rate [rad/s] (REP 103)': '' if point.yaw_rate is None else point.yaw_rate,
        'sample': point.sample, 'rider_mass [kg]': values['mBR'] * point.rider_mass,
        'hinge_height [m]': values['hR'] * point.hinge_height,
        'rider_inertia_scale': point.rider_inertia,
    })
    return row


def failed_row(point, values, context, message):
    """Return the row of a point whose task failed outside the run (a worker that died)."""
    row = inputs_row(point, values, context)
    row['error'] = quote_text(' '.join(message.split()), 400)
    return row
