"""The reference envelope (control/references.py): stable speeds, clamped references."""

import json
import math
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.control import config, modes, references, scenario
from bike_lean_ros.core import conventions, paths
from bike_lean_ros.model import linear
from conftest import ROOT
import numpy as np
import pytest


@pytest.fixture(scope='module')
def settings():
    return config.load(paths.config_file('controller.yaml'))


@pytest.fixture(scope='module')
def lqr(free, settings):
    return modes.build(free, settings)


@pytest.fixture(scope='module')
def lqr_envelope(free, lqr, settings):
    return references.envelope(free, lqr, settings)


def _hold(free, speed, duration=10.0, lean=0.02):
    """Hold `speed` straight ahead from a small lean: the run of sim.closed_loop."""
    wheel = -speed / free.parameters['rR']
    return scenario.Scenario(duration, {'rear_wheel_rate': wheel, 'lean': lean},
                             [(0.0, 0.0, wheel)])


def test_papers_gains_are_unstable_at_1_m_s_so_the_envelope_starts_above_it(
        free, lqr, lqr_envelope, settings):
    lm = linear.linearize(free, 1.0)
    growth = np.linalg.eigvals(lm.A - lm.B @ lqr.gains.K).real.max()
    assert growth > 1.0       # [1/s]: the closed loop of the 7 m/s gains diverges at 1 m/s
    assert lqr_envelope.speed_low > 1.0
    # The paper's gains hold from about 4.4 m/s to the top of speed_range (12 m/s).
    assert 4.0 < lqr_envelope.speed_low < 5.0
    assert lqr_envelope.speed_high == settings['speed_range'][1]
    assert lqr_envelope.speed_low <= settings['design_speed'] <= lqr_envelope.speed_high
    print(f"envelope of the paper's lqr gains: {lqr_envelope.speed_low:.4f}.."
          f'{lqr_envelope.speed_high:.4f} m/s, computed in {lqr_envelope.seconds:.3f} s')


def test_edges_of_the_envelope_are_where_the_sampled_loop_decays_at_the_margin(
        free, lqr, lqr_envelope, settings):
    law = references._law(lqr)
    plant = references._Plant(free, 12.0)
    assert plant.exact      # A(v), G(v) quadratic in v: three linearizations give them all
    period = 1.0 / settings['rate']
    low = lqr_envelope.speed_low
    margin = lqr_envelope.decay_margin
    assert references.decay_rate(plant, law, low, period) >= margin
    assert references.decay_rate(plant, law, low - 2 * references.EDGE_TOLERANCE,
                                 period) < margin
    # The polynomial A(v) is the linearization at every speed.
    for v in (1.3, 5.55, 11.9):
        direct = linear.linearize(free, v)
        a, b, g = plant.at(v)
        np.testing.assert_allclose(a, direct.A, rtol=0, atol=1e-10 * np.abs(direct.A).max())
        np.testing.assert_allclose(g, direct.G, rtol=0, atol=1e-12)
    # At a fast rate the sampled loop's decay is the continuous max -Re eig(A - B K).
    lm = linear.linearize(free, 8.0)
    continuous = -np.linalg.eigvals(lm.A - lm.B @ lqr.gains.K).real.max()
    assert references.decay_rate(plant, law, 8.0, 1e-4) == pytest.approx(continuous, rel=1e-3)


def test_closed_loop_at_the_lower_bound_stays_upright_and_well_below_it_falls(
        free, lqr, lqr_envelope, settings):
    low = lqr_envelope.speed_low
    run = sim.closed_loop(free, lqr, _hold(free, low), settings['rate'])
    assert not run.fallen
    assert abs(run.column('lean')[-1]) < 0.02    # the initial lean decays
    for speed in (1.0, low / 2):
        run = sim.closed_loop(free, lqr, _hold(free, speed), settings['rate'])
        assert run.fallen, speed


def test_lqi_and_scheduled_envelopes(free, settings, lqr_envelope):
    lqi = dict(settings, mode='lqi')
    envelope = references.envelope(free, modes.build(free, lqi), lqi)
    # The integrator states are in the loop: a narrower envelope than lqr's, still holding
    # the design speed.
    assert lqr_envelope.speed_low < envelope.speed_low <= 7.0 <= envelope.speed_high
    scheduled = dict(settings, mode='scheduled')
    envelope = references.envelope(free, modes.build(free, scheduled), scheduled)
    # A gain per speed: stable over the whole speed_range.
    assert (envelope.speed_low, envelope.speed_high) == tuple(settings['speed_range'])


def test_no_stable_speed_is_an_error_that_says_so(free, lqr, settings):
    slow = dict(settings, speed_range=[1.0, 3.0])
    with pytest.raises(references.EnvelopeError, match=r'not stable .* \[1, 3\] m/s'):
        references.envelope(free, lqr, slow)


def test_actuator_lag_and_slow_rates_enter_the_loop(free, settings, lqr_envelope):
    lagged = dict(settings, actuator_enabled=True, actuator_time_constant=0.2)
    envelope = references.envelope(free, modes.build(free, lagged), lagged)
    assert envelope.speed_low != lqr_envelope.speed_low
    slow = dict(settings, rate=2.0)
    with pytest.raises(references.EnvelopeError):
        references.envelope(free, modes.build(free, slow), slow)


# -- References: the node's rules, ROS-free --------------------------------------------------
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


def test_the_first_reference_starts_from_the_measured_speed(settings):
    refs = _references(settings)
    refs.update(yaw_rate=0.0, measured_speed=6.5)
    assert refs.speed == 6.5
    refs = _references(settings)
    refs.update(yaw_rate=0.0, measured_speed=-2.0)
    assert refs.speed == 1.0


def test_envelope_command_prints_the_interval():
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros', 'envelope', '--json'],
                            cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data['mode'] == 'lqr' and 4.0 < data['speed_low'] < 5.0
    assert data['speed_high'] == 12.0
    assert data['max_yaw_rate'] == pytest.approx(3.0 / data['speed_low'])
