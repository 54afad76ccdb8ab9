"""
The project's model against BicycleParameters' own (bicycleparameters 1.5.2, a test dependency).

* Each of the ten measured bicycles alone (a Whipple bicycle: BF = B, no upper body, the
  rider lean locked): the eigenvalues of the project's linearization equal
  `Meijaard2007Model`'s at 0 to 10 m/s within 1e-9 relative, the weave and capsize speeds
  within 1e-6 m/s.
* Moore's leaning rider (`mooreriderlean2012_browser_jason`, Jason on the Browser): A and B
  equal `MooreRiderLean2012Model`'s on the states and inputs both models have within 1e-9,
  at 1 to 10 m/s; its rear frame alone is `meijaard2007_browser_jasonlegs`.
* BicycleParameters' data, read from the repository's copies, are the package's.
"""

import bicycleparameters
from bicycleparameters import parameter_dicts
from bicycleparameters.models import Meijaard2007Model, MooreRiderLean2012Model
from bicycleparameters.parameter_sets import Meijaard2007ParameterSet, \
    MooreRiderLean2012ParameterSet
from bike_lean_ros.model import bicycle_files, catalog, linear
from bike_lean_ros.model.bicycle import Bicycle
import numpy as np
import pytest

SPEEDS = np.linspace(0.0, 10.0, 21)
# The shared states and inputs: the project's names, Moore's.
SHARED_STATES = {'lean': 'q4', 'steer': 'q7', 'rider_lean': 'q9', 'lean_rate': 'u4',
                 'steer_rate': 'u7', 'rider_lean_rate': 'u9'}
SHARED_INPUTS = {'steer_torque': 'T7', 'rider_lean_torque': 'T9'}


def _sorted(values):
    values = np.asarray(values)
    return values[np.lexsort((values.imag, values.real))]


def _meijaard(parameters):
    values = {k: parameters.measured.nominal[k] for k in bicycle_files.BENCHMARK_KEYS}
    return Meijaard2007Model(Meijaard2007ParameterSet(dict(values, v=1.0), True))


@pytest.fixture(scope='module', params=catalog.bicycle_names())
def alone(request):
    """(name, the project's locked model, BicycleParameters' Meijaard2007Model)."""
    parameters = catalog.load_bicycle(request.param)
    return request.param, Bicycle(parameters, rigid_rider=True), _meijaard(parameters)


def test_each_bicycle_alone_has_meijaard2007models_eigenvalues(alone):
    name, model, theirs = alone
    for speed in SPEEDS:
        ours = _sorted(linear.lateral_eigenvalues(model, speed))
        reference = _sorted(theirs.calc_eigen(v=speed)[0])
        error = np.abs(ours - reference) / np.abs(reference)
        assert error.max() <= 1e-9, (name, speed, ours, reference)


def test_each_bicycle_alone_has_meijaard2007models_weave_and_capsize_speeds(alone):
    name, model, theirs = alone
    ours = linear.stability_speeds(lambda v: linear.lateral_eigenvalues(model, v))
    reference = linear.stability_speeds(lambda v: theirs.calc_eigen(v=v)[0])
    assert ours['weave'] == pytest.approx(reference['weave'], abs=1e-6), name
    if reference['capsize'] is None:      # the Yellowrev stays stable to 10 m/s
        assert ours['capsize'] is None, name
    else:
        assert ours['capsize'] == pytest.approx(reference['capsize'], abs=1e-6), name


def test_the_benchmark_alone_has_meijaard_2007s_printed_speeds():
    model = Bicycle(catalog.load_bicycle('benchmark'), rigid_rider=True)
    speeds = linear.stability_speeds(lambda v: linear.lateral_eigenvalues(model, v))
    assert speeds['weave'] == pytest.approx(4.292382536, abs=1e-9)
    assert speeds['capsize'] == pytest.approx(6.024262015, abs=1e-9)


def _moore(parameters, **overrides):
    return MooreRiderLean2012Model(MooreRiderLean2012ParameterSet(
        dict(parameters.measured.nominal, **overrides)))


