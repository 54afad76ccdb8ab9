"""
Bicycles and riders by name or file (model/catalog.py, model/bicycle_files.py).

The default is config/bicycle.yaml to the bit; every named bicycle reads; a Whipple bicycle
is locked; bad input is one line and exit 2; each bicycle's nonlinear equations (the
compiled kernels) linearize by finite differences to the analytic (complex-step) Jacobian.
The comparisons with BicycleParameters' own models are in test_bicycleparameters.py.
"""

import math

from bike_lean_ros.model import bicycle_files, catalog, linear
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters, ParameterError
from cli_util import run_in_process
from conftest import BICYCLE_YAML
import numpy as np
import pytest

NAMES = catalog.bicycle_names()


def test_the_default_is_config_bicycle_yaml_to_the_bit():
    default = catalog.load_bicycle()
    assert default.as_tuple == BicycleParameters.from_yaml(BICYCLE_YAML).as_tuple
    assert catalog.load_bicycle('Benchmark').as_tuple == default.as_tuple
    assert (default['k9'], default['c9']) == (0.0, 0.0)


def test_the_benchmark_split_adds_up_to_its_benchmark_txt():
    """config/bicycle.yaml's BF + BR is the rear body B of BenchmarkBenchmark.txt."""
    default = catalog.load_bicycle('benchmark')
    b = default.measured.nominal
    mass, centre, inertia = default.combined_rear_body()
    assert mass == pytest.approx(b['mB'], rel=1e-15)
    assert centre == pytest.approx([b['xB'], b['zB']], rel=1e-14)
    assert inertia[[0, 1, 2, 0], [0, 1, 2, 2]] == pytest.approx(
        [b['IBxx'], b['IByy'], b['IBzz'], b['IBxz']], rel=1e-13)


@pytest.mark.parametrize('name', NAMES)
def test_each_named_bicycle_reads_with_its_uncertainties(name):
    parameters = catalog.load_bicycle(name.upper())
    assert parameters.name == name
    measured = parameters.measured
    assert set(bicycle_files.BENCHMARK_KEYS) <= set(measured.nominal)
    assert all(math.isfinite(v) and v >= 0.0 for v in measured.uncertainty.values())
    if name == 'benchmark':
        assert parameters.has_rider
        return
    assert not parameters.has_rider
    for key in ('mB', 'xB', 'zB', 'IBxx', 'IBxz'):
        assert parameters[key.replace('B', 'BF', 1)] == measured.nominal[key]


def test_browser_uncertainties_are_the_files():
    measured = catalog.load_bicycle('browser').measured
    assert measured.nominal['w'] == 1.121
    assert measured.uncertainty['w'] == 0.002
    assert measured.uncertainty['g'] == 0.01


def test_moores_leaning_jason_maps_body_for_body():
    """The mapping of Moore's bodies: hinge height rr - d4, G level, C pitched by lam."""
    jason = catalog.load_bicycle(str(catalog.MOORE_BROWSER_JASON))
    moore = jason.measured.nominal
    assert jason.has_rider
    assert jason['hR'] == pytest.approx(moore['rr'] - moore['d4'], rel=1e-15)
    assert jason['mBF'] == moore['mc'] and jason['mBR'] == moore['mg']
    assert jason['zBR'] == pytest.approx(moore['l6'] - jason['hR'], rel=1e-15)
    assert jason['IBRxz'] == moore['ig31']
    # The steer axis, wheelbase and trail Moore's d1, d2, d3 come from (the Browser's).
    assert jason['lam'] == pytest.approx(0.399680398707, abs=1e-13)
    assert jason['w'] == pytest.approx(1.121, abs=1e-12)
    assert jason['c'] == pytest.approx(0.0685808540382, abs=1e-12)


# Each rider's measured mass (his yeadon measurement file's), which yeadon scales him to.
RIDER_MASSES = {'jason': 83.5, 'luke': 84.273}
RIDDEN = [(n, r) for r in catalog.RIDERS for n in catalog.riders_bicycles(r)]


@pytest.mark.parametrize('name,rider', RIDDEN)
def test_a_rider_on_a_bicycle_is_its_frame_with_his_legs_and_his_upper_body(name, rider):
    """BF + BR is the bicycle's B with all of the rider; the hinge is at his hip joints."""
    ridden = catalog.load_bicycle(name, rider)
    assert ridden.has_rider and ridden.rider == rider
    seated = catalog._seated_bodies(rider)[catalog.BICYCLES[NAMES.index(name)]]
    b = ridden.measured.nominal
    mass, _, _ = ridden.combined_rear_body()
    rider = seated['lower']['mass'] + seated['upper']['mass']
    assert mass == pytest.approx(b['mB'] + rider, rel=1e-14)
    assert rider == pytest.approx(RIDER_MASSES[ridden.rider], rel=1e-12)
    assert ridden['hR'] == seated['hinge_height']
    assert ridden['mBR'] == seated['upper']['mass']
    for key in ('w', 'c', 'lam', 'rR', 'rF', 'mH', 'IHxz'):
        assert ridden[key] == b[key]


