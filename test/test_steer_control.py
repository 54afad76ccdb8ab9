"""The steer torque's controllers (issue 12): lean_steer and steer, and the zeros they face."""

from bike_lean_ros import sim
from bike_lean_ros.control import config, lqr, modes, scenario, zeros
from bike_lean_ros.core import names
from conftest import ROOT
import numpy as np
import pytest

PAPER = ROOT / 'config' / 'scenarios' / 'paper.yaml'
STEP = 0.2          # [rad/s] the paper's yaw-rate step at 1 s
SPEEDS = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]


@pytest.fixture(scope='module')
def settings():
    return config.load(ROOT / 'config' / 'controller.yaml')


def _run(model, settings, mode, **changes):
    play = scenario.load(PAPER, model.parameters['rR'])
    controller = modes.build(model, config.validate(dict(settings, mode=mode, **changes)))
    return sim.closed_loop(model, controller, play, settings['rate'])


@pytest.fixture(scope='module')
def lean_steer_run(free, settings):
    return _run(free, settings, 'lean_steer')


def test_lean_steer_turns_without_an_inverse_yaw_response(lean_steer_run):
    """The paper's lqr starts the wrong way by 30 % of the step; lean_steer by under 1 %."""
    run = lean_steer_run
    assert not run.fallen
    after = run.column('time') >= 1.0
    assert run.column('yaw_rate')[after].min() >= -0.01 * STEP


def test_lean_steer_ends_within_5e_3_rad_s_of_the_yaw_rate_reference(lean_steer_run):
    error = lean_steer_run.column('yaw_rate') - lean_steer_run.column('yaw_rate_ref')
    assert abs(error[-1]) < 5e-3
    wheel = lean_steer_run.column('rear_wheel_rate') - lean_steer_run.column(
        'rear_wheel_rate_ref')
    assert abs(wheel[-1]) < 0.01 * 2.0    # 1 % of the paper's 2 rad/s wheel-rate step


def test_lean_steer_commands_all_three_torques(lean_steer_run):
    for name in names.ALL_INPUTS:
        assert np.abs(lean_steer_run.column(name)).max() > 0.1, name


def test_the_papers_lqr_has_the_inverse_response_lean_steer_removes(free, settings):
    run = _run(free, settings, 'lqr')
    after = run.column('time') >= 1.0
    assert run.column('yaw_rate')[after].min() < -0.25 * STEP   # -0.061 rad/s, Figure 3
    np.testing.assert_array_equal(run.column('steer_torque'), 0.0)


def test_steer_mode_keeps_the_rider_passive_and_stays_upright(free, settings):
    run = _run(free, settings, 'steer')
    assert not run.fallen
    np.testing.assert_array_equal(run.column('rider_lean_torque'), 0.0)
    assert np.abs(run.column('steer_torque')).max() > 0.1
    # Steer alone has right half plane zeros: it cannot avoid the inverse response.
    after = run.column('time') >= 1.0
    assert run.column('yaw_rate')[after].min() < -0.1 * STEP


def test_steer_torque_limit_saturates_the_steer_torque(free, settings):
    # Without the lag, the saturation alone: the steer command of the step (20 N m at the
    # default weights) is cut to the limit, and the bicycle still turns upright.
    run = _run(free, settings, 'steer', actuator_enabled=True, steer_torque_limit=5.0,
               actuator_time_constant=0.0)
    assert not run.fallen
    steer = np.abs(run.column('steer_torque'))
    assert steer.max() == 5.0          # reached, and never passed


def test_least_torque_steady_state_reaches_the_reference(free):
    """With three torques for two outputs F, N pick a steady state: it is one."""
    lm = modes.linear_model(free, 7.0, 'lean_steer')
    weights = np.diag([1.0, 1.0, 1.0])
    f, n = lqr.feedforward_matrices(lm.A, lm.B, lm.G, weights)
    r = np.array([0.2, -23.3])
    x, u = f @ r, n @ r
    assert np.abs(lm.A @ x + lm.B @ u).max() < 1e-10
    np.testing.assert_allclose(lm.G @ x, r, rtol=1e-12)


def test_two_input_feedforward_is_the_papers_inverse(free):
    lm = modes.linear_model(free, 7.0, 'lqr')
    f, n = lqr.feedforward_matrices(lm.A, lm.B, lm.G)
    inverse = np.linalg.inv(np.block([[lm.A, lm.B], [lm.G, np.zeros((2, 2))]]))
    np.testing.assert_array_equal(f, inverse[:7, 7:])
    np.testing.assert_array_equal(n, inverse[7:, 7:])


@pytest.mark.parametrize('speed', SPEEDS)
def test_lean_and_steer_together_leave_yaw_rate_no_right_half_plane_zero(free, speed):
    lean = zeros.yaw_rate_zeros(free, speed, zeros.INPUT_SETS['lean'])
    steer = zeros.yaw_rate_zeros(free, speed, zeros.INPUT_SETS['steer'])
    both = zeros.yaw_rate_zeros(free, speed, zeros.INPUT_SETS['lean_steer'])
    assert len(lean.right_half_plane) == 2 and np.all(lean.right_half_plane.imag == 0)
    assert len(steer.right_half_plane) >= 1
    assert len(both.right_half_plane) == 0
    # What is left is the zero of the yaw rate itself, psi_dot ~ v delta + c delta_dot.
    c = free.parameters['c']
    np.testing.assert_allclose(both.zeros, [-speed / c], rtol=1e-9)


@pytest.mark.parametrize('speed', [1.0, 5.0, 10.0])
def test_rigid_rider_steer_torque_zero_is_the_benchmarks_lean_pendulum(rigid, whipple, speed):
    """
    T_delta -> yaw rate of the Whipple bicycle has the zeros +-sqrt(-g K0_11 / M_11).

    Meijaard 2007, Eqn 1: the steer column of the transfer matrix has the numerator
    M_11 s^2 + v C1_11 s + g K0_11 + v^2 K2_11, and C1_11 = K2_11 = 0; the yaw rate adds
    the zero -v/c.
    """
    g = rigid.parameters['g']
    pendulum = np.sqrt(-g * whipple['K0'][0][0] / whipple['M'][0][0])
    expected = np.sort([-speed / rigid.parameters['c'], -pendulum, pendulum])
    ours = zeros.yaw_rate_zeros(rigid, speed, ('steer_torque',)).zeros
    assert np.all(np.abs(ours.imag) < 1e-9)
    np.testing.assert_allclose(np.sort(ours.real), expected, rtol=1e-9)


def test_steer_report_writes_the_zeros_and_the_mode_comparison(tmp_path):
    import subprocess
    import sys
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros', 'steer-report', '--out',
                             str(tmp_path)], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    for name in ('zeros.png', 'zeros.md', 'steer_modes.png', 'steer_modes.md'):
        assert (tmp_path / name).stat().st_size > 0, name
    table = (tmp_path / 'steer_modes.md').read_text().splitlines()
    assert [row.split('|')[1].strip() for row in table[2:]] == ['lqr', 'lean_steer', 'steer']
    zeros_md = (tmp_path / 'zeros.md').read_text()
    assert zeros_md.count('\n') == 2 + len(SPEEDS)