@pytest.mark.parametrize('k9,c9', [(0.0, 0.0), (120.0, 0.0), (0.0, 35.0), (300.0, 50.0)])
@pytest.mark.parametrize('speed', [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0])
def test_the_leaning_rider_has_moore_2012s_a_and_b(speed, k9, c9):
    """MooreRiderLean2012Model's A and B on the shared states and inputs, k9, c9 as given."""
    from bike_lean_ros.model.parameters import BicycleParameters
    moore = catalog.load_bicycle(str(catalog.MOORE_BROWSER_JASON))
    assert (moore['k9'], moore['c9']) == (0.0, 0.0)      # the set's own
    parameters = BicycleParameters(dict(moore.values, k9=k9, c9=c9), measured=True)
    ours = linear.linearize(Bicycle(parameters), speed, steer_torque=True)
    theirs = _moore(moore, k9=k9, c9=c9)
    a, b = theirs.form_state_space_matrices(v=speed)
    rows = [ours.states.index(s) for s in SHARED_STATES]
    moore_rows = [theirs.state_vars.index(s) for s in SHARED_STATES.values()]
    columns = [ours.inputs.index(i) for i in SHARED_INPUTS]
    moore_columns = [theirs.input_vars.index(i) for i in SHARED_INPUTS.values()]
    our_a, their_a = ours.A[np.ix_(rows, rows)], a[np.ix_(moore_rows, moore_rows)]
    our_b, their_b = ours.B[np.ix_(rows, columns)], b[np.ix_(moore_rows, moore_columns)]
    assert np.abs(our_a - their_a).max() <= 1e-9 * np.abs(their_a).max()
    assert np.abs(our_b - their_b).max() <= 1e-9 * np.abs(their_b).max()
    # The other states do not enter the shared rows (ignorable: x, y, yaw, wheel angles).
    others = [i for i, s in enumerate(ours.states) if s not in SHARED_STATES]
    assert np.all(ours.A[np.ix_(rows, others)] == 0.0)
    if k9 or c9:     # the spring and damper matter: the matrices differ from k9 = c9 = 0
        plain, _ = _moore(moore).form_state_space_matrices(v=speed)
        assert np.abs(plain[np.ix_(moore_rows, moore_rows)] - their_a).max() > 1.0


def test_moores_rear_frame_is_meijaard2007_browser_jasonlegs():
    """C (the frame with Jason's legs) and E, re-expressed level: the legs-only set."""
    parameters = catalog.load_bicycle(str(catalog.MOORE_BROWSER_JASON))
    legs = parameter_dicts.meijaard2007_browser_jasonlegs
    for ours, theirs in [('IBFxx', 'IBxx'), ('IBFyy', 'IByy'), ('IBFzz', 'IBzz'),
                         ('IBFxz', 'IBxz'), ('mBF', 'mB'), ('xH', 'xH'), ('zH', 'zH'),
                         ('IHxx', 'IHxx'), ('IHxz', 'IHxz'), ('IHzz', 'IHzz'), ('w', 'w'),
                         ('c', 'c'), ('lam', 'lam')]:
        assert parameters[ours] == pytest.approx(legs[theirs], rel=1e-10), ours


def _combined_whipple(parameters):
    """Meijaard 2007 values of a split bicycle with BF and BR made one rear body B."""
    mass, centre, inertia = parameters.combined_rear_body()
    v = parameters.values
    values = {k: v[k] for k in ('w', 'c', 'lam', 'g', 'rR', 'mR', 'IRxx', 'IRyy', 'xH', 'zH',
                                'mH', 'IHxx', 'IHyy', 'IHzz', 'IHxz', 'rF', 'mF', 'IFxx',
                                'IFyy')}
    values.update(mB=mass, xB=centre[0], zB=centre[1], IBxx=inertia[0, 0],
                  IByy=inertia[1, 1], IBzz=inertia[2, 2], IBxz=inertia[0, 2], v=1.0)
    return values


