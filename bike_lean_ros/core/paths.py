"""
Where the package's configuration files are: the source tree, or the installed share/.

An install into an environment (`pip install .` into a virtual environment) puts the
package's ament index entry and its config/ under that environment's prefix; when
AMENT_PREFIX_PATH is unset, `ensure_ament_prefix` points it there, so that the commands and
the nodes run without a sourced ROS set-up.
"""

import os
import pathlib
import sys

PACKAGE = 'bike_lean_ros'


def installed_prefix():
    """Return the prefix of the environment this package is installed in, or None."""
    prefix = pathlib.Path(sys.prefix)
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
    return prefix if marker.is_file() else None


def ensure_ament_prefix():
    """Set AMENT_PREFIX_PATH to the installed prefix if it is unset; return its value."""
    if not os.environ.get('AMENT_PREFIX_PATH'):
        prefix = installed_prefix()
        if prefix is not None:
            os.environ['AMENT_PREFIX_PATH'] = str(prefix)
    return os.environ.get('AMENT_PREFIX_PATH', '')


def config_dir():
    """Return config/: beside the package in a checkout, else share/bike_lean_ros/config."""
    source = pathlib.Path(__file__).resolve().parents[2] / 'config'
    if (source / 'bicycle.yaml').is_file():
        return source
    if not os.environ.get('AMENT_PREFIX_PATH') and installed_prefix() is not None:
        return installed_prefix() / 'share' / PACKAGE / 'config'
    from ament_index_python.packages import get_package_share_directory
    return pathlib.Path(get_package_share_directory(PACKAGE)) / 'config'


def config_file(name):
    """Path of a file under config/ (e.g. 'bicycle.yaml', 'scenarios/paper.yaml')."""
    return config_dir() / name
