"""A pip install and a colcon build lay the package out as ament and `ros2 run` expect."""

import ast
import json
import os
from pathlib import Path
import re
import runpy
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
import time
import xml.etree.ElementTree as ET

import domains
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'bike_lean_ros'
_EXECUTABLES_PY = runpy.run_path(str(ROOT / PACKAGE / 'ros' / 'executables.py'))
EXECUTABLES = _EXECUTABLES_PY['EXECUTABLES']
CONSOLE_SCRIPTS = _EXECUTABLES_PY['CONSOLE_SCRIPTS']
START_DEADLINE = 120.0   # [s] for a node to log its start line (numba, a loaded machine)
# What of the checkout a colcon workspace's src/bike_lean_ros holds.
SOURCE_FILES = ('setup.py', 'setup.cfg', 'package.xml')
SOURCE_DIRS = ('resource', PACKAGE, 'config')
# Third-party modules the package imports -> the package.xml key that provides them, or
# None for those without a rosdep key (named in a package.xml comment as pip packages).
PYTHON_LIBRARIES = {
    'control': ('control', None),
    'dask': ('dask', None),
    'distributed': ('distributed', None),
    'matplotlib': ('matplotlib', 'python3-matplotlib'),
    'numba': ('numba', None),
    'numpy': ('numpy', 'python3-numpy'),
    'psutil': ('psutil', 'python3-psutil'),
    'rosbags': ('rosbags', None),
    'scipy': ('scipy', 'python3-scipy'),
    'sympy': ('sympy', 'python3-sympy'),
    'yaml': ('PyYAML', 'python3-yaml'),
    'tqdm': ('tqdm', None),
}


@pytest.fixture(scope='module')
def prefix(tmp_path_factory):
    """Install the source tree into a throw-away prefix, as `pip install .` does."""
    prefix = tmp_path_factory.mktemp('prefix')
    subprocess.run(
        # --ignore-installed: without it pip first uninstalls the package from the
        # environment it runs in (the project's .venv), then installs into the prefix.
        [sys.executable, '-m', 'pip', 'install', '--quiet', '--no-deps', '--ignore-installed',
         '--no-build-isolation', '--prefix', str(prefix), str(ROOT)],
        cwd=str(ROOT), check=True)
    return prefix


def _site_packages(prefix):
    version = f'python{sys.version_info[0]}.{sys.version_info[1]}'
    return prefix / 'lib' / version / 'site-packages'


def test_ament_index_finds_the_installed_package_prefix(prefix):
    code = textwrap.dedent("""
        import json
        from ament_index_python.packages import get_package_prefix
        from ament_index_python.packages import get_package_share_directory
        print(json.dumps([get_package_prefix('bike_lean_ros'),
                          get_package_share_directory('bike_lean_ros')]))
    """)
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix))
    out = subprocess.run([sys.executable, '-c', code], env=env, check=True,
                         capture_output=True, text=True, cwd=str(prefix)).stdout
    found_prefix, share = json.loads(out.strip().splitlines()[-1])
    assert found_prefix == str(prefix)
    assert share == str(prefix / 'share' / PACKAGE)


def test_install_contains_marker_package_xml_and_every_config_yaml(prefix):
    assert (prefix / 'share/ament_index/resource_index/packages' / PACKAGE).is_file()
    assert (prefix / 'share' / PACKAGE / 'package.xml').is_file()
    share_config = prefix / 'share' / PACKAGE / 'config'
    for pattern in ('*.yaml', 'scenarios/*.yaml'):
        for source in sorted((ROOT / 'config').glob(pattern)):
            relative = source.relative_to(ROOT / 'config')
            assert (share_config / relative).is_file(), f'{relative} not installed'


def test_every_node_module_and_bringup_is_an_executable():
    # A node module is one whose main() runs a node; common and runtime serve them.
    nodes = {path.stem for path in (ROOT / PACKAGE / 'ros' / 'nodes').glob('*.py')
             if 'runtime.run(' in path.read_text()}
    assert nodes == {'plant', 'controller', 'reference', 'recorder', 'path_follower',
                     'markers', 'viewer'}
    for name in nodes:
        assert EXECUTABLES[name] == f'{PACKAGE}.ros.nodes.{name}:main'
    assert EXECUTABLES['bringup'] == f'{PACKAGE}.bringup.main:entry'   # main, then a quick exit
    assert sorted(EXECUTABLES) == sorted(nodes | {'bringup'})


def test_bin_holds_only_the_prefixed_console_scripts(prefix):
    assert sorted(CONSOLE_SCRIPTS) == ['bike-lean', 'bike-lean-bringup']
    assert sorted(path.name for path in (prefix / 'bin').iterdir()) == sorted(CONSOLE_SCRIPTS)


