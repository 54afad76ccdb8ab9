"""`bike-lean linearize`, `design` and `envelope`: the linear model and the controller."""

import math

from bike_lean_ros.core.arguments import UsageError


def load_parameters(args):
    """Load and check --params (numpy-free: a bad file is answered fast)."""
    from bike_lean_ros.model import catalog
    return catalog.from_arguments(args)


def load_model(args, parameters=None, controlled=False):
    """
    Build the bicycle model of --params or --bicycle/--rider (and --rigid-rider).

    A bicycle without a rider (a Whipple bicycle of the catalogue) has its rider lean
    locked; under a controller, which leans the rider, it is refused (ParameterError).
    """
    parameters = load_parameters(args) if parameters is None else parameters
    from bike_lean_ros.model import catalog
    from bike_lean_ros.model.bicycle import Bicycle
    if controlled:
        catalog.require_rider(parameters)
    rigid = getattr(args, 'rigid_rider', False) or not parameters.has_rider
    return Bicycle(parameters, rigid_rider=rigid)


def _matrix(m):
    import numpy as np
    return np.asarray(m, dtype=float).tolist()


def _json(value):
    """JSON text of a result, with null for nan and inf (which JSON does not have)."""
    import json

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v
    return json.dumps(clean(value))


def cmd_linearize(args):
    """Print A, B, G and the eigenvalues (and with --rigid-rider M, C1, K0, K2)."""
    import json

    from bike_lean_ros.model import linear
    import numpy as np
    model = load_model(args)
    result = linear.linearize(model, args.speed, steer_torque=args.steer_torque).as_dict()
    if model.rigid_rider:
        result.update({k: _matrix(v) for k, v in linear.canonical_form(model).items()})
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    np.set_printoptions(precision=6, suppress=True, linewidth=120)
    print(f'speed {args.speed} m/s, states {", ".join(result["states"])}; inputs '
          f'{", ".join(result["inputs"])}')
    _print_matrices(result, ('A', 'B', 'G', 'M', 'C1', 'K0', 'K2'), 'eigenvalues',
                    'eigenvalues', 10)
    return 0


def _print_matrices(result, keys, eigenvalues, title, digits):
    """Print the matrices of `keys` that the result has, then its eigenvalues [1/s]."""
    import numpy as np
    for key in keys:
        if key in result:
            print(f'{key} =\n{np.array(result[key])}')
    print(f'{title} [1/s]:')
    for re_, im in result[eigenvalues]:
        print(f'  {re_: .{digits}f} {im:+.{digits}f}j')


def load_controller_settings(args):
    """Load --controller-config, with --controller overriding its mode (and --rate)."""
    from bike_lean_ros.control import config
    settings = config.load(args.controller_config)
    if getattr(args, 'controller', None):
        settings['mode'] = args.controller
    if getattr(args, 'rate', None) is not None:
        settings = config.validate(dict(settings, rate=args.rate), source='--rate')
    return settings


def cmd_design(args):
    """Print K, N, F, the weights and the closed-loop eigenvalues of the LQR design."""
    import json
    parameters = load_parameters(args)
    settings = load_controller_settings(args)
    from bike_lean_ros.control.lqr import design_lqr, DesignError
    from bike_lean_ros.model import linear
    import numpy as np
    model = load_model(args, parameters, controlled=True)
    speed = settings['design_speed'] if args.speed is None else args.speed
    try:
        gains = design_lqr(linear.linearize(model, speed), settings['output_weights'],
                           settings['input_weights'])
    except DesignError as error:
        raise UsageError(str(error)) from None
    result = gains.as_dict()
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    np.set_printoptions(precision=4, suppress=True, linewidth=120)
    print(f'LQR at {speed} m/s; states {", ".join(result["states"])}')
    _print_matrices(result, ('Q', 'R', 'K', 'N', 'F'), 'closed_loop_eigenvalues',
                    'closed-loop eigenvalues', 6)
    return 0


def cmd_envelope(args):
    """Print the speed interval where the closed loop of the gains is stable, and yaw limits."""
    import json
    parameters = load_parameters(args)
    settings = load_controller_settings(args)
    from bike_lean_ros.control import modes, stability
    from bike_lean_ros.control.lqr import DesignError
    model = load_model(args, parameters, controlled=True)
    try:
        controller = modes.build(model, settings)
        envelope = stability.envelope(model, controller, settings)
    except (DesignError, stability.EnvelopeError) as error:
        raise UsageError(str(error)) from None
    result = envelope.as_dict()
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(f'{settings["mode"]} at {settings["rate"]:g} Hz: stable (slowest mode decaying at '
          f'least {envelope.decay_margin:g} /s) over {envelope.speed_low:.4f}..'
          f'{envelope.speed_high:.4f} m/s of speed_range {settings["speed_range"]}')
    print(f'yaw rate limit min({envelope.yaw_rate_limit:g} rad/s, '
          f'{envelope.max_lateral_acceleration:g} m/s^2 / speed): '
          f'{envelope.yaw_rate_bound(envelope.speed_low):.4f} rad/s at '
          f'{envelope.speed_low:.4f} m/s, {envelope.yaw_rate_bound(envelope.speed_high):.4f} '
          f'rad/s at {envelope.speed_high:.4f} m/s')
    print(f'computed in {envelope.seconds * 1000:.0f} ms over {envelope.points} speeds')
    return 0
