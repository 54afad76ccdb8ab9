"""The reference envelope (control/stability.py): the speeds where the closed loop is stable."""

import json
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.control import config, modes, scenario, stability
from bike_lean_ros.core import paths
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
    return stability.envelope(free, lqr, settings)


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
    law = stability._law(lqr)
    plant = stability._Plant(free, 12.0)
    assert plant.exact      # A(v), G(v) quadratic in v: three linearizations give them all
    period = 1.0 / settings['rate']
    low = lqr_envelope.speed_low
    margin = lqr_envelope.decay_margin
    assert stability.decay_rate(plant, law, low, period) >= margin
    assert stability.decay_rate(plant, law, low - 2 * stability.EDGE_TOLERANCE,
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
    assert stability.decay_rate(plant, law, 8.0, 1e-4) == pytest.approx(continuous, rel=1e-3)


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
    envelope = stability.envelope(free, modes.build(free, lqi), lqi)
    # The integrator states are in the loop: a narrower envelope than lqr's, still holding
    # the design speed.
    assert lqr_envelope.speed_low < envelope.speed_low <= 7.0 <= envelope.speed_high
    scheduled = dict(settings, mode='scheduled')
    envelope = stability.envelope(free, modes.build(free, scheduled), scheduled)
    # A gain per speed: stable over the whole speed_range.
    assert (envelope.speed_low, envelope.speed_high) == tuple(settings['speed_range'])


def test_no_stable_speed_is_an_error_that_says_so(free, lqr, settings):
    slow = dict(settings, speed_range=[1.0, 3.0])
    with pytest.raises(stability.EnvelopeError, match=r'not stable .* \[1, 3\] m/s'):
        stability.envelope(free, lqr, slow)


def test_actuator_lag_and_slow_rates_enter_the_loop(free, settings, lqr_envelope):
    lagged = dict(settings, actuator_enabled=True, actuator_time_constant=0.2)
    envelope = stability.envelope(free, modes.build(free, lagged), lagged)
    assert envelope.speed_low != lqr_envelope.speed_low
    slow = dict(settings, rate=2.0)
    with pytest.raises(stability.EnvelopeError):
        stability.envelope(free, modes.build(free, slow), slow)


def test_envelope_command_prints_the_interval():
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros', 'envelope', '--json'],
                            cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data['mode'] == 'lqr' and 4.0 < data['speed_low'] < 5.0
    assert data['speed_high'] == 12.0
    assert data['max_yaw_rate'] == pytest.approx(3.0 / data['speed_low'])
