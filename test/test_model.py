"""The nonlinear model against published numbers (Meijaard 2007, Basu-Mandal 2007, the paper)."""

import dataclasses
import json

from bike_lean_ros import sim
from bike_lean_ros.control import config, modes, scenario
from bike_lean_ros.core import names, paths
from bike_lean_ros.model import linear
from bike_lean_ros.model.bicycle import Bicycle, COORDINATE_INDEX, PitchError
from conftest import reference
import numpy as np
import pytest


def test_split_rear_body_adds_up_to_the_benchmark_body_b(parameters, whipple):
    b = whipple['parameters']
    mass, centre, inertia = parameters.combined_rear_body()
    # The exact split rule of Table 2: equal to machine precision (a few ulps of 11 kg m^2).
    assert mass == b['mB']
    np.testing.assert_allclose(centre, [b['xB'], b['zB']], rtol=0, atol=1e-15)
    expected = [[b['IBxx'], 0, b['IBxz']], [0, b['IByy'], 0], [b['IBxz'], 0, b['IBzz']]]
    np.testing.assert_allclose(inertia, expected, rtol=0, atol=1e-14)


def test_table2_inertias_are_consistent_with_the_printed_values(parameters):
    """
    A consistency check, not a validation against independent digits.

    The exact rule that splits the benchmark body was chosen to round to Table 2's
    (decoded) printed inertias; this keeps the two in agreement.
    """
    table2 = reference('peterson_hubbard_2008.json')['table2_extended_parameters']
    for body, key in (('BF', 'frame_with_rider_legs_BF'), ('BR', 'rider_upper_body_BR')):
        printed = np.array(table2[key]['I_about_own_com'])
        np.testing.assert_array_equal(np.round(parameters.inertia_matrix(body), 3), printed)


@pytest.mark.parametrize('matrix', ['M', 'C1', 'K0', 'K2'])
def test_rigid_rider_canonical_matrices_match_meijaard_2007(rigid, whipple, matrix):
    ours = linear.canonical_form(rigid)[matrix]
    published = np.array(whipple[matrix])
    # 1e-12 relative to the matrix's largest entry (C1 and K2 have exact zeros).
    scale = np.abs(published).max()
    assert np.abs(ours - published).max() <= 1e-12 * scale


def test_rigid_rider_eigenvalues_match_meijaard_2007_table(rigid, whipple):
    for row in whipple['eigenvalue_table']:
        ours = list(linear.lateral_eigenvalues(rigid, row['v']))
        assert len(ours) == len(row['eigenvalues'])
        for re, im in row['eigenvalues']:
            value = complex(re, im)
            nearest = min(ours, key=lambda z: abs(z - value))
            ours.remove(nearest)
            # The table prints 14 significant digits; 1e-11 relative leaves room for them.
            assert abs(nearest - value) <= 1e-11 * abs(value), (row['v'], value, nearest)


def test_rigid_rider_weave_and_capsize_speeds_match_meijaard_2007(rigid, whipple):
    speeds = linear.critical_speeds(rigid)
    assert speeds['weave'] == pytest.approx(whipple['critical_speeds']['weave_v_w'],
                                            abs=1e-9)
    assert speeds['capsize'] == pytest.approx(whipple['critical_speeds']['capsize_v_c'],
                                              abs=1e-9)


def _published_digits_tolerance(value, significant):
    """Half a unit in the last published digit of `value`."""
    exponent = np.floor(np.log10(abs(value)))
    return 0.5 * 10.0 ** (exponent - significant + 1)


