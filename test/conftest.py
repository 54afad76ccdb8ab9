"""
Shared fixtures: the models, the published reference data in test/data; the markers.

Every test that starts a ROS process is marked `graph`: by the fixtures that start them
(GRAPH_FIXTURES, at collection) or by hand (a module's pytestmark, a parametrization). A
test without the marker runs with test/no_ros on PYTHONPATH: a process of it that starts
rclpy fails and the test with it, so `-m "not graph"` starts no ROS process. Tests marked
`slow` get SLOW_TIMEOUT instead of pytest.ini's timeout.
"""

import json
import os
import pathlib
import shutil
import signal
import tempfile

from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
from bike_lean_ros.ros import runtime
import domains
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
REFERENCE = ROOT / 'test' / 'data'
BICYCLE_YAML = ROOT / 'config' / 'bicycle.yaml'
NO_ROS = ROOT / 'test' / 'no_ros'          # its sitecustomize refuses rclpy.init
# Fixtures that start ROS processes (test/graph_util.Graph, test/bag_util.Processes, the
# module's recorded bag); a test that uses one, even through another fixture, is `graph`.
GRAPH_FIXTURES = {'graph', 'processes', 'paper_run'}
SLOW_TIMEOUT = 1200     # [s] of a test marked slow (pytest.ini: the others)
# The session's own user directories (one for the session and its xdist workers, which
# inherit the variable): the suite reads nothing of the user's ~/.cache, ~/.config,
# ~/.local/share or ~/.ros, and writes nothing there. The designs of control/designs.py,
# matplotlib's matplotlibrc and font cache, Rerun's settings, ROS's logs, and whatever
# reads `~` itself (dask's ~/.config/dask): HOME is the session's too.
OWN_HOME = 'BIKE_LEAN_TEST_HOME'


def own_user_directories(home):
    """Return the variables that point every user cache and setting the code reads at home."""
    home = pathlib.Path(home)
    (home / 'home').mkdir(exist_ok=True)
    return {'HOME': str(home / 'home'),
            'XDG_CACHE_HOME': str(home / 'cache'), 'XDG_CONFIG_HOME': str(home / 'config'),
            'XDG_DATA_HOME': str(home / 'data'), 'XDG_STATE_HOME': str(home / 'state'),
            'BIKE_LEAN_ROS_DESIGN_CACHE': str(home / 'cache' / 'bike_lean_ros' / 'designs'),
            'MPLCONFIGDIR': str(home / 'config' / 'matplotlib'), 'ROS_HOME': str(home / 'ros')}


def reference(name):
    """Load one published reference file of test/data (see its README for the sources)."""
    path = REFERENCE / name
    if not path.is_file():
        pytest.fail(f'reference data {path} is missing: the tests compare with it')
    return json.loads(path.read_text())


def pytest_configure(config):
    """Take Ctrl-C as Python does; the graph's DDS profile; the session's own user directories."""
    # The tests' own probe nodes take the Fast DDS profile of the graph's processes (and the
    # processes they start inherit it): a graph that starts after a probe hears of it
    # within 250 ms, not at Fast DDS's default 3 s announcement (ros/fastdds_profile.xml).
    runtime.dds_profile(os.environ)
    if not os.environ.get(OWN_HOME):        # the first process of the session: make them
        os.environ[OWN_HOME] = tempfile.mkdtemp(prefix='bike_lean_test_home.')
        config.own_home = os.environ[OWN_HOME]
    os.environ.update(own_user_directories(os.environ[OWN_HOME]))
    os.environ.pop('ROS_LOG_DIR', None)     # ROS's logs under ROS_HOME
    # Started in the background of a shell without job control, pytest inherits SIGINT
    # ignored, and so would every command it starts: the tests that interrupt one would
    # wait in vain for it to end.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_unconfigure(config):
    """Remove the session's own user directories (by the process that made them)."""
    made = getattr(config, 'own_home', None)
    if made:
        shutil.rmtree(made, ignore_errors=True)


