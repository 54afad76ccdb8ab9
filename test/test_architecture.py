"""The layering of docs/architecture.md: the ROS-free core imports no ROS."""

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / 'bike_lean_ros'
ROS_FREE = sorted([*PACKAGE.glob('model/*.py'), *PACKAGE.glob('control/*.py'),
                   PACKAGE / 'sim.py', PACKAGE / 'names.py', PACKAGE / 'conventions.py',
                   PACKAGE / 'errors.py'])


def imported_modules(path):
    """Every module a file imports, at its top or inside functions."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


@pytest.mark.parametrize('path', ROS_FREE, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_the_ros_free_core_imports_no_ros(path):
    ros = [m for m in imported_modules(path)
           if m.split('.')[0] in ('rclpy', 'rosbags') or m.split('.')[0].endswith('_msgs')
           or m.startswith('bike_lean_ros.nodes') or m == 'bike_lean_ros.bringup']
    assert not ros, f'{path.name} imports {ros}'


def test_the_ros_free_core_was_found():
    assert len(ROS_FREE) >= 12