@pytest.mark.parametrize('path', ['python', 'compiled'])
def test_rigid_rider_reproduces_basu_mandal_2007_table1(rigid, path):
    table = reference('basu_mandal_2007_table1.json')
    state_in = table['benchmark_coordinates']
    figures = table['significant_figures']
    inputs = {name: state_in[name] for name in
              ('lean', 'steer', 'lean_rate', 'steer_rate', 'rear_wheel_rate')}
    # Each published input is rounded; its half unit in the last digit, moved through the
    # model's sensitivities, bounds how closely the outputs can agree with the table.
    input_figures = {'lean': figures['psi'], 'steer': figures['psif'],
                     'lean_rate': figures['psid'], 'steer_rate': figures['psifd'],
                     'rear_wheel_rate': figures['betard']}

    def evaluate(values):
        state = sim.initial_state(rigid, values)
        if path == 'python':   # complex-step capable; every coordinate's acceleration
            q, rates, acc, _, _ = rigid.solve(state)
            return np.concatenate([q, rates, acc])
        # The compiled kernels: rates, and the independent accelerations of d(state)/dt.
        q, rates = rigid.rates(state)
        derivative = rigid.state_derivative(state)
        acc = np.full(9, np.nan)
        for coordinate in ('lean', 'steer', 'rear_wheel_angle'):
            rate = 'rear_wheel_rate' if coordinate == 'rear_wheel_angle' else coordinate + '_rate'
            acc[COORDINATE_INDEX[coordinate]] = derivative[names.FULL_STATE_INDEX[rate]]
        return np.concatenate([q, rates, acc])

    base = evaluate(inputs)
    spread = np.zeros_like(base)
    for name, value in inputs.items():
        half = _published_digits_tolerance(value, input_figures[name])
        spread += np.abs(evaluate(dict(inputs, **{name: value + half})) - base)
    c = COORDINATE_INDEX
    checks = [
        # (our index, published value, published significant figures)
        (9 + c['yaw'], state_in['dependent_rates']['yaw_rate'], figures['thetad']),
        (9 + c['pitch'], state_in['dependent_rates']['pitch_rate'], figures['phid']),
        (9 + c['front_wheel_angle'], state_in['dependent_rates']['front_wheel_rate'],
         figures['betafd']),
    ] + [(18 + c[coordinate], state_in['accelerations'][key], figures[bm_key])
         for coordinate, key, bm_key in (
             ('yaw', 'yaw', 'thetadd'), ('lean', 'lean', 'psidd'), ('pitch', 'pitch', 'phidd'),
             ('rear_wheel_angle', 'rear_wheel', 'betardd'), ('steer', 'steer', 'psifdd'),
             ('front_wheel_angle', 'front_wheel', 'betafdd'))]
    checked = 0
    for index, published, significant in checks:
        if np.isnan(base[index]):
            continue       # a dependent acceleration, which the compiled path does not form
        checked += 1
        tolerance = _published_digits_tolerance(published, significant) + spread[index]
        assert abs(base[index] - published) <= tolerance, (index, base[index], published)
    assert checked == (9 if path == 'python' else 6)
    # The pitch is solved from the constraint; Basu-Mandal print it (as pi - phi) to 14
    # figures of phi, i.e. to 1e-13 rad, from lean and steer that are rounded themselves.
    assert base[c['pitch']] == pytest.approx(state_in['pitch'], abs=1e-13 + spread[c['pitch']])


@pytest.mark.parametrize('rigid_rider', [False, True])
def test_compiled_kernels_evaluate_the_python_paths_equations(parameters, rigid_rider):
    compiled = Bicycle(parameters, rigid_rider=rigid_rider)
    python = Bicycle(parameters, rigid_rider=rigid_rider, compiled=False)
    rng = np.random.default_rng(7)
    for _ in range(100):
        state = np.zeros(len(names.FULL_STATES))
        for name in names.STATES + names.KINEMATIC_STATES:
            if not (rigid_rider and name.startswith('rider_lean')):
                state[names.FULL_STATE_INDEX[name]] = rng.uniform(-0.5, 0.5)
        state[names.FULL_STATE_INDEX['rear_wheel_rate']] = rng.uniform(-40.0, 0.0)
        torques = rng.uniform(-20.0, 20.0, size=2)
        ours, theirs = compiled.state_derivative(state, torques), python.state_derivative(
            state, torques)
        assert np.abs(ours - theirs).max() <= 1e-12 * np.abs(theirs).max()
        for (a, b) in zip(compiled.rates(state), python.rates(state)):
            assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()
        ours, theirs = compiled.outputs(state), python.outputs(state)
        for key, value in theirs.items():
            assert ours[key] == pytest.approx(value, rel=1e-12, abs=1e-14), key


def test_compiled_kernels_report_a_bicycle_on_its_side(free):
    state = free.upright_state(5.0)
    state[names.FULL_STATE_INDEX['lean']] = 1.5     # no pitch grounds the front wheel
    state[names.FULL_STATE_INDEX['steer']] = 1.0
    with pytest.raises(PitchError):
        free.state_derivative(state)
    with pytest.raises(PitchError):
        free.outputs(state)


