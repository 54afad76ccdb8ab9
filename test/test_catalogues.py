"""The topic catalogue and the parameter tables: what reads them agrees, the docs are current."""

import re

from bike_lean_ros.analysis import bags
from bike_lean_ros.control import config
from bike_lean_ros.core import graph, topics
from bike_lean_ros.ros import declarations
from conftest import ROOT
import pytest
from test_architecture import imported_modules

README_ROW = re.compile(r'^\| `([a-z_/]+)` \| ([a-z_]+(?:/msg)?/[A-Za-z0-9]+) \|')


def test_the_readme_topic_table_lists_exactly_the_catalogue_with_its_types():
    rows = [README_ROW.match(line) for line in (ROOT / 'README.md').read_text().splitlines()]
    listed = {m[1]: m[2] for m in rows if m}
    assert listed == topics.TYPES


@pytest.mark.parametrize('document, markdown, command', [
    ('topics.md', topics.markdown, 'python -m bike_lean_ros.core.topics --markdown'),
    ('parameters.md', declarations.markdown,
     'python -m bike_lean_ros.ros.declarations --markdown'),
    ('graph.md', graph.markdown, 'python -m bike_lean_ros.core.graph --markdown'),
])
def test_the_generated_docs_are_current(document, markdown, command):
    path = ROOT / 'docs' / document
    assert path.read_text() == markdown(), f'docs/{document} is out of date: {command} > ' \
        f'docs/{document}'


def test_the_generated_docs_name_every_topic_and_parameter():
    # Guards the test above against a generator that writes nothing.
    text = (ROOT / 'docs' / 'topics.md').read_text()
    assert all(f'| `{t.name}` | {t.msgtype} |' in text for t in topics.CATALOGUE)
    text = (ROOT / 'docs' / 'parameters.md').read_text()
    for node, settings in declarations.NODES.items():
        section = text.split(f'## {node}\n')[1].split('\n## ')[0]
        assert all(f'| `{s.name}` |' in section for s in settings), node
    assert '| `rate` | double | 200 | [1, 10000] Hz | at start |' in text
    assert '| `reference_time_constant` | double | 0.8 | (0, 10] s | live |' in text


def test_the_recorder_records_the_catalogue_with_the_classes_of_its_types():
    from bike_lean_ros.ros.nodes import recorder
    assert [name for name, _, _ in recorder.TOPICS] == list(topics.RECORDED)
    for name, cls, msgtype in recorder.TOPICS:
        assert msgtype == topics.TYPES[name]
        assert f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}' == msgtype
    assert set(recorder.STAMPED_PER_TICK) <= set(topics.RECORDED)
    storage = next(s for s in declarations.RECORDER_SETTINGS if s.name == 'storage')
    assert set(storage.choices) == set(recorder.STORAGES)


def test_the_bag_reader_and_the_jazzy_typestore_know_every_catalogue_type():
    from rosbags.typesys import get_typestore, Stores
    typestore = get_typestore(Stores.ROS2_JAZZY)
    assert bags.EXPECTED_TYPES == topics.TYPES
    for topic in topics.CATALOGUE:
        typestore.get_msgdef(topic.msgtype)          # raises for a type it does not know
    assert bags.PER_TICK_TOPICS == ('clock', 'joint_states', 'odom')


def test_the_parameter_tables_import_no_ros():
    path = ROOT / 'bike_lean_ros' / 'ros' / 'declarations.py'
    ros = [m for m in imported_modules(path)
           if m.split('.')[0] in ('rclpy', 'rosbags') or m.split('.')[0].endswith('_msgs')
           or m.startswith('bike_lean_ros.ros')]
    assert not ros


def test_every_node_table_is_consistent():
    for node, settings in declarations.NODES.items():
        names = [s.name for s in settings]
        assert len(names) == len(set(names)), node
        for s in settings:
            assert s.description, (node, s.name)
            if s.low is not None and not isinstance(s.default, (bool, str)):
                numbers = s.default if isinstance(s.default, list) else [s.default]
                low_ok = all((s.low < v) if s.low_open else (s.low <= v) for v in numbers)
                assert low_ok and (s.high is None or max(numbers) <= s.high), (node, s.name)
            if s.choices:
                assert s.default in s.choices, (node, s.name)
    assert set(declarations.SIM_TIME) == set(declarations.NODES)
    assert config.BY_NAME['rate'].read_only and not config.BY_NAME['mode'].read_only
