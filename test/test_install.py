"""A pip install lays the package out as ament and `ros2 run` expect."""

import json
import os
from pathlib import Path
import runpy
import stat
import subprocess
import sys
import textwrap

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'bike_lean_ros'
_EXECUTABLES_PY = runpy.run_path(str(ROOT / PACKAGE / 'executables.py'))
EXECUTABLES = _EXECUTABLES_PY['EXECUTABLES']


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