def test_lib_package_dir_holds_exactly_the_node_executables(prefix):
    installed = sorted(path.name for path in (prefix / 'lib' / PACKAGE).iterdir())
    assert installed == sorted(EXECUTABLES)


@pytest.mark.parametrize('name, usage', [('bike-lean', 'usage: bike-lean'),
                                         ('bike-lean-bringup', 'usage: bringup')])
def test_console_script_runs_its_command_from_the_prefix(prefix, tmp_path, name, usage):
    env = dict(os.environ, PYTHONPATH=str(_site_packages(prefix)),
               AMENT_PREFIX_PATH=os.pathsep.join([str(prefix), sys.prefix]))
    result = subprocess.run([str(prefix / 'bin' / name), '--help'], env=env, cwd=tmp_path,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(usage)


OPTIONAL_LIBRARIES = {'rerun': ('rerun-sdk', 'view'), 'gymnasium': ('gymnasium', 'rl'),
                      # codegen/riders.py only (seating the riders again), never at run time
                      'bicycleparameters': ('BicycleParameters', 'riders'),
                      'yeadon': ('yeadon', 'riders')}


def test_install_requires_and_package_xml_name_every_imported_library(prefix):
    imported = set()
    for path in (ROOT / PACKAGE).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                imported |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                imported.add(node.module.split('.')[0])
    imported -= set(sys.stdlib_module_names) | {PACKAGE}
    metadata = next(_site_packages(prefix).glob(f'{PACKAGE}-*.dist-info')) / 'METADATA'
    # Optional libraries come with an extra (the live view: rerun-sdk, `.[view]`; the
    # learning environments: gymnasium, `.[rl]`).
    for module, (pip_name, extra) in OPTIONAL_LIBRARIES.items():
        assert module in imported, f'OPTIONAL_LIBRARIES names an unused library: {module}'
        assert re.search(rf'^Requires-Dist: {pip_name}\b.*extra == "{extra}"',
                         metadata.read_text(), re.M), f'{pip_name} missing from the {extra} extra'
        imported.discard(module)
    manifest = ET.parse(ROOT / 'package.xml').getroot()
    keys = {e.text for e in manifest if e.tag in ('depend', 'exec_depend')}
    comments = ' '.join(re.findall(r'<!--(.*?)-->', (ROOT / 'package.xml').read_text(), re.S))
    requires = {re.split(r'[ ;<>=!~]', line.split(':', 1)[1].strip())[0]
                for line in metadata.read_text().splitlines()
                if line.startswith('Requires-Dist:') and 'extra ==' not in line}
    ros = imported - set(PYTHON_LIBRARIES)
    assert ros, 'no ROS package imported?'
    assert ros <= keys, f'ROS packages missing from package.xml: {sorted(ros - keys)}'
    for module in sorted(imported & set(PYTHON_LIBRARIES)):
        pip_name, key = PYTHON_LIBRARIES[module]
        assert pip_name in requires, f'{pip_name} missing from install_requires'
        if key is None:
            assert f'"{pip_name}"' in comments, f'{pip_name}: no package.xml comment'
        else:
            assert key in keys, f'{key} missing from package.xml'
    assert set(PYTHON_LIBRARIES) <= imported, 'PYTHON_LIBRARIES names an unused library'
    assert requires == {pip_name for pip_name, _ in PYTHON_LIBRARIES.values()}
    tests = {e.text for e in manifest if e.tag == 'test_depend'}
    assert tests == {'ament_flake8', 'ament_pep257', 'python3-pytest'}


def test_the_install_holds_the_bicycles_and_riders_the_catalogue_reads(prefix):
    """model/catalog.py reads bike_lean_ros/data at run time: every file of it is there."""
    source = ROOT / PACKAGE / 'data'
    installed = _site_packages(prefix) / PACKAGE / 'data'
    wanted = [p.relative_to(source) for p in source.rglob('*')
              if p.is_file() and 'raw' not in p.relative_to(source).parts]
    assert wanted and all((installed / p).is_file() for p in wanted), [
        str(p) for p in wanted if not (installed / p).is_file()]


@pytest.mark.parametrize('name', sorted(EXECUTABLES))
def test_every_executable_is_installed_executable_where_ros2_run_looks(prefix, name):
    path = prefix / 'lib' / PACKAGE / name
    assert path.is_file(), f'{path} missing'
    mode = path.stat().st_mode
    assert mode & stat.S_IXUSR and mode & stat.S_IXOTH, f'{path} not executable'


@pytest.mark.parametrize('name', sorted(EXECUTABLES))
def test_trampoline_is_valid_sh_naming_its_module(prefix, name):
    path = prefix / 'lib' / PACKAGE / name
    text = path.read_text()
    module, func = EXECUTABLES[name].split(':')
    assert text.startswith('#!/bin/sh\n')
    assert f'from {module} import {func};' in text
    subprocess.run(['sh', '-n', str(path)], check=True)


def test_trampoline_runs_python_with_script_path_and_arguments(prefix, tmp_path):
    # The --prefix install has no bin/python3, so the trampoline falls back to
    # python3 on PATH: a fake one that echoes what it was given.
    fake_bin = tmp_path / 'bin'
    fake_bin.mkdir()
    fake = fake_bin / 'python3'
    fake.write_text('#!/bin/sh\nfor a in "$@"; do printf "%s\\n" "$a"; done\n')
    fake.chmod(0o755)
    name = sorted(EXECUTABLES)[0]
    path = prefix / 'lib' / PACKAGE / name
    env = dict(os.environ, PATH=f'{fake_bin}{os.pathsep}{os.environ["PATH"]}')
    out = subprocess.run([str(path), '--ros-args', '-p', 'a:=b c'], env=env,
                         check=True, capture_output=True, text=True).stdout
    args = out.splitlines()
    assert args[0] == '-c'
    assert f'from {EXECUTABLES[name].split(":")[0]} import' in args[1]
    assert Path(args[2]).resolve() == path.resolve()
    assert args[3:] == ['--ros-args', '-p', 'a:=b c']


# -- colcon ---------------------------------------------------------------------------------
def _colcon_build(workspace, *options):
    """Copy the package into workspace/src, `colcon build` it; return the install base."""
    source = workspace / 'src' / PACKAGE
    source.mkdir(parents=True)
    for name in SOURCE_FILES:
        shutil.copy2(ROOT / name, source / name)
    for name in SOURCE_DIRS:
        shutil.copytree(ROOT / name, source / name,
                        ignore=shutil.ignore_patterns('__pycache__', '*.pyc', '*.nbi', '*.nbc'))
    # COLCON_HOME: no defaults or mixins of the user's ~/.colcon.
    env = dict(os.environ, COLCON_HOME=str(workspace / 'colcon_home'))
    command = [sys.executable, '-m', 'colcon', '--log-base', str(workspace / 'log'), 'build',
               '--base-paths', 'src', '--build-base', str(workspace / 'build'),
               '--install-base', str(workspace / 'install'),
               '--event-handlers', 'desktop_notification-', *options]
    # Its own process group, so that a build that hangs is stopped with all its children.
    colcon = subprocess.Popen(command, cwd=workspace, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = colcon.communicate(timeout=600)
    finally:
        if colcon.poll() is None:
            os.killpg(colcon.pid, signal.SIGKILL)
            colcon.wait(10)
    assert colcon.returncode == 0, f'{out}\n{err}'
    assert 'Summary: 1 package finished' in out, out
    return workspace / 'install'


def _sourced_environment(install):
    """Return the environment after `. install/local_setup.sh`, over this venv's (rclpy's)."""
    base = dict(os.environ, AMENT_PREFIX_PATH=os.environ.get('AMENT_PREFIX_PATH', sys.prefix),
                PATH=os.pathsep.join([os.path.dirname(sys.executable), os.environ['PATH']]))
    out = subprocess.run(
        ['sh', '-c', '. "$1/local_setup.sh" && exec "$2" -c '
         '"import json, os; print(json.dumps(dict(os.environ)))"', 'sh', str(install),
         sys.executable], env=base, capture_output=True, text=True, check=True,
        timeout=120).stdout
    return json.loads(out.strip().splitlines()[-1])


def _ros2_run_lookup(env, cwd):
    """Find the package's executables as `ros2 run` does; where bike_lean_ros imports from."""
    code = textwrap.dedent("""
        import json, os
        from ament_index_python.packages import get_package_prefix
        import bike_lean_ros
        prefix = get_package_prefix('bike_lean_ros')
        found = {}
        for directory, dirs, files in os.walk(os.path.join(prefix, 'lib', 'bike_lean_ros')):
            dirs[:] = [d for d in dirs if d != '__pycache__']
            for name in files:
                path = os.path.join(directory, name)
                if os.access(path, os.X_OK):
                    found[name] = path
        print(json.dumps([prefix, found, bike_lean_ros.__file__]))
    """)
    out = subprocess.run([sys.executable, '-c', code], env=env, cwd=str(cwd), check=True,
                         capture_output=True, text=True, timeout=120).stdout
    return json.loads(out.strip().splitlines()[-1])


def _check_colcon_install(install, workspace):
    """Check an isolated colcon install; return prefix, executables, environment, module."""
    prefix = install / PACKAGE    # colcon's default, isolated layout
    assert sorted(p.name for p in (prefix / 'bin').iterdir()) == sorted(CONSOLE_SCRIPTS)
    assert sorted(p.name for p in (prefix / 'lib' / PACKAGE).iterdir()) == sorted(EXECUTABLES)
    assert (prefix / 'share' / PACKAGE / 'package.xml').is_file()
    env = _sourced_environment(install)
    assert env['AMENT_PREFIX_PATH'].split(os.pathsep)[0] == str(prefix)
    found_prefix, executables, module = _ros2_run_lookup(env, workspace)
    assert found_prefix == str(prefix)
    assert sorted(executables) == sorted(EXECUTABLES)
    # The workspace's copy runs, not the checkout nor the venv's installed copy.
    assert Path(module).resolve().is_relative_to(workspace.resolve()), module
    for name in CONSOLE_SCRIPTS:
        assert shutil.which(name, path=env['PATH']) == str(prefix / 'bin' / name)
    return prefix, executables, env, module


@pytest.mark.graph     # it starts the installed nodes
def test_colcon_build_installs_nodes_that_ros2_run_finds_and_starts(tmp_path):
    workspace = tmp_path / 'ws'
    install = _colcon_build(workspace)
    prefix, executables, env, module = _check_colcon_install(install, workspace)
    # A plain install copies the modules into the install space.
    assert Path(module).is_relative_to(prefix), module
    assert Path(executables['controller']) == prefix / 'lib' / PACKAGE / 'controller'
    config = prefix / 'share' / PACKAGE / 'config'
    env.update(ROS_DOMAIN_ID=str(domains.of_this_test()),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1',
               RCUTILS_LOGGING_BUFFERED_STREAM='0')
    log_path = tmp_path / 'controller.log'
    with open(log_path, 'w') as log:
        process = subprocess.Popen(
            [executables['controller'], '--ros-args', '--params-file',
             str(config / 'bicycle.yaml'), '--params-file', str(config / 'controller.yaml')],
            env=env, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True)
    start_line = re.compile(r'\[controller\]: \w+ controller at [0-9.]+ Hz')
    try:
        deadline = time.monotonic() + START_DEADLINE
        while not start_line.search(log_path.read_text()) and time.monotonic() < deadline:
            try:
                process.wait(0.05)    # poll: returns at once if the node died
                break
            except subprocess.TimeoutExpired:
                pass
        assert start_line.search(log_path.read_text()), log_path.read_text()
        assert process.poll() is None, log_path.read_text()
        process.send_signal(signal.SIGINT)
        assert process.wait(30) == 0, log_path.read_text()
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(10)


@pytest.mark.graph     # it starts the installed nodes
def test_colcon_symlink_install_runs_the_nodes_from_the_workspace_source(tmp_path):
    workspace = tmp_path / 'ws'
    install = _colcon_build(workspace, '--symlink-install')
    _, executables, env, module = _check_colcon_install(install, workspace)
    # `setup.py develop`: the modules are the workspace's sources, not copies.
    source = workspace / 'src' / PACKAGE / PACKAGE / '__init__.py'
    assert Path(module).resolve() == source.resolve(), module
    # The node runs and checks its parameters (no ROS graph needed for that).
    result = subprocess.run([executables['plant'], '--ros-args', '-p', 'mR:=-2.0'],
                            env=dict(env, ROS_DOMAIN_ID=str(domains.of_this_test()),
                                     ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'),
                            cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    assert 'mR: must be positive' in result.stderr


def test_the_installed_commands_run_without_a_ros_set_up(tmp_path):
    # .venv is what `pip install .` makes of an environment (scripts/_env.sh does it): with
    # no AMENT_PREFIX_PATH the ROS-free commands find their config, the nodes rclpy's.
    env = {k: v for k, v in os.environ.items() if k != 'AMENT_PREFIX_PATH'}
    bin_dir = Path(sys.prefix) / 'bin'
    result = subprocess.run([str(bin_dir / 'bike-lean'), 'linearize', '--speed', '5', '--json'],
                            env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)['speed'] == 5.0
    out = tmp_path / 'run.csv'
    result = subprocess.run([str(bin_dir / 'bike-lean'), 'simulate', '--duration', '0.5',
                             '--output', str(out)], env=env, cwd=tmp_path,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert len(out.read_text().splitlines()) == 1 + 101


@pytest.mark.graph
def test_an_installed_node_starts_without_a_ros_set_up(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != 'AMENT_PREFIX_PATH'}
    env.update(ROS_DOMAIN_ID=str(domains.of_this_test()),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    plant = Path(sys.prefix) / 'lib' / PACKAGE / 'plant'
    result = subprocess.run([str(plant), '--ros-args', '-p', 'start_timeout:=1.0'], env=env,
                            cwd=tmp_path, capture_output=True, text=True, timeout=120)
    # Alone, it waits for a controller, then gives up (exit 1): rclpy came up without one.
    assert result.returncode == 1, result.stderr
    assert 'gave up after 1 s waiting for the controller' in result.stderr
    assert 'Traceback' not in result.stderr
