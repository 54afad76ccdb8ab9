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
    # The live view: what it shows, Rerun's server and logging, a bag in it.
    'view': {'core', 'model', 'control', 'sim', 'analysis'},
    'ros': {'core', 'model', 'control', 'sim', 'analysis', 'view'},
    # The learning environments: on the ROS-free loop, drawn by analysis' animation (and,
    # render_mode human, in the live view).
    'envs': {'core', 'model', 'control', 'sim', 'analysis', 'view'},
    # bringup's rooms: the options, the nodes' arguments, the graph, the monitor, the summary.
    'bringup': {'core', 'model', 'control', 'sim', 'analysis', 'view', 'ros'},
}
ROS_FREE = ('core', 'model', 'codegen', 'control', 'sim', 'commands', 'envs', 'view')
# Modules that belong with ros/ where they sit: the policy server is an external
# controller of the graph (it imports rclpy and ros/), a node beside the environments.
WITH_ROS = ('envs/serve.py',)


def part_of(path):
    """Return the part of the package a file belongs to ('core', 'ros', 'cli', ...)."""
    if path.relative_to(PACKAGE).as_posix() in WITH_ROS:
        return 'ros'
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
    own = {path.relative_to(PACKAGE).parts[0]}     # a module WITH_ROS: its own folder too
    wrong = sorted(set(package_parts_imported(path)) - MAY_IMPORT[part] - {part} - own)
    assert not wrong, f'{path.relative_to(PACKAGE)} ({part}/) imports {wrong}'


@pytest.mark.parametrize('path', [p for p in LAYERED if part_of(p) in ROS_FREE],
                         ids=lambda p: str(p.relative_to(PACKAGE)))
def test_the_ros_free_core_imports_no_ros(path):
    ros = [m for m in imported_modules(path)
           if m.split('.')[0] in ('rclpy', 'rosbags') or m.split('.')[0].endswith('_msgs')]
    assert not ros, f'{path.name} imports {ros}'


def test_every_module_is_in_a_part_of_the_layout():
    loose = sorted(p.name for p in PACKAGE.glob('*.py'))
    assert loose == ['__init__.py', '__main__.py', 'cli.py'], loose
    assert {part_of(p) for p in LAYERED} == set(MAY_IMPORT)


# The sizes of docs/architecture.md: short modules and functions read as what they do.
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 60
GENERATED = PACKAGE / 'model' / '_generated_eom.py'     # generated, one term a line
TESTS = PACKAGE.parent / 'test'
HAND_WRITTEN = sorted(p for p in [*PACKAGE.rglob('*.py'), *TESTS.glob('*.py')] if p != GENERATED)


def test_the_size_rules_see_every_module():
    # Guards the two tests below against a glob that finds nothing.
    assert len(HAND_WRITTEN) > 80 and GENERATED.exists() and TESTS / 'conftest.py' in HAND_WRITTEN


def relative(path):
    """Return a file's path relative to the checkout, for test ids and messages."""
    return str(path.relative_to(PACKAGE.parent))


@pytest.mark.parametrize('path', HAND_WRITTEN, ids=relative)
def test_no_hand_written_module_is_over_500_lines(path):
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_MODULE_LINES, f'{relative(path)} has {lines} lines'


@pytest.mark.parametrize('path', HAND_WRITTEN, ids=relative)
def test_no_function_is_over_60_lines(path):
    long = [f'{node.name} ({node.end_lineno - node.lineno + 1} lines, line {node.lineno})'
            for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, f'{relative(path)}: {", ".join(long)}'


def module_name(path):
    """Return the dotted module name of a file of the package."""
    parts = ('bike_lean_ros',) + path.relative_to(PACKAGE).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def imported_package_modules(path, known):
    """
    Yield the modules of the package a file imports.

    A name imported from a package that is one of its modules counts as that module.
    """
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name in known)
        elif isinstance(node, ast.ImportFrom) and node.module in known:
            for alias in node.names:
                child = f'{node.module}.{alias.name}'
                yield child if child in known else node.module


def test_no_import_cycle():
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    paths = sorted(PACKAGE.rglob('*.py'))
    modules = [module_name(p) for p in paths]
    index = {m: i for i, m in enumerate(modules)}
    edges = {(index[module_name(p)], index[m])
             for p in paths for m in imported_package_modules(p, index)
             if m != module_name(p)}
    rows, columns = zip(*edges)
    graph = csr_matrix(([1] * len(edges), (rows, columns)), shape=(len(modules),) * 2)
    count, labels = connected_components(graph, directed=True, connection='strong')
    cycles = [sorted(m for m, label in zip(modules, labels) if label == component)
              for component in range(count) if list(labels).count(component) > 1]
    assert len(edges) > 100     # the graph was read
    assert not cycles, f'import cycles: {cycles}'
