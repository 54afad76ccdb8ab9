"""
Compile the plant's numba kernels (or load them from numba's cache): `python -m` this.

`scripts/_env.sh` runs it after installing the package, so that the nodes start without
compiling; the benchmark runs it to time a warm start.

    python -m bike_lean_ros.model.warm_up [--cache-from MODEL_DIR]

`--cache-from` first adopts numba's cache of another copy of the same sources (the
checkout's, for the copy pip installed): numba keys its cache on the source file's time
and size and the code's hash, not its path, so the installed copy loads in a second what
would take a minute to compile again.
"""

import argparse
import glob
import os
import pathlib
import shutil
import sys
import time

from bike_lean_ros.core import paths
from bike_lean_ros.core.errors import EXIT_BAD_INPUT
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
import numpy as np


# The modules whose functions numba compiles (their cache is beside them in __pycache__).
KERNEL_MODULES = ('kernels', 'holonomic', 'dop853', '_generated_eom')


def adopt_cache(source_dir, target_dir):
    """
    Copy numba's cache of the kernels from source_dir to target_dir; return what was copied.

    Only for a module whose source is byte for byte the same in both; the target's source
    then takes the source's modification time, which numba's cache index records. A module
    left out is compiled again by `warm_up`, as without this.
    """
    source_dir, target_dir = pathlib.Path(source_dir), pathlib.Path(target_dir)
    adopted = []
    for name in KERNEL_MODULES:
        source, target = source_dir / f'{name}.py', target_dir / f'{name}.py'
        entries = sorted((source_dir / '__pycache__').glob(f'{glob.escape(name)}.*.nb[ic]'))
        try:
            if not entries or source.read_bytes() != target.read_bytes():
                continue
            (target_dir / '__pycache__').mkdir(exist_ok=True)
            for entry in entries:
                shutil.copy2(entry, target_dir / '__pycache__' / entry.name)
            stat = source.stat()
            os.utime(target, ns=(stat.st_atime_ns, stat.st_mtime_ns))
        except OSError:
            continue
        adopted.append(name)
    return adopted


def warm_up():
    """
    Compile every kernel with the types Bicycle passes; return the seconds it took.

    About 10 s on a cold cache, well under 1 s on a warm one.
    """
    start = time.perf_counter()
    model = Bicycle(BicycleParameters.from_yaml(paths.config_file('bicycle.yaml')))
    state = model.upright_state(5.0)
    model.state_derivative(state, (0.0, 0.0))
    model.rates(state)
    model.outputs(state)
    step = model.integrate(state, (0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 1.0, 1.0)
    model.integrate(step.state, (0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 1.0, 1.0,
                    (step.end_slope, step.end_input, np.zeros(2)))
    model.integrate(step.state, (0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 0.0, 0.0)  # a fall
    # The same kernels with the steer torque (a third input: same argument types).
    model.integrate(step.state, (0.0, 0.0, 0.0), 0.005, 0.005, 1e-11, 1e-11, 1.0, 1.0)
    return time.perf_counter() - start


def main(argv=None):
    """Adopt a cache if asked, compile or load the kernels, and say how long it took."""
    parser = argparse.ArgumentParser(prog='python -m bike_lean_ros.model.warm_up')
    parser.add_argument('--cache-from', metavar='MODEL_DIR', type=pathlib.Path,
                        help="another copy's bike_lean_ros/model directory whose numba "
                        'cache to adopt first')
    args = parser.parse_args(argv)
    if args.cache_from is not None and not args.cache_from.is_dir():
        print(f'{parser.prog}: error: --cache-from: {args.cache_from}: no such directory',
              file=sys.stderr)
        return EXIT_BAD_INPUT
    here = pathlib.Path(__file__).resolve().parent
    if args.cache_from is not None and args.cache_from.resolve() != here:
        adopted = adopt_cache(args.cache_from, here)
        print(f'bike_lean_ros: adopted the numba cache of {", ".join(adopted) or "nothing"} '
              f'from {args.cache_from}', file=sys.stderr)
    import numba
    print(f'bike_lean_ros: compiled kernels ready in {warm_up():.1f} s '
          f'(cache: {numba.config.CACHE_DIR or "beside " + str(here)})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
