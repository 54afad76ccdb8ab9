"""
Bicycles and riders by name or by file: `load_bicycle(bicycle, rider)`.

The names are BicycleParameters' ten measured bicycles (their `<Name>Benchmark.txt`, in
bike_lean_ros/data/bicycles/, sources in bike_lean_ros/data/SOURCES.md) and its riders
(`jason`, `luke`); a file is the project's layout (config/bicycle.yaml), a
`<Name>Benchmark.txt` or a BicycleParameters parameter-set YAML (model/bicycle_files.py).
Nothing here imports BicycleParameters: the data the project needs at run time is in the
repository.

`load_bicycle()` with no arguments is `BicycleParameters.from_yaml(config/bicycle.yaml)`,
the paper's bicycle, unchanged. The Benchmark bicycle's rear frame already holds its rider,
so `benchmark` is that same file (the paper's split of it, Peterson & Hubbard 2008 Table 2),
its Benchmark.txt giving the values' uncertainties. Every other bicycle alone is a Whipple
bicycle (no upper body to lean: `has_rider` is False, lock the rider lean); with a rider its
rear frame carries the rider's lower body and the upper body leans about the hinge.
"""

import functools
import pathlib

from bike_lean_ros.core import paths
from bike_lean_ros.core.errors import quote, quote_text
from bike_lean_ros.model import bicycle_files
from bike_lean_ros.model.parameters import BicycleParameters, ParameterError, read_yaml, \
    ros_parameters

DATA = pathlib.Path(__file__).resolve().parent.parent / 'data'
BICYCLES = ('Benchmark', 'Browser', 'Browserins', 'Crescendo', 'Fisher', 'Pista', 'Rigid',
            'Silver', 'Yellow', 'Yellowrev')
# Each rider: its bodies seated on each bicycle it can ride (codegen/riders.py writes them).
RIDERS = {name: f'riders/{name}.yaml' for name in ('jason', 'luke')}
# Moore 2012's own leaning Jason on the Browser (MooreRiderLean2012Model's parameters).
MOORE_BROWSER_JASON = DATA / 'parameter_sets' / 'mooreriderlean2012-browserjason.yml'
SOURCE = ('BicycleParameters 1.5.2 (Moore, Hubbard, Kooijman, Dembia; BSD), '
          'data/bicycles/{name}/Parameters/{name}Benchmark.txt')
RIDER_SOURCE = ("yeadon 2.0.1's human from BicycleParameters 1.5.2's measurements (data/riders/"
                '{name}/RawData), seated by bicycleparameters.rider.rider_on_bike, split at '
                'the hip joints (bike_lean_ros/data/riders/{rider}.yaml)')


def bicycle_names():
    """Return the known bicycles' names as typed (lower case)."""
    return tuple(name.lower() for name in BICYCLES)


def load_bicycle(bicycle=None, rider=None):
    """
    Return the `BicycleParameters` of a bicycle (a name or a file) with a rider (a name).

    Besides its values (k9, c9: the hinge's spring and damper of a MooreRiderLean2012 set,
    else 0) the object carries `name`, `rider` and `measured` (a `bicycle_files.Measured`:
    the nominal values and uncertainties of the file it was read from, by that file's keys;
    None for the project's layout).
    Bad input raises ParameterError (one line naming the option or file and the key).
    """
    if rider is not None and not isinstance(rider, str):
        raise ParameterError(f'--rider: expected a name, got {rider!r}')
    if bicycle is None or str(bicycle).lower() == 'benchmark':
        return _benchmark(rider)
    text = str(bicycle)
    if text.lower() in bicycle_names():
        name = BICYCLES[bicycle_names().index(text.lower())]
        return _named(name, rider)
    if not text.strip():
        raise ParameterError(f'--bicycle: expected a name or a file, got {quote(text, 80)}')
    path = pathlib.Path(text)
    if not _exists(path) and '/' not in text and path.suffix == '':
        raise ParameterError(f'--bicycle: unknown bicycle {quote(text, 80)} (known: '
                             f'{", ".join(bicycle_names())}, or a file)')
    if rider is not None:
        raise ParameterError(f'--rider: a rider goes on a named bicycle ({", ".join(BICYCLES[1:])}'
                             f'), not on the file {quote_text(text, 80)}')
    return _from_file(path)


def _exists(path):
    """Return whether a path exists (False for a name too long or with a NUL character)."""
    try:
        return path.exists()
    except (OSError, ValueError):
        return False


