"""Integral action and the gain schedule of the steer modes (lean_steer, steer)."""

from bike_lean_ros import sim
from bike_lean_ros.control import config, modes, stability
from bike_lean_ros.control.lqr import design_lqr
from conftest import ROOT
import numpy as np
import pytest

SPEED = 5.0                               # [m/s]
DISTURBANCE = np.array([0.0, 0.0, 0.5])   # [N m] a constant steer torque on the plant
CASES = [('steer', {}), ('lean_steer', {'reference_model': False}), ('lean_steer', {})]


def settings_of(**changes):
    return config.validate(dict(config.load(ROOT / 'config' / 'controller.yaml'), **changes))


def disturbed_run(model, law, duration=30.0):
    """Ride straight at SPEED under DISTURBANCE; return the final (yaw rate, wheel rate error)."""
    wheel = -SPEED / model.parameters['rR']
    reference = np.array([0.0, wheel])
    law.reset()

    def controller(time, state, outputs):
        return law(sim.loop.paper_states(state), sim.loop.measured_outputs(state, outputs),
                   reference) + DISTURBANCE
    run = sim.run(model, sim.initial_state(model, {'rear_wheel_rate': wheel}), duration,
                  0.005, controller=controller)
    assert not run.fallen
    return run.column('yaw_rate')[-1], run.column('rear_wheel_rate')[-1] - wheel


def linear_steady_yaw_rate(model, law, mode):
    """Return the yaw rate the linearized loop u = -K x + d settles at (final-value theorem)."""
    lm = modes.linear_model(model, SPEED, 'lean_steer')      # B of all three torques
    rows = [list(lm.inputs).index(n) for n in modes.MODE_INPUTS[mode]]
    closed = lm.A - lm.B[:, rows] @ law.gains.K
    # Deviations from the upright run at SPEED (the wheel rate is a state, its reference met).
    x = np.linalg.solve(closed, -lm.B @ DISTURBANCE)
    return float((lm.G @ x)[0])


@pytest.mark.parametrize('mode, extra', CASES)
def test_integral_action_removes_the_steady_error_of_a_constant_disturbance(free, mode, extra):
    proportional = modes.build(free, settings_of(mode=mode, design_speed=SPEED, **extra))
    yaw_rate, _ = disturbed_run(free, proportional)
    # Without integral action a type-0 loop settles off its reference, where the
    # linearized loop says (the disturbance is small: the turn it causes is nearly linear).
    predicted = linear_steady_yaw_rate(free, proportional, mode)
    assert abs(predicted) > 1e-3
    assert yaw_rate == pytest.approx(predicted, rel=0.02)
    # With it the loop is type 1 in both outputs: a constant disturbance leaves no error.
    integral = modes.build(free, settings_of(mode=mode, design_speed=SPEED,
                                             integral_action=True, **extra))
    assert integral.integral_gain is not None
    yaw_rate, wheel_error = disturbed_run(free, integral)
    assert abs(yaw_rate) < 1e-6 and abs(wheel_error) < 1e-6


@pytest.mark.parametrize('mode', ['steer', 'lean_steer'])
def test_the_gain_schedule_of_a_steer_mode_holds_the_design_at_each_node(free, mode):
    settings = settings_of(mode=mode, gain_schedule=True, reference_model=False)
    law = modes.build(free, settings)
    assert law.mode == mode
    for speed in (1.0, 4.5, 10.0):        # nodes of schedule_speeds [1, 10, 91]
        k, _ = law.gains_at(speed)
        design = design_lqr(modes.linear_model(free, speed, mode), settings['output_weights'],
                            modes.input_weights(settings, mode))
        assert np.abs(k - design.K).max() <= 1e-9 * np.abs(design.K).max()
    # One design speed (7 m/s) does not reach the slow speeds; the schedule holds them all.
    fixed = modes.build(free, settings_of(mode=mode, reference_model=False))
    low = stability.envelope(free, fixed, settings).speed_low
    scheduled = stability.envelope(free, law, settings)
    assert low > 3.0
    assert (scheduled.speed_low, scheduled.speed_high) == tuple(settings['speed_range'])


def test_a_schedule_with_the_reference_model_or_with_integral_action_is_refused():
    with pytest.raises(config.ParameterError, match="lean_steer's reference model"):
        settings_of(mode='lean_steer', gain_schedule=True)
    with pytest.raises(config.ParameterError, match='integral_action and gain_schedule'):
        settings_of(mode='steer', gain_schedule=True, integral_action=True)