def test_compiled_integrator_follows_scipys_dop853_step_for_step(parameters):
    """The plant's compiled DOP853 against scipy's solve_ivp, same tolerances."""
    settings = config.load(paths.config_file('controller.yaml'))
    play = scenario.load(paths.config_file('scenarios/paper.yaml'), parameters['rR'])
    # The steps at 1 s and the 1 s of transient after them (the pure-Python integrator
    # takes tens of ms a step: the whole 8 s took minutes on a loaded machine).
    play = dataclasses.replace(play, duration=2.0)
    runs = []
    for compiled in (True, False):
        model = Bicycle(parameters, compiled=compiled)
        runs.append(sim.closed_loop(model, modes.build(model, settings), play,
                                    settings['rate']).table)
    assert runs[0].shape == runs[1].shape
    assert runs[0][-1, 0] == pytest.approx(2.0)      # the steps and 1 s after them
    columns = [sim.CSV_COLUMNS.index(n) for n in names.FULL_STATES]
    assert np.abs(runs[0][:, columns] - runs[1][:, columns]).max() < 1e-9


@pytest.mark.parametrize('rigid_rider, initial', [
    (True, {'lean': 0.3}),
    (False, {'lean': 0.3, 'rider_lean': 0.05}),
    (False, {'rear_wheel_rate': -3.0 / 0.3, 'rider_lean': 0.05}),
])
def test_compiled_integrator_finds_the_fall_where_scipys_event_does(parameters, rigid_rider,
                                                                    initial):
    # Falls that stay clear of steer angles near 90 degrees, where the front contact's
    # geometry is singular and any two integrations part (there they fall differently).
    runs = []
    for compiled in (True, False):
        model = Bicycle(parameters, rigid_rider=rigid_rider, compiled=compiled)
        runs.append(sim.run(model, sim.initial_state(model, initial), 5.0, 0.01))
        assert runs[-1].fallen and runs[-1].failure is None
    assert runs[0].fall_time == pytest.approx(runs[1].fall_time, abs=1e-9)
    assert len(runs[0].rows) == len(runs[1].rows)
    states = slice(1, 1 + len(names.FULL_STATES))
    assert np.abs(runs[0].table[:, states] - runs[1].table[:, states]).max() < 1e-9


def test_a_failed_integration_freezes_the_plant_as_fallen_and_says_why(free):
    state = free.upright_state(5.0)
    plant = sim.Plant(free, state)
    plant.state[names.FULL_STATE_INDEX['lean']] = 1.5   # no pitch grounds the front wheel
    plant.state[names.FULL_STATE_INDEX['steer']] = 1.0
    plant.step((0.0, 0.0), 0.01)
    assert plant.fallen and plant.fall_time == 0.0 and plant.time == 0.01
    assert 'integration failed' in plant.failure
    frozen = plant.state.copy()
    plant.step((0.0, 0.0), 0.01)
    assert np.array_equal(plant.state, frozen)


def test_plant_step_reuses_the_end_slope_only_for_its_own_state(free):
    plant = sim.Plant(free, free.upright_state(7.0))
    counts = []
    original = free.integrate

    def counting(*args, **kwargs):
        result = original(*args, **kwargs)
        counts.append(result[4])
        return result
    free.integrate = counting
    try:
        for torques in ((0.0, 0.0), (1.0, -2.0), (3.0, 0.5)):
            plant.step(torques, 0.005)
        plant.restore_initial_state()
        plant.step((0.0, 0.0), 0.005)
    finally:
        del free.integrate
    # 12 stages a step, plus the first slope where none is known.
    assert counts == [13, 12, 12, 13]
    # The carried slope is the slope: the same steps with a fresh evaluation every time.
    fresh = sim.Plant(free, free.upright_state(7.0))
    again = sim.Plant(free, free.upright_state(7.0))
    for torques in ((0.0, 0.0), (1.0, -2.0), (3.0, 0.5)):
        fresh.step(torques, 0.005)
        fresh._end = None
        again.step(torques, 0.005)
    assert np.abs(fresh.state - again.state).max() < 1e-13


