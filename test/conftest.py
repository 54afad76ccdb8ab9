"""Shared fixtures: the models, and the published reference data in test/data."""

import json
import pathlib
import signal

from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
import domains
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
REFERENCE = ROOT / 'test' / 'data'
BICYCLE_YAML = ROOT / 'config' / 'bicycle.yaml'


def reference(name):
    """Load one published reference file of test/data (see its README for the sources)."""
    path = REFERENCE / name
    if not path.is_file():
        pytest.fail(f'reference data {path} is missing: the tests compare with it')
    return json.loads(path.read_text())


def pytest_configure(config):
    """Take Ctrl-C as Python does, however the suite was started."""
    # Started in the background of a shell without job control, pytest inherits SIGINT
    # ignored, and so would every command it starts: the tests that interrupt one would
    # wait in vain for it to end.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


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
