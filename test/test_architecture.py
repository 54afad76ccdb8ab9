"""The layering of docs/architecture.md: which package may import which, and no ROS below."""

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / 'bike_lean_ros'
# What each part of the package may import of the package (itself always). Imports inside
# functions count. The entry points (cli, bringup, __main__) and bench may import anything.
MAY_IMPORT = {
    'core': set(),
    'model': {'core'},
    'codegen': {'core', 'model'},
    'control': {'core', 'model'},
    'sim': {'core', 'model', 'control'},
    'analysis': {'core', 'model', 'control', 'sim'},
    'commands': {'core', 'model', 'control', 'sim', 'analysis'},
    'ros': {'core', 'model', 'control', 'sim', 'analysis'},
}
ROS_FREE = ('core', 'model', 'codegen', 'control', 'sim', 'commands')


def part_of(path):
    """Return the part of the package a file belongs to ('core', 'ros', 'cli', ...)."""
    return path.relative_to(PACKAGE).parts[0].removesuffix('.py')


def imported_modules(path):
    """Yield every module a file imports, at its top or inside functions."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def package_parts_imported(path):
    """Yield the parts of the package that a file imports."""
    for module in imported_modules(path):
        parts = module.split('.')
        if parts[0] == 'bike_lean_ros' and len(parts) > 1:
            yield parts[1]


LAYERED = sorted(p for p in PACKAGE.rglob('*.py') if part_of(p) in MAY_IMPORT)


@pytest.mark.parametrize('path', LAYERED, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_each_part_imports_only_the_parts_below_it(path):
    part = part_of(path)
    wrong = sorted(set(package_parts_imported(path)) - MAY_IMPORT[part] - {part})
    assert not wrong, f'{path.relative_to(PACKAGE)} ({part}/) imports {wrong}'


@pytest.mark.parametrize('path', [p for p in LAYERED if part_of(p) in ROS_FREE],
                         ids=lambda p: str(p.relative_to(PACKAGE)))
def test_the_ros_free_core_imports_no_ros(path):
    ros = [m for m in imported_modules(path)
           if m.split('.')[0] in ('rclpy', 'rosbags') or m.split('.')[0].endswith('_msgs')]
    assert not ros, f'{path.name} imports {ros}'


def test_every_module_is_in_a_part_of_the_layout():
    loose = sorted(p.name for p in PACKAGE.glob('*.py'))
    assert loose == ['__init__.py', '__main__.py', 'bringup.py', 'cli.py'], loose
    assert {part_of(p) for p in LAYERED} == set(MAY_IMPORT)