def test_pitch_solves_the_holonomic_constraint_to_1e_12(free):
    rng = np.random.default_rng(1)
    assert free.pitch(0.0, 0.0, guess=0.1) == pytest.approx(0.0, abs=1e-15)
    for lean, steer in rng.uniform([-1.0, -1.0], [1.0, 1.0], size=(50, 2)):
        pitch = free.pitch(lean, steer, guess=0.0)
        assert abs(free.contact_height(lean, steer, pitch)) < 1e-12


def _conservation(model, initial, duration):
    result = sim.run(model, sim.initial_state(model, initial), duration, 0.01)
    energy = result.column('energy')
    drift = np.ptp(energy) / abs(energy[0])
    heights = [abs(model.contact_height(row[1 + names.FULL_STATE_INDEX['lean']],
                                        row[1 + names.FULL_STATE_INDEX['steer']],
                                        row[sim.CSV_COLUMNS.index('pitch')]))
               for row in result.rows]
    return result, drift, max(heights)


def test_torque_free_rigid_rider_at_5_mps_conserves_energy_and_contact(rigid):
    result, drift, height = _conservation(
        rigid, {'rear_wheel_rate': -5.0 / 0.3, 'lean_rate': 0.5}, 10.0)
    assert not result.fallen
    assert drift < 1e-8
    assert height < 1e-10
    # 5 m/s is inside the benchmark's stable range (4.29..6.02 m/s): the weave decays.
    lean = result.column('lean')
    assert np.abs(lean[-100:]).max() < 0.1 * np.abs(lean).max()


def test_torque_free_free_rider_is_unstable_and_conserves_energy(free):
    result, drift, height = _conservation(
        free, {'rear_wheel_rate': -5.0 / 0.3, 'rider_lean': 0.01}, 1.0)
    assert drift < 1e-8
    assert height < 1e-10
    # The rider pair's unstable eigenvalue (about 3.1/s) grows the lean tenfold in 1 s.
    assert abs(result.column('rider_lean')[-1]) > 10 * 0.01


def test_simulation_stops_with_fallen_when_the_lean_limit_is_passed(rigid):
    result = sim.run(rigid, sim.initial_state(rigid, {'lean': 0.3}), 5.0, 0.01)
    assert result.fallen
    assert 0.0 < result.fall_time < 5.0
    assert abs(result.column('lean')[-1]) == pytest.approx(sim.DEFAULT_LEAN_LIMIT, abs=1e-6)


def test_linearization_has_the_structure_of_the_papers_eqn_1_to_3(free):
    lm = linear.linearize(free, 7.0)
    s = names.STATE_INDEX
    assert lm.A.shape == (7, 7) and lm.B.shape == (7, 2) and lm.G.shape == (2, 7)
    # Upright, the rear wheel rate decouples: its row and column of A vanish, and only the
    # wheel torque drives it.
    wheel = s['rear_wheel_rate']
    assert np.all(lm.A[wheel] == 0) and np.all(lm.A[:, wheel] == 0)
    assert np.all(np.delete(lm.B[:, 1], wheel) == 0) and lm.B[wheel, 1] > 0
    assert lm.B[wheel, 0] == 0
    np.testing.assert_array_equal(lm.G[1], np.eye(7)[wheel])
    # The yaw rate, linearized, depends on the steer and the steer rate only (Meijaard Eqn
    # A 1): psi_dot = (v delta + c delta_dot) cos(lam) / w.
    p = free.parameters
    expected = np.zeros(7)
    expected[s['steer']] = 7.0 * np.cos(p['lam']) / p['w']
    expected[s['steer_rate']] = p['c'] * np.cos(p['lam']) / p['w']
    np.testing.assert_allclose(lm.G[0], expected, rtol=1e-14, atol=1e-15)


SPEEDS = np.round(np.arange(0.5, 10.01, 0.5), 2)


@pytest.mark.parametrize('speed', SPEEDS)
def test_lean_torque_to_yaw_rate_has_two_real_rhp_zeros_at_every_speed(free, speed):
    zeros = linear.lean_torque_to_yaw_rate(free, speed)['zeros']
    rhp = zeros[zeros.real > 0]
    assert len(rhp) == 2
    assert np.all(np.abs(rhp.imag) < 1e-9)