def test_browser_with_jason_rigid_is_the_whipple_bicycle_of_his_rigid_body():
    """
    Locked, Moore's Browser + Jason is Meijaard2007Model's bicycle of C + G as one body.

    BicycleParameters' `meijaard2007_browser_jason` is not that body: its xB, zB and IB
    differ from C + G of `mooreriderlean2012_browser_jason` by up to 5e-5 (relative), and
    it has the wheels' IRxx and IFxx the other way round from the leaning set and the
    Browser's Benchmark.txt; so the locked model is checked against C + G, and the
    differences of the two sets are pinned here (this fails if BicycleParameters changes
    either).
    """
    parameters = catalog.load_bicycle(str(catalog.MOORE_BROWSER_JASON))
    locked = Bicycle(parameters, rigid_rider=True)
    combined = _combined_whipple(parameters)
    theirs = Meijaard2007Model(Meijaard2007ParameterSet(combined, True))
    for speed in SPEEDS:
        ours = _sorted(linear.lateral_eigenvalues(locked, speed))
        reference = _sorted(theirs.calc_eigen(v=speed)[0])
        assert (np.abs(ours - reference) / np.abs(reference)).max() <= 1e-9, speed
    printed = parameter_dicts.meijaard2007_browser_jason
    assert (printed['IRxx'], printed['IFxx']) == (combined['IFxx'], combined['IRxx'])
    assert printed['mB'] == pytest.approx(combined['mB'], rel=1e-15)
    for key in ('xB', 'zB', 'IBxx', 'IByy', 'IBzz', 'IBxz'):
        difference = abs(printed[key] / combined[key] - 1.0)
        assert 1e-6 < difference < 5e-5, key


# The values of the wheel's app-data copies that are not the repository's value rounded to
# the digits they print (BicycleParameters 1.5.2; both trees are the package's own).
APP_DATA_DIFFERS = {('browser', 'xB'), ('browserins', 'IBxz'), ('crescendo', 'IByy'),
                    ('crescendo', 'mB'), ('pista', 'zH'), ('rigid', 'mG'), ('rigid', 'mS'),
                    ('silver', 'rF')}


@pytest.mark.parametrize('name', catalog.bicycle_names())
def test_the_repositorys_benchmark_txt_files_are_the_packages_unrounded(name):
    """
    The wheel's app-data copies are the repository's files rounded, but for a few values.

    The project reads the repository's (full precision, the files `bicycleparameters.
    Bicycle(name, pathToData=...)` reads); the app-data copies feed its web app.
    """
    import pathlib
    folder = pathlib.Path(bicycleparameters.__file__).parent / 'app-data' / 'bicycles'
    cased = catalog.BICYCLES[catalog.bicycle_names().index(name)]
    shipped = folder / cased / 'Parameters' / f'{cased}Benchmark.txt'
    ours = catalog.load_bicycle(name).measured
    rounded = bicycle_files.read_benchmark_text(shipped)
    for line in shipped.read_text().splitlines():
        key, _, value = (part.strip() for part in line.partition('='))
        nominal = value.split('+/-')[0]
        decimals = len(nominal.partition('.')[2])
        same = round(ours.nominal[key], decimals) == pytest.approx(
            rounded.nominal[key], rel=1e-15, abs=1e-15)
        assert same != ((name, key) in APP_DATA_DIFFERS), (
            key, ours.nominal[key], rounded.nominal[key])
        assert ours.uncertainty[key] == pytest.approx(rounded.uncertainty[key], rel=1e-12)


def test_the_riders_file_is_what_its_generator_writes():
    """data/riders/jason.yaml is codegen/riders.py's output from the repository's data."""
    import yaml
    from bike_lean_ros.codegen import riders
    for rider in riders.RIDERS:
        path = catalog.DATA / 'riders' / f'{rider.lower()}.yaml'
        committed, generated = path.read_text(), riders.generate(rider)
        # The same header and keys; the same values to the last few bits: yeadon's
        # rotations run through numpy's BLAS, whose kernel (OPENBLAS_CORETYPE, the CPU)
        # can change the last bit of an inertia. 1e-12 is a thousand times that.
        assert [line for line in committed.splitlines() if line.startswith('#')] == \
            [line for line in generated.splitlines() if line.startswith('#')]
        ours, theirs = dict(_leaves(yaml.safe_load(committed))), dict(_leaves(
            yaml.safe_load(generated)))
        assert ours.keys() == theirs.keys(), rider
        for key, value in ours.items():
            if isinstance(value, float):
                assert value == pytest.approx(theirs[key], rel=1e-12, abs=1e-15), key
            else:
                assert value == theirs[key], key


def _leaves(tree, where=''):
    """Yield (path, value) of every leaf of a YAML document's mappings."""
    if isinstance(tree, dict):
        for key, value in tree.items():
            yield from _leaves(value, f'{where}/{key}')
    else:
        yield where, tree


