"""The suite reads nothing of the user's: its processes keep their caches and settings apart."""

import json
import os
import pathlib
import subprocess
import sys

import conftest

ROOT = pathlib.Path(__file__).resolve().parents[1]
_WHERE = """
import json, os, matplotlib
from bike_lean_ros.control import designs
print(json.dumps([str(designs.directory()), matplotlib.get_configdir(),
                  matplotlib.get_cachedir(), os.path.expanduser('~')]))
"""


def test_a_process_of_the_tests_keeps_designs_and_settings_in_the_sessions_home():
    home = pathlib.Path(os.environ[conftest.OWN_HOME])
    assert home.is_dir() and pathlib.Path.home() == home / 'home'    # dask reads ~/.config
    result = subprocess.run([sys.executable, '-c', _WHERE], cwd=ROOT, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    for where in json.loads(result.stdout):
        assert pathlib.Path(where).is_relative_to(home), where
    assert os.environ['ROS_HOME'] == str(home / 'ros') and 'ROS_LOG_DIR' not in os.environ