def test_a_parameter_set_file_reads_as_the_bicycle_it_names():
    path = catalog.DATA / 'parameter_sets' / 'benchmark-benchmark.yml'
    whipple = catalog.load_bicycle(str(path))
    assert not whipple.has_rider
    assert whipple['mBF'] == 85.0 and whipple['IBFxz'] == 2.4
    assert catalog.load_bicycle(str(BICYCLE_YAML)).as_tuple == catalog.load_bicycle().as_tuple


# -- the nonlinear equations against the analytic linearization --------------------------
def _central_difference(model, x0, h=1e-6):
    f = linear.state_function(model)
    u0 = np.zeros(2)
    columns = []
    for j in range(len(x0)):
        step = np.zeros(len(x0))
        step[j] = h
        columns.append((f(x0 + step, u0) - f(x0 - step, u0)) / (2 * h))
    return np.array(columns).T


@pytest.mark.parametrize('name,rider', [(n, None) for n in NAMES]
                         + RIDDEN
                         + [(str(catalog.MOORE_BROWSER_JASON), None)])
def test_finite_differences_of_the_compiled_equations_give_the_analytic_linearization(
        name, rider):
    parameters = catalog.load_bicycle(name, rider)
    model = Bicycle(parameters, rigid_rider=not parameters.has_rider)
    for speed in (1.0, 5.0):
        analytic = linear.linearize(model, speed).A
        numeric = _central_difference(model, linear.upright_state(model, speed))
        scale = np.abs(analytic).max()
        assert np.abs(numeric - analytic).max() <= 1e-7 * scale, (name, speed)


# -- bad input -----------------------------------------------------------------------------
TEXT = (catalog.DATA / 'bicycles' / 'BrowserBenchmark.txt').read_text()
BAD_FILES = [
    ('missing.txt', TEXT.replace('mB = 9.86+/-0.02\n', ''), 'mB: missing parameter'),
    ('word.txt', TEXT.replace('mB = 9.86', 'mB = heavy'), 'line 16: expected `key = value`'),
    ('nan.txt', TEXT.replace('mB = 9.86', 'mB = nan'), 'mB: expected a finite number'),
    ('inf.txt', TEXT.replace('w = 1.121', 'w = inf'), 'w: expected a finite number'),
    ('zero.txt', TEXT.replace('mB = 9.86', 'mB = 0.0'), 'mBF: must be positive'),
    ('radius.txt', TEXT.replace('rR = 0.3409', 'rR = -0.3409'), 'rR: must be positive'),
    ('inertia.txt', TEXT.replace('IBxx = 0.5296', 'IBxx = -0.5296'), 'not positive definite'),
    ('typo.txt', TEXT + 'mBB = 1.0\n', 'mBB: unknown parameter'),
    ('binary.txt', b'w = 1\n\x00\x01', 'binary file'),
    ('kind.yml', 'parameterization: moore2019\nvalues: {w: 1}\n',
     "parameterization: unknown 'moore2019'"),
    ('principal.yml', 'parameterization: principal\nvalues: {w: 1}\n',
     'alphaD: missing parameter of the principal parameterization'),
    ('nogeometry.yml', 'parameterization: mooreriderlean2012\nvalues: {'
     + ', '.join(f'{k}: {100.0 if k == "rf" else 0.5}'
                 for k in bicycle_files.MOORE_RIDER_LEAN_KEYS) + '}\n',
     'no upright configuration'),
]