@pytest.fixture(scope='module')
def seated_by_bicycleparameters(tmp_path_factory):
    """Each bicycle with each rider as BicycleParameters makes it (rider.configure_rider)."""
    import shutil
    from bicycleparameters import io, rider
    from bike_lean_ros.codegen import riders
    made = {}
    for person in riders.RIDERS:
        folder = tmp_path_factory.mktemp('riders') / person
        shutil.copytree(riders.RAW / 'riders' / person, folder)
        for name in riders.BICYCLES:
            target = folder / 'RawData' / f'{person}{name}YeadonCFG.txt'
            if not target.exists():
                shutil.copy(folder / 'RawData' / riders.configuration(person, name), target)
            bicycle = io.load_parameter_text_file(
                str(catalog.DATA / 'bicycles' / f'{name}Benchmark.txt'))
            measured = io.load_parameter_text_file(
                str(riders.RAW / 'bicycles' / name / 'RawData' / f'{name}Measured.txt'))
            _, _, combined = rider.configure_rider(str(folder), name, bicycle, measured, False)
            made[name.lower(), person.lower()] = combined
    return made


@pytest.mark.parametrize('name,person', [(n, r) for r in catalog.RIDERS
                                         for n in catalog.riders_bicycles(r)])
def test_a_rigid_rider_on_each_bicycle_is_bicycleparameters_rigid_rider(
        name, person, seated_by_bicycleparameters):
    """
    Locked, a bicycle with its rider is Meijaard2007Model's of BicycleParameters' seating.

    Split at the hips and put back together, the rider is BicycleParameters' whole rider,
    and the eigenvalues of the locked model are those of its combined bicycle at 0-10 m/s.
    """
    combined = seated_by_bicycleparameters[name, person]
    ridden = catalog.load_bicycle(name, person)
    mass, centre, inertia = ridden.combined_rear_body()
    nominal = {k: getattr(v, 'nominal_value', v) for k, v in combined.items()}
    assert mass == pytest.approx(nominal['mB'], rel=1e-12)
    assert centre == pytest.approx([nominal['xB'], nominal['zB']], rel=1e-12)
    assert inertia[[0, 1, 2, 0], [0, 1, 2, 2]] == pytest.approx(
        [nominal[k] for k in ('IBxx', 'IByy', 'IBzz', 'IBxz')], rel=1e-10)
    values = {k: nominal[k] for k in bicycle_files.BENCHMARK_KEYS}
    theirs = Meijaard2007Model(Meijaard2007ParameterSet(dict(values, v=1.0), True))
    locked = Bicycle(ridden, rigid_rider=True)
    for speed in SPEEDS:
        ours = _sorted(linear.lateral_eigenvalues(locked, speed))
        reference = _sorted(theirs.calc_eigen(v=speed)[0])
        assert (np.abs(ours - reference) / np.abs(reference)).max() <= 1e-9, speed


def test_a_principal_set_is_bicycleparameters_conversion_of_it():
    """Moore 2019's principal Browser + Jason, read as BicycleParameters converts it."""
    import yaml
    from bicycleparameters.parameter_sets import Moore2019ParameterSet
    path = catalog.DATA / 'parameter_sets' / 'principal-browserjason.yml'
    ours = catalog.load_bicycle(str(path))
    assert not ours.has_rider         # its rider P is one rigid body: a Whipple bicycle
    theirs = Moore2019ParameterSet(yaml.safe_load(path.read_text())['values']) \
        .to_parameterization('Meijaard2007').parameters
    for key in bicycle_files.BENCHMARK_KEYS:
        project = key.replace('B', 'BF', 1) if key[:2] in ('mB', 'xB', 'zB', 'IB') else key
        assert ours[project] == pytest.approx(theirs[key], rel=1e-12, abs=1e-15), key
    model = Meijaard2007Model(Meijaard2007ParameterSet(
        dict({k: theirs[k] for k in bicycle_files.BENCHMARK_KEYS}, v=1.0), True))
    locked = Bicycle(ours, rigid_rider=True)
    for speed in SPEEDS:
        mine = _sorted(linear.lateral_eigenvalues(locked, speed))
        reference = _sorted(model.calc_eigen(v=speed)[0])
        assert (np.abs(mine - reference) / np.abs(reference)).max() <= 1e-9, speed