def _benchmark(rider):
    if rider is not None:
        _seated_bodies(rider)
        raise ParameterError('--rider: the Benchmark bicycle already holds its rider (the '
                             "paper's split of it); "
                             f'{rider} rides {", ".join(riders_bicycles(rider))}')
    parameters = BicycleParameters.from_yaml(paths.config_file('bicycle.yaml'))
    measured = _catalogue_text('Benchmark')
    return _described(parameters, 'benchmark', None, measured)


def _seated_bodies(rider):
    """Return the rider's bodies on each bicycle it rides (data/riders/<rider>.yaml)."""
    if rider.lower() not in RIDERS:
        raise ParameterError(f'--rider: unknown rider {quote(rider, 80)} (known: '
                             f'{", ".join(RIDERS)})')
    return _read_seated_bodies(rider.lower())


@functools.cache    # the package's own files: read once a process (its nodes share them)
def _read_seated_bodies(rider):
    path = DATA / RIDERS[rider]
    data = read_yaml(path)
    try:
        return {name: data['bicycles'][name] for name in data['bicycles']}
    except (KeyError, TypeError):
        raise ParameterError(f'{path}: bicycles: missing (regenerate it: python -m '
                             'bike_lean_ros.codegen.riders)') from None


def riders_bicycles(rider):
    """Return the names of the bicycles a rider can ride (lower case)."""
    return tuple(name.lower() for name in _seated_bodies(rider))


@functools.cache    # the package's own files: read once a process (its nodes share them)
def _catalogue_text(name):
    return bicycle_files.read_benchmark_text(DATA / 'bicycles' / f'{name}Benchmark.txt')


def _named(name, rider):
    path = DATA / 'bicycles' / f'{name}Benchmark.txt'
    measured = _catalogue_text(name)
    if rider is None:
        parameters = BicycleParameters(bicycle_files.whipple_values(measured.nominal),
                                       source=f'{name} ({path.name})', measured=True)
        return _described(parameters, name.lower(), None, measured)
    bodies = _seated_bodies(rider)
    if name not in bodies:
        raise ParameterError(f'--rider: {rider} cannot be seated on the {name}: its '
                             'measurements lack the seat and handlebar geometry (rides: '
                             f'{", ".join(riders_bicycles(rider))})')
    values = bicycle_files.with_rider(measured.nominal, bodies[name])
    source = f'{name} ({path.name}) with {rider.lower()} ({RIDERS[rider.lower()]})'
    return _described(BicycleParameters(values, source=source, measured=True), name.lower(),
                      rider.lower(), measured)


def _from_file(path):
    """Read a file of any of the three formats, told apart by its suffix and its keys."""
    if path.suffix.lower() == '.txt':
        measured = bicycle_files.read_benchmark_text(path)
        parameters = BicycleParameters(bicycle_files.whipple_values(measured.nominal),
                                       source=path, measured=True)
        return _described(parameters, str(path), None, measured)
    data = read_yaml(path)
    if isinstance(data, dict) and 'parameterization' in data:
        measured = bicycle_files.read_parameter_set(path)
        if measured.parameterization in ('benchmark', 'principal'):
            convert = (bicycle_files.whipple_values if measured.parameterization == 'benchmark'
                       else bicycle_files.principal_values)
            parameters = BicycleParameters(convert(measured.nominal), source=path,
                                           measured=True)
            return _described(parameters, str(path), None, measured)
        values, passive = bicycle_files.moore_rider_lean_values(measured.nominal, path)
        return _described(BicycleParameters({**values, **passive}, source=path, measured=True),
                          str(path), None, measured)
    return _described(BicycleParameters.from_yaml(path), str(path), None, None)


def _described(parameters, name, rider, measured):
    parameters.name, parameters.rider, parameters.measured = name, rider, measured
    return parameters


def from_arguments(args):
    """Return the parameters an argparse namespace names: --bicycle/--rider, else --params."""
    bicycle, rider = getattr(args, 'bicycle', None), getattr(args, 'rider', None)
    if bicycle is None and rider is None:
        return read_params_file(args.params)
    return load_bicycle(bicycle, rider)


def read_params_file(path):
    """
    Return the bicycle of a parameter file (plain or ROS params-file YAML).

    The file gives the values (config/bicycle.yaml's layout) or names a bicycle of the
    catalogue (`bicycle:`, `rider:`, as bringup --bicycle writes for its nodes); a value
    given beside a name must be that bicycle's.
    """
    values = ros_parameters(read_yaml(path), path)
    if 'bicycle' in values or 'rider' in values:
        return from_mapping(values, path)
    return BicycleParameters(values, source=path)


