"""Reference shaping (control/references.py): the controller node's rules, ROS-free."""

import math

from bike_lean_ros import sim
from bike_lean_ros.control import config, modes, references, scenario, stability
from bike_lean_ros.core import conventions, paths
import pytest


@pytest.fixture(scope='module')
def settings():
    return config.load(paths.config_file('controller.yaml'))


@pytest.fixture(scope='module')
def lqr_envelope(free, settings):
    return stability.envelope(free, modes.build(free, settings), settings)


RADIUS = 0.3


def _references(settings, envelope=None):
    return references.References(settings, RADIUS, envelope)


def test_without_an_envelope_the_rules_of_the_node_apply(settings):
    refs = _references(settings)
    # The case of issue 10: 5e-324 m/s and 1e308 rad/s are clamped to 1 m/s and 0.7 rad/s.
    (yaw, wheel), reports = refs.update(yaw_rate=1e308, speed=5e-324)
    assert (refs.speed, refs.yaw_rate) == (1.0, 0.7)
    assert yaw == conventions.YAW_SIGN * 0.7
    assert wheel == conventions.speed_to_rear_wheel_rate(1.0, RADIUS)
    assert [k for k, _ in reports] == ['speed reference clamped', 'yaw rate reference clamped']


def test_the_envelope_raises_the_lowest_speed_and_the_yaw_rate_follows(
        settings, lqr_envelope):
    refs = _references(settings, lqr_envelope)
    _, reports = refs.update(yaw_rate=1e308, speed=5e-324)
    low = lqr_envelope.speed_low
    assert refs.speed == low
    assert refs.yaw_rate == pytest.approx(settings['max_lateral_acceleration'] / low)
    assert dict(reports)['speed reference clamped'].startswith(
        f'speed reference 5e-324 m/s clamped to {low:.6g} m/s')


def test_bad_values_are_rejected_and_the_last_good_one_stays(settings, lqr_envelope):
    refs = _references(settings, lqr_envelope)
    refs.update(yaw_rate=0.1, speed=6.0)
    for yaw_rate, speed, kinds in (
            (math.nan, None, ['yaw rate reference not finite']),
            (None, math.inf, ['speed reference not finite']),
            (None, -3.0, ['speed reference not positive']),
            (None, 0.0, ['speed reference not positive']),
            (-math.inf, math.nan, ['yaw rate reference not finite',
                                   'speed reference not finite'])):
        reference, reports = refs.update(yaw_rate=yaw_rate, speed=speed)
        assert [k for k, _ in reports] == kinds
        assert (refs.yaw_rate, refs.speed) == (0.1, 6.0)
        assert reference == (conventions.YAW_SIGN * 0.1,
                             conventions.speed_to_rear_wheel_rate(6.0, RADIUS))


def test_the_yaw_clamp_is_applied_again_when_the_speed_changes(settings, lqr_envelope):
    refs = _references(settings, lqr_envelope)
    _, reports = refs.update(yaw_rate=0.6, speed=5.0)
    assert reports == [] and refs.yaw_rate == 0.6          # 3 / 5 = 0.6: at the limit
    _, reports = refs.update(speed=10.0)
    assert refs.yaw_rate == pytest.approx(0.3)             # 3 / 10
    assert [k for k, _ in reports] == ['yaw rate reference clamped']
    _, reports = refs.update(speed=5.0)
    assert refs.yaw_rate == 0.6 and reports == []          # the request stands


def test_a_new_envelope_reclamps_the_request(settings, lqr_envelope):
    refs = _references(settings)
    refs.update(speed=2.0)
    assert refs.speed == 2.0
    (_, wheel), reports = refs.set_envelope(lqr_envelope)
    assert refs.speed == lqr_envelope.speed_low
    assert wheel == conventions.speed_to_rear_wheel_rate(lqr_envelope.speed_low, RADIUS)
    assert [k for k, _ in reports] == ['speed reference clamped']


def test_before_any_speed_reference_the_first_measured_speed_is_held(settings, lqr_envelope):
    refs = _references(settings, lqr_envelope)
    # A yaw rate before any state and any speed reference (the reference node's first
    # yaw_rate_ref reaches the controller before the plant's first joint_states): nothing
    # to track yet, and nothing clamped.
    assert refs.update(yaw_rate=0.1) == (None, [])
    assert refs.set_envelope(lqr_envelope) == (None, [])
    # The first tick's measured speed is held, with the yaw rate asked for.
    reference, reports = refs.update(measured_speed=6.5)
    assert reports == [] and (refs.yaw_rate, refs.speed, refs.held) == (0.1, 6.5, True)
    assert reference == (conventions.YAW_SIGN * 0.1,
                         conventions.speed_to_rear_wheel_rate(6.5, RADIUS))
    # Later measured speeds do not move it; a speed reference replaces it.
    refs.update(yaw_rate=0.2, measured_speed=5.0)
    assert (refs.yaw_rate, refs.speed) == (0.2, 6.5)
    refs.update(speed=8.0, measured_speed=5.0)
    assert (refs.speed, refs.held) == (8.0, False)


def test_a_held_speed_outside_the_envelope_is_clamped_and_said_to_be_measured(
        settings, lqr_envelope):
    low = lqr_envelope.speed_low
    for measured in (2.0, -2.0, 0.0):
        refs = _references(settings, lqr_envelope)
        (_, wheel), reports = refs.update(measured_speed=measured)
        assert refs.speed == low
        assert wheel == conventions.speed_to_rear_wheel_rate(low, RADIUS)
        assert [k for k, _ in reports] == ['speed reference clamped']
        assert reports[0][1].startswith(f'measured speed held {measured} m/s clamped to '
                                        f'{low:.6g} m/s')
    refs = _references(settings, lqr_envelope)
    assert refs.update(yaw_rate=0.1, measured_speed=math.nan) == (None, [])


def test_a_speed_reference_before_any_state_needs_no_measured_speed(settings, lqr_envelope):
    refs = _references(settings, lqr_envelope)
    (yaw, wheel), reports = refs.update(speed=7.0)
    assert reports == [] and (yaw, refs.speed) == (0.0, 7.0)


def test_a_step_below_the_envelope_falls_unshaped_and_is_held_upright_shaped(free, settings):
    # 1.2 m/s while turning: the paper's gains are unstable below 4.42 m/s.
    play = scenario.parse({
        'signs': 'benchmark', 'duration': 8.0, 'initial': {'rear_wheel_rate': -21.3},
        'steps': [{'time': 0.0, 'yaw_rate': 0.0, 'rear_wheel_rate': -21.3},
                  {'time': 1.0, 'yaw_rate': 0.2, 'speed': 1.2}]}, free.parameters['rR'])
    controller = modes.build(free, settings)
    assert sim.closed_loop(free, controller, play, settings['rate']).fallen
    shaping = references.References.of_controller(free, controller, settings)
    warnings = []
    run = sim.closed_loop(free, controller, play, settings['rate'], shaping=shaping,
                          warn=lambda kind, message: warnings.append(kind))
    assert not run.fallen
    low = shaping.envelope.speed_low
    assert run.column('speed')[-1] == pytest.approx(low, abs=0.05)
    # The rows record the reference tracked; each tick from the step on clamps again.
    wheel_ref = run.column('rear_wheel_rate_ref')
    assert wheel_ref[-1] == conventions.speed_to_rear_wheel_rate(low, free.parameters['rR'])
    assert set(warnings) == {'speed reference clamped'}
    assert len(warnings) == len(run.rows) - round(1.0 * settings['rate'])