@pytest.mark.parametrize('name,content,words', BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_a_bad_bicycle_file_is_one_line_and_exit_2(tmp_path, name, content, words):
    path = tmp_path / name
    (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
    with pytest.raises(ParameterError, match=None) as error:
        catalog.load_bicycle(str(path))
    assert str(path) in str(error.value) and words in str(error.value), str(error.value)
    result = run_in_process(['linearize', '--bicycle', path, '--speed', '5'])
    assert result.returncode == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and words in lines[0] and 'Traceback' not in result.stderr


@pytest.mark.parametrize('args,words', [
    (['linearize', '--bicycle', 'penny', '--speed', '5'], "unknown bicycle 'penny' (known: "),
    (['linearize', '--bicycle', 'browser', '--rider', 'zed', '--speed', '5'],
     "unknown rider 'zed' (known: jason, luke)"),
    (['linearize', '--bicycle', 'fisher', '--rider', 'jason', '--speed', '5'],
     'jason cannot be seated on the Fisher'),
    (['linearize', '--rider', 'jason', '--speed', '5'], 'already holds its rider'),
    (['design', '--bicycle', 'fisher'], 'fisher is a Whipple bicycle'),
    (['simulate', '--bicycle', 'pista', '--controller', 'lqr'], 'pista is a Whipple bicycle'),
    (['bicycles', '--show', '/no/such/file.txt'], '/no/such/file.txt: cannot read'),
    (['bicycles', '--rider', 'jason'], '--rider: give it with --show'),
    (['bicycles', '--show', 'x' * 5000], "unknown bicycle 'xxxx"),
    (['bicycles', '--show', ''], "--bicycle: expected a name or a file, got ''"),
    (['bicycles', '--show', 'browser', '--rider', ''], "unknown rider '' (known: jason, luke)"),
    (['linearize', '--bicycle', 'a\x01b', '--speed', '5'], 'unknown bicycle'),
])
def test_bad_names_are_one_line_and_exit_2(args, words):
    result = run_in_process(args)
    assert result.returncode == 2, result
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and words in lines[0], result.stderr


def test_bicycles_lists_every_bicycle_and_rider_with_its_source():
    result = run_in_process(['bicycles'])
    assert result.returncode == 0
    for name in NAMES:
        assert f'\n  {name} ' in result.stdout
        assert f'{name.capitalize()}Benchmark.txt' in result.stdout
    for rider in ('jason', 'luke'):
        assert f'{rider:<11} on browser, browserins, crescendo, rigid, silver, yellow, ' \
            'yellowrev' in result.stdout


def test_show_prints_the_values_with_their_uncertainties():
    result = run_in_process(['bicycles', '--show', 'Browser'])
    assert result.returncode == 0
    assert 'w      1.121 +/- 0.002' in result.stdout
    assert 'mBF    9.86' in result.stdout and 'no upper body' in result.stdout
    jason = run_in_process(['bicycles', '--show', 'browser', '--rider', 'jason'])
    assert 'browser with jason' in jason.stdout and 'k9     0.0' in jason.stdout


def test_linearize_of_a_whipple_bicycle_locks_the_rider(tmp_path):
    import json
    result = run_in_process(['linearize', '--bicycle', 'fisher', '--speed', '5', '--json'])
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert 'rider_lean' not in data['states'] and 'K0' in data


def test_the_hinges_spring_and_damper_linearize_as_a_torque_on_the_rider_lean():
    """k9 and c9 add -k9 and -c9 to the rider lean's generalized force, nothing else."""
    moore = catalog.load_bicycle(str(catalog.MOORE_BROWSER_JASON))
    sprung = BicycleParameters(dict(moore.values, k9=150.0, c9=20.0), measured=True)
    free, held = Bicycle(moore), Bicycle(sprung)
    for speed in (2.0, 6.0):
        a_free, a_held = linear.linearize(free, speed).A, linear.linearize(held, speed).A
        b = linear.linearize(free, speed).B[:, 0]        # the rider lean torque's column
        rows = list(free.states)
        lean, rate = rows.index('rider_lean'), rows.index('rider_lean_rate')
        expected = a_free.copy()
        expected[:, lean] -= 150.0 * b
        expected[:, rate] -= 20.0 * b
        assert np.abs(a_held - expected).max() <= 1e-12 * np.abs(a_free).max()
        numeric = _central_difference(held, linear.upright_state(held, speed))
        assert np.abs(numeric - a_held).max() <= 1e-7 * np.abs(a_held).max()


@pytest.mark.parametrize('command', [
    ['figures', '--out', '{out}'], ['sweep', 'config/sweeps/speeds.yaml', '--out', '{out}']])
def test_figures_and_sweep_refuse_a_whipple_bicycle_and_write_nothing(tmp_path, command):
    out = tmp_path / 'out'
    args = [a.format(out=out) for a in command] + ['--bicycle', 'fisher']
    result = run_in_process(args)
    assert result.returncode == 2, result
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and 'fisher is a Whipple bicycle' in lines[0], result.stderr
    assert not out.exists() or not any(out.iterdir())


def test_a_whipple_bicycle_builds_only_with_the_rider_locked():
    """Its upper body has no mass: the free-rider model of it would be singular."""
    whipple = catalog.load_bicycle('pista')
    with pytest.raises(ValueError, match='no upper body to lean'):
        Bicycle(whipple)
    assert Bicycle(whipple, rigid_rider=True).states[:2] == ('lean', 'steer')