def test_open_loop_has_two_real_rhp_poles_at_7_mps(free):
    poles = linear.lean_torque_to_yaw_rate(free, 7.0)['poles']
    rhp = poles[poles.real > 0]
    assert len(rhp) == 2 and np.all(rhp.imag == 0)


@pytest.mark.parametrize('speed', SPEEDS)
def test_rider_pair_has_one_unstable_member_at_every_speed(free, speed):
    a = linear.linearize(free, speed).A
    keep = [i for i, n in enumerate(free.states) if n != 'rear_wheel_rate']
    values, vectors = np.linalg.eig(a[np.ix_(keep, keep)])
    angles = np.abs(vectors[:3])  # lean, steer, rider lean components
    rider_share = angles[2] / angles.sum(axis=0)
    real = np.flatnonzero(np.abs(values.imag) < 1e-9)
    pair = real[np.argsort(rider_share[real])[-2:]]
    assert np.all(rider_share[pair] > 0.6)
    assert sorted(np.sign(values[pair].real)) == [-1.0, 1.0]


def test_extended_model_critical_speeds_agree_with_the_papers_printed_figures(free):
    speeds = linear.critical_speeds(free)
    # Printed: weave 4.53 m/s; capsize '6.4', read as 6.04 (the extraction drops zeros).
    assert round(speeds['weave'], 2) == 4.53
    assert round(speeds['capsize'], 2) == 6.04


def test_rigid_rider_ignores_the_rider_lean_torque(rigid):
    lm = linear.linearize(rigid, 5.0)
    assert lm.inputs == ('rear_wheel_torque',)
    assert lm.B.shape == (5, 1)


def test_linearize_json_is_complete(free):
    data = json.loads(json.dumps(linear.linearize(free, 3.0).as_dict()))
    assert data['states'] == list(names.STATES)
    assert len(data['eigenvalues']) == 7


def test_the_compiled_integrators_tables_are_scipys_dop853():
    """The tables read from scipy's module file are the ones scipy.integrate.DOP853 uses."""
    from bike_lean_ros.model import dop853 as compiled
    from scipy.integrate import DOP853
    assert compiled._STAGES == DOP853.n_stages
    assert compiled.ERROR_ESTIMATOR_ORDER == DOP853.error_estimator_order
    for ours, theirs in ((compiled._A, DOP853.A), (compiled._B, DOP853.B),
                         (compiled._E3, DOP853.E3), (compiled._E5, DOP853.E5)):
        assert np.array_equal(ours, theirs)


# -- the steer torque (issue 12) -------------------------------------------------------------
@pytest.mark.parametrize('speed', [0.0, 2.0, 5.0, 10.0])
def test_rigid_rider_steer_torque_column_is_meijaard_2007s_inverse_mass_column(
        rigid, whipple, speed):
    """
    With the rider locked, B's steer column is M^-1 [0, 1]' of Meijaard 2007 (Eqn 1).

    M q'' + v C1 q' + (g K0 + v^2 K2) q = [T_phi, T_delta]: a unit steer torque adds the
    steer column of M^-1 to the lean and steer accelerations at any speed, and nothing else.
    """
    lm = linear.linearize(rigid, speed, steer_torque=True)
    assert lm.inputs == ('rear_wheel_torque', 'steer_torque')
    assert lm.B.shape == (5, 2)
    steer_column = lm.B[:, lm.inputs.index('steer_torque')]
    published = np.linalg.inv(np.array(whipple['M']))[:, 1]
    rows = [lm.states.index('lean_rate'), lm.states.index('steer_rate')]
    # M is published to 14 digits and ours matches it to 1.2e-15; its inverse is no worse
    # than cond(M) = 1.6e3 times that: 1e-11 relative to the column's largest entry.
    assert np.abs(steer_column[rows] - published).max() <= 1e-11 * np.abs(published).max()
    # Upright the steer torque neither turns the rear wheel nor moves an angle directly.
    np.testing.assert_array_equal(np.delete(steer_column, rows), 0.0)