def from_mapping(values, path):
    """Return the bicycle a parameter mapping names (`bicycle:`, `rider:`, and its values)."""
    values = dict(values)
    choice = {key: values.pop(key, None) for key in ('bicycle', 'rider')}
    for key, value in choice.items():
        if value is not None and not isinstance(value, str):
            raise ParameterError(f'{path}: {key}: expected a name, got {value!r:.200}')
    chosen = chosen_for_node(choice['bicycle'], choice['rider'], path)
    unknown = sorted(str(k) for k in values if k not in chosen.values)
    if unknown:
        raise ParameterError(f'{path}: {quote_text(unknown[0], 80)}: unknown parameter')
    same_values(chosen, values, path)
    return chosen


def chosen_for_node(bicycle, rider, where):
    """Return the bicycle of a node's `bicycle` and `rider`; ParameterError names `where`."""
    try:
        return require_rider(load_bicycle(bicycle or None, rider or None), 'bicycle')
    except ParameterError as error:
        text = str(error)
        for option in ('--bicycle', '--rider'):
            text = text.replace(option + ':', option.lstrip('-') + ':')
        raise ParameterError(f'{where}: {text}') from None


def same_values(chosen, values, where):
    """Return the chosen bicycle's values if `values` (a node's) equal them, else raise."""
    for name, value in values.items():
        if value != chosen[name]:
            raise ParameterError(
                f'{where}: {name}: {value!r} given beside bicycle {chosen.name}'
                + (f' with {chosen.rider}' if chosen.rider else '')
                + f', whose {name} is {chosen[name]!r}: give the bicycle or its values')
    return dict(chosen.values)


def require_rider(parameters, what='--bicycle'):
    """Raise ParameterError if the bicycle has no upper body to lean (a Whipple bicycle)."""
    if not parameters.has_rider:
        riders = '; '.join(f'{r} on {", ".join(riders_bicycles(r))}' for r in RIDERS)
        raise ParameterError(f'{what}: {getattr(parameters, "name", parameters.source)} is a '
                             'Whipple bicycle, with no upper body to lean: add --rider '
                             f'(known: {riders})')
    return parameters


def listing():
    """Return the lines of `bike-lean bicycles`: every bicycle and rider with its source."""
    lines = ['bicycles (--bicycle NAME, case-insensitive; or --bicycle FILE):']
    for name in BICYCLES:
        riders = [r for r in RIDERS if name.lower() in riders_bicycles(r)]
        extra = ' (its rear frame holds its rider: the default, config/bicycle.yaml, ' \
            'Peterson & Hubbard 2008 Table 2)' if name == 'Benchmark' else ''
        with_riders = f'; riders: {", ".join(riders)}' if riders else ''
        lines.append(f'  {name.lower():<11} {SOURCE.format(name=name)}{extra}{with_riders}')
    lines.append('riders (--rider NAME):')
    for rider in RIDERS:
        lines.append(f'  {rider:<11} on {", ".join(riders_bicycles(rider))}: '
                     + RIDER_SOURCE.format(name=rider.capitalize(), rider=rider))
    lines.append('files: config/bicycle.yaml layout, <Name>Benchmark.txt, parameter-set YAML '
                 f'(parameterization: {", ".join(bicycle_files.PARAMETERIZATIONS)}; e.g. '
                 f"Moore 2012's leaning Jason: {MOORE_BROWSER_JASON.relative_to(DATA.parent)})")
    return lines


def show(parameters):
    """Lines of `bike-lean bicycles --show NAME`: the file's values and the simulated ones."""
    lines = [f'{parameters.name}' + (f' with {parameters.rider}' if parameters.rider else '')
             + f' ({parameters.source})']
    measured = parameters.measured
    if measured is not None:
        lines.append(f'as read ({measured.parameterization} parameterization; nominal '
                     '+/- standard uncertainty):')
        for key, value in measured.nominal.items():
            spread = measured.uncertainty.get(key, 0.0)
            lines.append(f'  {key:<6} {value:.12g} +/- {spread:.3g}')
    lines.append('simulated (config/bicycle.yaml names; nominal values):')
    for key, value in parameters.values.items():
        lines.append(f'  {key:<6} {value!r}')
    if not parameters.has_rider:
        lines.append('  (no upper body: a Whipple bicycle; the rider lean is locked)')
    return lines
