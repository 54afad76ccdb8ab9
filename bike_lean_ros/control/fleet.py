"""
Fleet files: the bicycles of `bringup --bicycles N`, each with its scenario and start (ROS-free).

A fleet file (`config/fleets/three.yaml`)::

    description: three bicycles side by side     # optional
    bicycles:                                    # bike0, bike1, ... in this order
      - scenario: ../scenarios/paper.yaml        # relative to this file; default the paper's
        initial: {y: 4.0}                        # states by name (REP 103: 4 m to the left),
                                                 # over the scenario's initial
      - {initial: {lean: 0.05}}

Every key is checked (one line naming the file and the key): an unknown key, a scenario
file that does not load, an initial state outside the scenario's bounds
(`scenario.INITIAL_BOUNDS`), more than MAX_BICYCLES bicycles. Without a fleet file the N
bicycles ride the default scenario in lanes LANE metres apart (bike k at y = k LANE, model
signs: to the right of bike0; REP 103 y = -k LANE). Each bicycle's scenario is written as a
file of its own (`write_scenarios`), the scenario with the initial state merged in, for its
graph's plant and reference node.
"""

from dataclasses import dataclass
import pathlib

from bike_lean_ros.control import scenario
from bike_lean_ros.core import conventions, paths
from bike_lean_ros.core.errors import quote, quote_text
from bike_lean_ros.model.parameters import ParameterError, read_yaml
import yaml

MAX_BICYCLES = 64
LANE = 4.0          # [m] between the lanes of bicycles without a fleet file
TOP_KEYS = ('description', 'bicycles')
BICYCLE_KEYS = ('scenario', 'initial')


@dataclass(frozen=True)
class FleetBicycle:
    """One bicycle of a fleet: its namespace, scenario file and the initial state over it."""

    namespace: str
    scenario: pathlib.Path
    initial: dict


def namespaces(count, prefix=''):
    """Return the namespaces of `count` bicycles: /bike0, ... (under `prefix`, if given)."""
    return [f'{prefix.rstrip("/")}/bike{k}' for k in range(count)]


def lanes(count, scenario_path=None, prefix=''):
    """Return `count` bicycles on one scenario, bike k in the lane at y = k LANE [m]."""
    path = pathlib.Path(scenario_path or paths.config_file('scenarios/paper.yaml'))
    return [FleetBicycle(ns, path, {'y': k * LANE} if k else {})
            for k, ns in enumerate(namespaces(count, prefix))]


def load(path, rear_wheel_radius, count=None, prefix=''):
    """
    Return the FleetBicycles of a fleet file (the first `count`, if given).

    ParameterError names the file and the key of anything that cannot be used.
    """
    path = pathlib.Path(path)
    source = quote_text(str(path), 200)
    document = read_yaml(path)
    if not isinstance(document, dict):
        raise ParameterError(f'{source}: expected a mapping with a list `bicycles`, got '
                             f'{quote(document)}')
    for key in document:
        if key not in TOP_KEYS:
            raise ParameterError(f'{source}: {quote_text(key, 80)}: unknown key (expected '
                                 f'{", ".join(TOP_KEYS)})')
    if 'description' in document and not isinstance(document['description'], str):
        raise ParameterError(f'{source}: description: expected text, got '
                             f'{quote(document["description"])}')
    entries = document.get('bicycles')
    if not isinstance(entries, list) or not entries:
        raise ParameterError(f'{source}: bicycles: expected a non-empty list of bicycles, got '
                             f'{quote(entries)}')
    if len(entries) > MAX_BICYCLES:
        raise ParameterError(f'{source}: bicycles: at most {MAX_BICYCLES}, got {len(entries)}')
    if count is not None and count > len(entries):
        raise ParameterError(f'--bicycles: {count}, but {source} lists only {len(entries)} '
                             'bicycles')
    entries = entries[:count] if count is not None else entries
    return [_bicycle(entry, k, ns, path, source, rear_wheel_radius)
            for k, (entry, ns) in enumerate(zip(entries, namespaces(len(entries), prefix)))]


def _bicycle(entry, k, namespace, path, source, rear_wheel_radius):
    """Return the FleetBicycle of entry `k` of a fleet file, every key checked."""
    where = f'bicycles[{k}]'
    if entry is None:
        entry = {}
    if not isinstance(entry, dict):
        raise ParameterError(f'{source}: {where}: expected a mapping of '
                             f'{", ".join(BICYCLE_KEYS)}, got {quote(entry)}')
    for key in entry:
        if key not in BICYCLE_KEYS:
            raise ParameterError(f'{source}: {where}.{quote_text(key, 80)}: unknown key '
                                 f'(expected {", ".join(BICYCLE_KEYS)})')
    file = entry.get('scenario', None)
    if file is None:
        scenario_path = paths.config_file('scenarios/paper.yaml')
    elif isinstance(file, str) and file.strip():
        scenario_path = (path.parent / file).resolve()
    else:
        raise ParameterError(f'{source}: {where}.scenario: expected a file name, got '
                             f'{quote(file)}')
    try:
        scenario.load(scenario_path, rear_wheel_radius)
    except ParameterError as error:
        raise ParameterError(f'{source}: {where}.scenario: {error}') from None
    initial = scenario.check_initial(entry.get('initial', {}), rear_wheel_radius, source,
                                     prefix=f'{where}.initial.')
    return FleetBicycle(namespace, pathlib.Path(scenario_path), initial)


def _merged_initial(document, initial):
    """Return a scenario document's initial states with `initial` (model signs) over them."""
    merged = dict(document.get('initial') or {})
    if 'rear_wheel_rate' in initial:
        merged.pop('speed', None)
    signs = document.get('signs')
    merged.update((name, value if signs == conventions.BENCHMARK
                   else conventions.rep103_value(name, value))
                  for name, value in initial.items())
    return merged


def write_scenarios(bicycles, directory):
    """Write each bicycle's scenario, its initial state merged in; return the paths."""
    directory = pathlib.Path(directory)
    written = []
    for bicycle in bicycles:
        document = dict(read_yaml(bicycle.scenario))
        document['initial'] = _merged_initial(document, bicycle.initial)
        target = directory / f'{bicycle.namespace.strip("/").replace("/", "_")}.yaml'
        target.write_text(yaml.safe_dump(document, sort_keys=False))
        written.append(target)
    return written