def pytest_collection_modifyitems(config, items):
    """Mark `graph` the tests that use a fixture starting ROS processes; time the slow."""
    for item in items:
        if GRAPH_FIXTURES & set(getattr(item, 'fixturenames', ())):
            item.add_marker(pytest.mark.graph)
        if item.get_closest_marker('slow') and not item.get_closest_marker('timeout'):
            item.add_marker(pytest.mark.timeout(SLOW_TIMEOUT))
    items[:] = heaviest_files_first(items)


# Rough seconds of a test, to order the files: a `slow` one, one that starts ROS processes,
# any other (the suite's own timings on its 2-core machine, by the order of magnitude).
WEIGHTS = {'slow': 40.0, 'graph': 4.0, None: 0.05}


def heaviest_files_first(items):
    """
    Return the items with their files in order of estimated time, heaviest first.

    Each file's tests stay together and in their order (a module's fixtures are set up
    once). With workers (scripts/test: one file to a worker, in this order) the long files
    start first and the short ones fill in at the end, rather than one long file last.
    """
    files, weight = {}, {}
    for item in items:
        kind = next((k for k in ('slow', 'graph') if item.get_closest_marker(k)), None)
        path = item.nodeid.partition('::')[0]
        files.setdefault(path, []).append(item)
        weight[path] = weight.get(path, 0.0) + WEIGHTS[kind]
    order = sorted(files, key=lambda f: -weight[f])      # stable: ties as collected
    return [item for f in order for item in files[f]]


@pytest.fixture(autouse=True)
def _no_ros_unless_graph(request, monkeypatch, tmp_path_factory):
    """In a test not marked `graph`: no rclpy.init, here or in a process it starts."""
    if request.node.get_closest_marker('graph'):
        yield
        return
    log = tmp_path_factory.getbasetemp() / 'rclpy_started_outside_graph_tests.log'
    before = log.read_text() if log.exists() else ''
    monkeypatch.setenv('BIKE_LEAN_TEST_NO_ROS', str(log))
    monkeypatch.setenv('PYTHONPATH', os.pathsep.join(
        [str(NO_ROS)] + [p for p in [os.environ.get('PYTHONPATH')] if p]))
    import rclpy.context        # in this process too (the import starts nothing)

    def refuse(*args, **kwargs):
        raise RuntimeError('rclpy.init in a test not marked graph (test/conftest.py)')
    monkeypatch.setattr(rclpy.context.Context, 'init', refuse)
    yield
    started = (log.read_text() if log.exists() else '')[len(before):]
    if started:
        pytest.fail(f'a test not marked graph started ROS processes: {started.strip()}')


@pytest.fixture(scope='session')
def derivation():
    """Return codegen.generate_eom.derive()'s result, derived once per session (~20 s)."""
    from bike_lean_ros.codegen import generate_eom
    return generate_eom.derive()


@pytest.fixture
def derived(derivation, monkeypatch):
    """Make generate_eom.derive() return the session's derivation (for the bench's use)."""
    from bike_lean_ros.codegen import generate_eom
    monkeypatch.setattr(generate_eom, 'derive', lambda: derivation)
    return derivation


@pytest.fixture(scope='session')
def parameters():
    return BicycleParameters.from_yaml(BICYCLE_YAML)


@pytest.fixture(scope='session')
def rigid(parameters):
    return Bicycle(parameters, rigid_rider=True)


@pytest.fixture(scope='session')
def free(parameters):
    return Bicycle(parameters)


@pytest.fixture(scope='session')
def whipple():
    return reference('whipple_benchmark.json')


@pytest.fixture(autouse=True)
def _domain_leases():
    """End the ROS domain leases of each test with it (test/domains.py)."""
    yield
    domains.release_all()


@pytest.fixture
def graph(tmp_path):
    """Give a graph test its own ROS domain; stop its processes by pid at the end."""
    from graph_util import Graph
    g = Graph(tmp_path)
    yield g
    g.stop()
