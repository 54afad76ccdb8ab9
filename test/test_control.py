"""The controller of the paper (Eqn 4-15) and its closed loop on the nonlinear model."""

import json
import subprocess
import sys

from bike_lean_ros import sim
from bike_lean_ros.control import config, lqr, modes, scenario
from bike_lean_ros.core import names
from bike_lean_ros.model import linear
from bike_lean_ros.model.parameters import ParameterError
from conftest import reference, ROOT
import numpy as np
import pytest

S = names.STATE_INDEX
SIGNS = 'signs: rep103\n'
PAPER = ROOT / 'config' / 'scenarios' / 'paper.yaml'
SPEED_CHANGE = ROOT / 'config' / 'scenarios' / 'speed_change.yaml'


@pytest.fixture(scope='module')
def settings():
    return config.load(ROOT / 'config' / 'controller.yaml')


@pytest.fixture(scope='module')
def gains(free, settings):
    return modes.build(free, settings, 'lqr').gains


def _run(free, settings, mode, path=PAPER, duration=None, **changes):
    play = scenario.load(path, free.parameters['rR'])
    if duration is not None:
        play.duration = duration
    controller = modes.build(free, config.validate(dict(settings, **changes)), mode)
    return sim.closed_loop(free, controller, play, settings['rate'])


@pytest.fixture(scope='module')
def paper_run(free, settings):
    return _run(free, settings, 'lqr')


def test_design_is_consistent_with_the_papers_decoded_gain_magnitudes(gains):
    """
    A consistency check, not a validation against independent digits.

    The extraction of Eqns 13-15 lost every zero and sign; where a digit was ambiguous
    ('12.4' or '120.4', '1.' or '10.') the reading that agrees with this design was taken,
    so agreement shows that the design fits the printed magnitudes, not that they prove it.
    """
    printed = reference('peterson_hubbard_2008.json')['controller'][
        'printed_gain_magnitudes_row_tau_phi_r']
    # The extraction dropped every 0: 12.4 is read as 120.4, '1.87' as 10.87, '1.' as 10.
    lost_zeros = {2: 120.4}
    row = np.delete(gains.K[0], S['rear_wheel_rate'])
    expected = [lost_zeros.get(i, v) for i, v in enumerate(printed)]
    np.testing.assert_array_equal(np.round(np.abs(row), 1), expected)
    assert round(gains.K[1, S['rear_wheel_rate']], 1) == 10.0
    assert round(gains.N[0, 0], 2) == 10.87
    np.testing.assert_array_equal(np.round(np.abs(gains.F[:3, 0]), 3), [0.734, 0.153, 0.262])
    assert gains.F[S['rear_wheel_rate'], 1] == pytest.approx(1.0, abs=1e-12)


def test_wheel_torque_row_of_k_depends_only_on_the_wheel_rate_exactly(gains):
    wheel = S['rear_wheel_rate']
    others = [i for i in range(7) if i != wheel]
    assert np.all(gains.K[1, others] == 0.0)
    assert gains.K[0, wheel] == 0.0
    assert gains.N[0, 1] == 0.0 and gains.N[1, 0] == 0.0
    assert np.all(gains.F[others, 1] == 0.0) and gains.F[wheel, 0] == 0.0


def test_closed_loop_of_the_design_is_stable(gains):
    assert np.all(gains.closed_loop_eigenvalues.real < 0)


def test_feedforward_puts_the_linear_model_at_the_reference(free, gains):
    lm = linear.linearize(free, 7.0)
    r = np.array([0.2, -23.3])
    x_eq, u_eq = gains.F @ r, gains.N @ r
    np.testing.assert_allclose(lm.A @ x_eq + lm.B @ u_eq, 0, atol=1e-12)
    np.testing.assert_allclose(lm.G @ x_eq, r, rtol=1e-12)


@pytest.mark.parametrize('q, r, words', [
    ([-1.0, 100.0], [1.0, 1.0], 'positive semi-definite'),
    ([1.0, 100.0], [1.0, 0.0], 'positive definite'),
    ([1.0, 100.0, 3.0], [1.0, 1.0], 'must be 2x2'),
])
def test_design_rejects_weights_that_are_not_admissible(free, q, r, words):
    with pytest.raises(lqr.DesignError, match=words):
        lqr.design_lqr(linear.linearize(free, 7.0), q, r)


def test_design_says_why_when_the_rider_torque_cannot_stabilize(free):
    lm = linear.linearize(free, 7.0)
    lm.B = lm.B.copy()
    lm.B[:, 0] = 0.0  # no rider torque: the capsize and rider modes cannot be moved
    with pytest.raises(lqr.DesignError, match='not stabilizable at 7.0 m/s'):
        lqr.design_lqr(lm, [1e4, 100.0], [1.0, 1.0])