def test_steer_torque_linearization_keeps_the_two_input_columns(free):
    two = linear.linearize(free, 7.0)
    three = linear.linearize(free, 7.0, steer_torque=True)
    assert three.inputs == names.ALL_INPUTS and three.B.shape == (7, 3)
    assert three.inputs[:2] == two.inputs
    np.testing.assert_allclose(three.B[:, :2], two.B, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(three.A, two.A)
    np.testing.assert_array_equal(three.G, two.G)
    # The leaning rider does not change what a steer torque does at first: same lean and
    # steer accelerations per N m as the rigid-rider column has, within the coupling of the
    # rider's inertia (nonzero rider lean acceleration).
    assert three.B[names.STATE_INDEX['rider_lean_rate'], 2] != 0.0
    assert three.B[names.STATE_INDEX['rear_wheel_rate'], 2] == 0.0


@pytest.mark.parametrize('rigid_rider', [False, True])
def test_compiled_kernels_take_the_steer_torque_like_the_python_path(parameters, rigid_rider):
    compiled = Bicycle(parameters, rigid_rider=rigid_rider)
    python = Bicycle(parameters, rigid_rider=rigid_rider, compiled=False)
    rng = np.random.default_rng(12)
    for _ in range(50):
        state = np.zeros(len(names.FULL_STATES))
        for name in names.STATES + names.KINEMATIC_STATES:
            if not (rigid_rider and name.startswith('rider_lean')):
                state[names.FULL_STATE_INDEX[name]] = rng.uniform(-0.5, 0.5)
        state[names.FULL_STATE_INDEX['rear_wheel_rate']] = rng.uniform(-40.0, 0.0)
        torques = rng.uniform(-20.0, 20.0, size=3)
        ours, theirs = compiled.state_derivative(state, torques), python.state_derivative(
            state, torques)
        assert np.abs(ours - theirs).max() <= 1e-12 * np.abs(theirs).max()
        # A zero steer torque is the two-input model (to rounding: the compiled sums run
        # over another number of terms).
        two = compiled.state_derivative(state, torques[:2])
        assert np.abs(compiled.state_derivative(state, np.append(torques[:2], 0.0))
                      - two).max() <= 1e-14 * np.abs(two).max()


def _power_balance(model, initial, torque_of_tick, duration, dt=0.01):
    """
    Energy gained over a run against the work of the held torques, tick by tick.

    Each torque acts on its joint's coordinate (rider lean, rear wheel angle, steer: the
    generalized forces of the generated INPUT_FORCES are unit vectors), and is held over a
    tick, so its work in the tick is exactly torque x the joint's angle change.
    """
    plant = sim.Plant(model, sim.initial_state(model, initial))
    joints = [names.FULL_STATE_INDEX[n] for n in ('rider_lean', 'rear_wheel_angle', 'steer')]
    energy0 = model.outputs(plant.state)['energy']
    work, worst, scale = 0.0, 0.0, abs(energy0)
    for k in range(int(round(duration / dt))):
        torques = np.asarray(torque_of_tick(k), dtype=float)
        before = plant.state[joints].copy()
        plant.step(torques, dt)
        assert not plant.fallen
        work += torques @ (plant.state[joints] - before)
        gained = model.outputs(plant.state)['energy'] - energy0
        worst = max(worst, abs(gained - work))
    # Relative to the energy, as the torque-free drift tests measure it.
    return worst / scale, abs(work) / scale


def test_steer_torque_power_balance_rigid_rider(rigid):
    """Steer torque x steer rate is dE/dt: E(t) - E(0) equals the steer torque's work."""
    rng = np.random.default_rng(3)
    steer = rng.uniform(-2.0, 2.0, size=500)
    error, work = _power_balance(rigid, {'rear_wheel_rate': -5.0 / 0.3},
                                 lambda k: (0.0, 0.0, steer[k]), 5.0)
    # The torque's work is over 1000 times the tolerance: a steer torque that did no work, or
    # the wrong work, fails.
    assert work > 1e3 * 1e-8
    assert error < 1e-8


def test_three_torque_power_balance_free_rider(free):
    """All three torques on the leaning rider: dE/dt = sum of torque x joint rate."""
    rng = np.random.default_rng(4)
    torques = rng.uniform([-5.0, -2.0, -2.0], [5.0, 2.0, 2.0], size=(100, 3))
    error, work = _power_balance(free, {'rear_wheel_rate': -5.0 / 0.3},
                                 lambda k: torques[k], 1.0)
    assert work > 1e3 * 1e-8
    assert error < 1e-8
