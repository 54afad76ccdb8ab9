"""Where the package's configuration files are: the source tree, or the installed share/."""

import pathlib

PACKAGE = 'bike_lean_ros'


def config_dir():
    """Return config/: beside the package in a checkout, else share/bike_lean_ros/config."""
    source = pathlib.Path(__file__).resolve().parents[2] / 'config'
    if (source / 'bicycle.yaml').is_file():
        return source
    from ament_index_python.packages import get_package_share_directory
    return pathlib.Path(get_package_share_directory(PACKAGE)) / 'config'


def config_file(name):
    """Path of a file under config/ (e.g. 'bicycle.yaml', 'scenarios/paper.yaml')."""
    return config_dir() / name