def test_design_command_prints_gains_in_the_models_order():
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros', 'design', '--speed', '7',
                             '--json'], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data['states'] == list(names.STATES) and data['inputs'] == list(names.INPUTS)
    assert np.array(data['K']).shape == (2, 7)
    assert np.array(data['N']).shape == (2, 2)
    assert np.array(data['F']).shape == (7, 2)
    assert data['Q'] == [[10000.0, 0.0], [0.0, 100.0]]
    assert all(re < 0 for re, _ in data['closed_loop_eigenvalues'])


@pytest.mark.parametrize('text, words', [
    ('mode: pid\n', 'mode: expected one of lqr, lqi, scheduled'),
    ('rate: -5\n', 'rate: must be positive'),
    ('output_weights: [1.0]\n', 'output_weights: expected a list of 2 numbers'),
    ('input_weights: [1.0, 0.0]\n', 'input_weights: must be positive'),
    ('gain: 3\n', 'gain: unknown controller setting'),
    ('actuator_enabled: 1\n', 'actuator_enabled: expected true or false'),
    ('schedule_speeds: [5.0, 2.0, 10.0]\n', 'schedule_speeds: expected [first, last, points]'),
    ('design_speed: .nan\n', 'design_speed: expected a finite number'),
])
def test_invalid_controller_settings_exit_2_naming_the_key(tmp_path, text, words):
    path = tmp_path / 'controller.yaml'
    path.write_text(text)
    with pytest.raises(ParameterError) as error:
        config.load(path)
    assert words in str(error.value)
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros', 'design',
                             '--controller-config', str(path)], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 2
    assert words in result.stderr and 'Traceback' not in result.stderr


@pytest.mark.parametrize('text, words', [
    (SIGNS + 'steps: []\n', 'duration: missing'),
    (SIGNS + 'duration: 2\nsteps: []\n', 'steps: expected a non-empty list'),
    (SIGNS + 'duration: 2\nsteps: [{yaw_rate: 0.1}]\n', 'steps[0].time: missing'),
    (SIGNS + 'duration: 2\nsteps: [{time: 1}, {time: 0.5}]\n', 'steps[1].time: steps must'),
    (SIGNS + 'duration: 2\nsteps: [{time: 0, speed: -3}]\n', 'steps[0].speed: must be positive'),
    (SIGNS + 'duration: 2\nsteps: [{time: 0, speed: 3, rear_wheel_rate: -10}]\n', 'not both'),
    (SIGNS + 'duration: 2\ninitial: {wobble: 1}\nsteps: [{time: 0}]\n', 'initial.wobble: unknown'),
    (SIGNS + 'duration: 2\nsteps: [{time: 0, yawrate: 1}]\n', 'steps[0].yawrate: unknown key'),
])
def test_invalid_scenarios_are_rejected_naming_the_key(tmp_path, text, words):
    path = tmp_path / 'scenario.yaml'
    path.write_text(text)
    with pytest.raises(ParameterError) as error:
        scenario.load(path, 0.3)
    assert words in str(error.value) and str(path) in str(error.value)


def test_paper_scenario_holds_the_papers_initial_state_and_steps(free):
    play = scenario.load(PAPER, free.parameters['rR'])
    assert play.duration == 8.0
    assert play.initial == {'rear_wheel_rate': -21.3}
    assert play.reference(0.0) == (0.0, -21.3)
    yaw_rate, wheel = play.reference(play.duration)
    assert yaw_rate > 0 and wheel == -23.3


def _after_step(run):
    time = run.column('time')
    return time >= 1.0


def test_paper_run_tracks_the_wheel_rate_within_0_1_percent_of_the_step(paper_run):
    assert not paper_run.fallen
    error = paper_run.column('rear_wheel_rate')[-1] - (-23.3)
    assert abs(error) < 2e-3  # 0.1 % of the 2 rad/s step


def test_paper_run_keeps_a_steady_state_yaw_rate_error(free, settings):
    run = _run(free, settings, 'lqr', duration=20.0)
    yaw, ref = run.column('yaw_rate'), run.column('yaw_rate_ref')
    tail = run.column('time') >= 18.0
    assert np.ptp(yaw[tail]) < 1e-5   # settled
    assert abs(yaw[-1] - ref[-1]) > 1e-3


def test_yaw_rate_moves_with_then_against_then_with_the_step(paper_run):
    after = _after_step(paper_run)
    yaw = paper_run.column('yaw_rate')[after]
    moving = np.flatnonzero(np.abs(yaw) > 1e-4)
    first = moving[0]
    assert yaw[first] > 0                     # with the step (right turn)
    against = first + np.argmin(yaw[first:])
    assert yaw[against] < -0.01               # against it
    assert yaw[-1] > 0.15                     # with it again


def test_rider_leans_into_the_turn_first_and_the_frame_away(paper_run):
    after = _after_step(paper_run)
    for name, sign in (('rider_lean', 1.0), ('lean', -1.0)):
        angle = paper_run.column(name)[after]
        first = np.flatnonzero(np.abs(angle) > 1e-4)[0]
        assert np.sign(angle[first]) == sign, name


