"""
The guard of the tests not marked `graph`: a process of theirs that starts rclpy fails.

conftest.py puts this directory on PYTHONPATH and names a log file in
BIKE_LEAN_TEST_NO_ROS for every test without the `graph` marker; Python then imports this
module at start-up in each process the test starts. Once `rclpy.context` loads, its
`Context.init` (what `rclpy.init` calls) writes the command line to the log and raises, so
that `-m "not graph"` provably starts no ROS process: the test fails, naming the command.
"""

import importlib.util
import os
import sys

_LOG = os.environ.get('BIKE_LEAN_TEST_NO_ROS')


class _Guard:
    """A meta path finder that finds nothing but wraps rclpy.context once it is loaded."""

    def find_spec(self, name, path=None, target=None):
        if name != 'rclpy.context':
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        load = spec.loader.exec_module

        def exec_module(module):
            load(module)
            module.Context.init = _refuse
        spec.loader.exec_module = exec_module
        return spec


def _refuse(*args, **kwargs):
    with open(_LOG, 'a', encoding='utf-8') as log:
        log.write(' '.join(sys.argv) + '\n')
    raise RuntimeError('rclpy.init in a test not marked graph (test/conftest.py)')


if _LOG:
    sys.meta_path.insert(0, _Guard())
