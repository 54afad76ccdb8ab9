"""
Compile the plant's kernels, both ways, or load them from their caches: `python -m` this.

`scripts/_env.sh` runs it after installing the package, so that the nodes start without
compiling; the benchmark runs `warm_up()` to time a warm start. It warms numba's cache of
the JIT kernels, then builds the extension of `ahead.py` (a C compiler's work, about 10 s)
unless a fresh one is there. The nodes load that extension and never import numba; the JIT
kernels stay for a machine without a C compiler and for `BIKE_LEAN_ROS_KERNELS=jit`.

    python -m bike_lean_ros.model.warm_up [--cache-from MODEL_DIR]

`--cache-from` first adopts numba's cache of another copy of the same sources (the
checkout's, for the copy pip installed): numba keys its cache on the source file's time
and size and the code's hash, not its path, so the installed copy loads in a second what
would take a minute to compile again. It adopts that copy's extension too, if its manifest
holds for this copy's sources.
"""

import argparse
import glob
import os
import pathlib
import shutil
import subprocess
import sys
import time

from bike_lean_ros.core import paths
from bike_lean_ros.core.errors import EXIT_BAD_INPUT, EXIT_INTERRUPTED
from bike_lean_ros.model import ahead
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
import numpy as np


# The modules whose functions numba compiles (their cache is beside them in __pycache__).
KERNEL_MODULES = ('kernels', 'holonomic', 'dop853', '_generated_eom', 'batch')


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


def adopt_ahead(source_dir, target_dir):
    """
    Copy the extension `ahead.py` built in source_dir to target_dir; return whether it did.

    Only if it is fresh for the target's own sources (the manifest's key over its files).
    """
    manifest = ahead.fresh_manifest(source_dir)
    if manifest is None or ahead.source_key(manifest['files'], target_dir) != manifest['key']:
        return False
    try:
        ahead.manifest_path(target_dir).parent.mkdir(exist_ok=True)
        ahead.manifest_path(target_dir).unlink(missing_ok=True)
        ahead.replace_file(ahead.extension_path(source_dir), ahead.extension_path(target_dir))
        ahead.replace_file(ahead.manifest_path(source_dir), ahead.manifest_path(target_dir))
    except OSError:
        return False
    return True


def warm_up():
    """
    Load the kernels this process runs (compiling numba's if need be); return the seconds.

    About 10 s for numba's on a cold cache, well under 1 s on a warm one.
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
    # The batch of the vector environments (numba's JIT only: prange).
    from bike_lean_ros.model import batch
    batch.warm_up(model)
    return time.perf_counter() - start


def _build_ahead():
    """Build ahead.py's extension in a process of its own; return what to say of it."""
    start = time.perf_counter()
    # Its own process: the manifest lists the files of the kernels' modules, and no others.
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.model.ahead'],
                            cwd=pathlib.Path(__file__).resolve().parents[2])
    if result.returncode == 0:
        return f'compiled ahead of time in {time.perf_counter() - start:.1f} s'
    if result.returncode == EXIT_INTERRUPTED:
        raise KeyboardInterrupt
    return 'not compiled ahead of time (above)'


def main(argv=None):
    """Adopt a cache if asked, compile or load the kernels, and say how long it took."""
    parser = argparse.ArgumentParser(prog='python -m bike_lean_ros.model.warm_up')
    parser.add_argument('--cache-from', metavar='MODEL_DIR', type=pathlib.Path,
                        help="another copy's bike_lean_ros/model directory whose numba "
                        'cache and ahead-of-time kernels to adopt first')
    args = parser.parse_args(argv)
    if args.cache_from is not None and not args.cache_from.is_dir():
        print(f'{parser.prog}: error: --cache-from: {args.cache_from}: no such directory',
              file=sys.stderr)
        return EXIT_BAD_INPUT
    here = pathlib.Path(__file__).resolve().parent
    ahead_said = None
    if args.cache_from is not None and args.cache_from.resolve() != here:
        adopted = adopt_cache(args.cache_from, here)
        if adopt_ahead(args.cache_from, here):
            adopted, ahead_said = adopted + ['the ahead-of-time kernels'], 'adopted'
        print(f'bike_lean_ros: adopted the numba cache of {", ".join(adopted) or "nothing"} '
              f'from {args.cache_from}', file=sys.stderr)
    try:
        os.environ[ahead.CHOICE] = 'jit'     # numba's JIT kernels: warm their cache
        seconds = warm_up()
        del os.environ[ahead.CHOICE]
        if ahead_said is None:
            ahead_said = 'fresh' if ahead.fresh_manifest(here) else _build_ahead()
    except KeyboardInterrupt:
        print(f'{parser.prog}: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED
    import numba
    print(f'bike_lean_ros: compiled kernels ready: numba JIT in {seconds:.1f} s '
          f'(cache: {numba.config.CACHE_DIR or "beside " + str(here)}); {ahead_said}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