def test_steer_goes_slightly_right_then_more_left(paper_run):
    steer = paper_run.column('steer')[_after_step(paper_run)]
    first = np.flatnonzero(np.abs(steer) > 1e-5)[0]
    assert steer[first] > 0
    lowest = np.argmin(steer)
    assert steer[lowest] < 0 and abs(steer[lowest]) > steer[:lowest].max()


def test_final_turn_leans_and_steers_into_it_with_the_rider_slightly_out(paper_run):
    lean, steer, rider = (paper_run.column(n)[-1] for n in ('lean', 'steer', 'rider_lean'))
    assert lean > 0 and steer > 0
    assert rider < 0 and abs(rider) < lean


def test_lqi_removes_the_steady_state_yaw_rate_error(free, settings):
    run = _run(free, settings, 'lqi', duration=20.0)
    assert not run.fallen
    assert abs(run.column('yaw_rate')[-1] - run.column('yaw_rate_ref')[-1]) < 1e-4
    assert abs(run.column('rear_wheel_rate')[-1] - run.column('rear_wheel_rate_ref')[-1]) \
        < 1e-4


def test_actuator_limits_keep_the_paper_run_upright_within_the_limits(free, settings):
    for mode in ('lqr', 'lqi'):
        run = _run(free, settings, mode, actuator_enabled=True)
        assert not run.fallen, mode
        peaks = [np.abs(run.column(n)).max() for n in names.INPUTS]
        assert peaks[0] <= 50.0 + 1e-9 and peaks[1] <= 20.0 + 1e-9, mode
        assert abs(run.column('yaw_rate')[-1] - 0.2) < 0.02, mode


def test_gain_schedule_tracks_a_speed_change_better_than_fixed_gains(free, settings):
    errors = {}
    for mode in ('lqr', 'scheduled'):
        run = _run(free, settings, mode, path=SPEED_CHANGE)
        assert not run.fallen, mode
        assert run.column('speed')[-1] == pytest.approx(9.0, abs=0.01)
        errors[mode] = abs(run.column('yaw_rate')[-1] - run.column('yaw_rate_ref')[-1])
    assert errors['scheduled'] < 0.005
    assert errors['lqr'] > 2 * errors['scheduled']


def test_schedule_interpolates_between_its_design_speeds(free, settings):
    controller = modes.build(free, settings, 'scheduled')
    k_mid, _ = controller.gains_at(5.05)
    lo = lqr.design_lqr(linear.linearize(free, 5.0), [1e4, 100.0], [1, 1]).K
    hi = lqr.design_lqr(linear.linearize(free, 5.1), [1e4, 100.0], [1, 1]).K
    np.testing.assert_allclose(k_mid, 0.5 * (lo + hi), rtol=1e-9, atol=1e-9)
    k_low, _ = controller.gains_at(0.2)   # held at the grid's first speed
    np.testing.assert_allclose(k_low, controller.k[0])


def test_decoupled_blocks_follow_every_coupling_of_a_b_q_r():
    from bike_lean_ros.control.lqr import decoupled_blocks
    a = np.zeros((4, 4))
    a[0, 2] = 1.0                   # states 0 and 2 coupled by A
    q = np.diag([1.0, 1.0, 1.0, 1.0])
    q[1, 3] = q[3, 1] = 0.5         # states 1 and 3 by Q
    b = np.zeros((4, 3))
    b[3, 0] = 1.0                   # input 0 drives state 3
    r = np.eye(3)
    r[1, 2] = r[2, 1] = 0.1         # inputs 1 and 2 by R, no state: a block of their own
    assert decoupled_blocks(a, b, q, r) == [([0, 2], []), ([1, 3], [0]), ([], [1, 2])]


def test_decoupled_blocks_are_scipys_connected_components_of_the_coupling():
    from bike_lean_ros.control.lqr import decoupled_blocks
    from scipy.sparse.csgraph import connected_components
    rng = np.random.default_rng(13)
    for trial in range(200):
        n, m = int(rng.integers(1, 12)), int(rng.integers(1, 5))
        density = rng.uniform(0.0, 0.3)
        a, q = (np.where(rng.random((n, n)) < density, rng.normal(size=(n, n)), 0.0)
                for _ in range(2))
        b = np.where(rng.random((n, m)) < density, rng.normal(size=(n, m)), 0.0)
        r = np.where(rng.random((m, m)) < density, 1.0, 0.0) + np.eye(m)
        coupled = np.block([[(a != 0) | (q != 0), b != 0], [(b != 0).T, r != 0]])
        count, labels = connected_components(coupled, directed=False)
        blocks = decoupled_blocks(a, b, q, r)
        assert len(blocks) == count, trial
        for states, inputs in blocks:
            members = states + [n + i for i in inputs]
            assert len(set(labels[members])) == 1, trial        # one component each
            assert (labels == labels[members[0]]).sum() == len(members), trial   # all of it
        firsts = [min(s + [n + i for i in inputs]) for s, inputs in blocks]
        assert firsts == sorted(firsts), trial
