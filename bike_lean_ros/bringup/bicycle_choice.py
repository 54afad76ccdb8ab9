"""
bringup --bicycle/--rider: the run's params directory with that bicycle for every node.

The nodes read their bicycle from `<params>/bicycle.yaml`; for a chosen bicycle bringup
gives them a directory of its own (a temporary one, removed when bringup ends) holding the
other files of --params as they are and a bicycle.yaml that names the bicycle
(`bicycle:`, `rider:`), which each node resolves at its start (model/catalog.py: the
repository's data, no BicycleParameters).
"""

import atexit
import pathlib
import shutil
import tempfile


def add_arguments(parser):
    """Add --bicycle and --rider to bringup's parser."""
    parser.add_argument('--bicycle', metavar='NAME|FILE', default=None,
                        help='the bicycle of every node: a name of `bike-lean bicycles` or a '
                        'file (<Name>Benchmark.txt, a parameter-set YAML, the bicycle.yaml '
                        "layout); default: --params' bicycle.yaml")
    parser.add_argument('--rider', metavar='NAME', default=None,
                        help='a rider of `bike-lean bicycles` on --bicycle')


def params_dir(params, bicycle, rider):
    """
    Return the params directory of the run: `params`, or a copy naming the chosen bicycle.

    The bicycle is checked here first (one line, exit 2, before any node starts).
    """
    if bicycle is None and rider is None:
        return pathlib.Path(params)
    from bike_lean_ros.model import catalog
    import yaml
    if bicycle is not None and pathlib.Path(bicycle).exists():
        bicycle = str(pathlib.Path(bicycle).resolve())
    catalog.chosen_for_node(bicycle, rider, 'bringup')
    directory = pathlib.Path(tempfile.mkdtemp(prefix='bike_lean_bicycle_'))
    atexit.register(shutil.rmtree, directory, True)
    for path in sorted(pathlib.Path(params).glob('*.yaml')):
        if path.name != 'bicycle.yaml' and path.is_file():
            shutil.copy(path, directory / path.name)
    choice = {key: value for key, value in (('bicycle', bicycle), ('rider', rider))
              if value is not None}
    (directory / 'bicycle.yaml').write_text(
        '# Written by bike-lean-bringup --bicycle/--rider for the nodes of its run.\n'
        + yaml.safe_dump({'/**': {'ros__parameters': choice}}))
    return directory
