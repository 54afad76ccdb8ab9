"""
The plant's kernels compiled ahead of time: a C extension that numba's pycc builds once.

A process that loads this extension never imports numba. numba's import and the load of its
cached machine code cost 0.5-1 s of every start (LLVM alone is a 100 MB library), and the
plant needs both before its first step. The extension holds the same compiled code as the
JIT kernels: `kernels.rates`, `derivative`, `energies` and `dop853.integrate`, built from
the same Python functions for the argument types `bicycle.Bicycle` passes, with numba's
generic x86-64 target. Its results equal the JIT's to the bit (tested).

    python -m bike_lean_ros.model.ahead     # build it (warm_up runs this)

`load()` returns the extension only if it was built from the sources as they are now: the
build writes a manifest beside it with the SHA-256 of every file the kernels were compiled
from (this package's modules and scipy's DOP853 tables). Otherwise it returns None and
`bicycle` takes numba's JIT kernels instead, as it does when no C compiler could build the
extension, or when `BIKE_LEAN_ROS_KERNELS=jit` asks for them. numba marks pycc as pending
deprecation (since 0.57; requirements.txt pins numba): without it the build fails, saying
why, and the JIT kernels stay. Until it builds, this module imports nothing but a few
modules of the standard library.
"""

import argparse
import hashlib
import importlib.machinery
import importlib.util
import json
import os
import pathlib
import sys

from bike_lean_ros.core.errors import EXIT_FAILURE, EXIT_INTERRUPTED

NAME = '_plant_kernels'          # the extension's module name (its PyInit symbol)
CHOICE = 'BIKE_LEAN_ROS_KERNELS'  # 'jit': numba's just-in-time kernels even when built
MODEL_DIR = pathlib.Path(__file__).resolve().parent
_ROOTS = ('bike_lean_ros', 'scipy')   # the packages whose files the manifest lists


def extension_path(model_dir=MODEL_DIR):
    """Return where the extension of the model directory `model_dir` lives."""
    return pathlib.Path(model_dir) / '__pycache__' / (
        NAME + importlib.machinery.EXTENSION_SUFFIXES[0])


def manifest_path(model_dir=MODEL_DIR):
    """Return where the manifest of the extension of `model_dir` lives."""
    return pathlib.Path(model_dir) / '__pycache__' / f'{NAME}.json'


def _root_dir(root, model_dir):
    """Return the directory of package `root` the manifest's paths are relative to."""
    if root == 'bike_lean_ros':
        return pathlib.Path(model_dir).parent
    spec = importlib.util.find_spec(root)      # a top-level package: nothing is imported
    return pathlib.Path(spec.origin).parent


def source_key(files, model_dir=MODEL_DIR):
    """Return the SHA-256 of the listed files' contents ('root/relative path'), or None."""
    digest = hashlib.sha256()
    try:
        for entry in files:
            root, relative = entry.split('/', 1)
            if root not in _ROOTS or pathlib.PurePath(relative).is_absolute() \
                    or '..' in pathlib.PurePath(relative).parts:
                return None
            digest.update(f'{root}/{relative}\0'.encode())
            digest.update(hashlib.sha256(
                (_root_dir(root, model_dir) / relative).read_bytes()).digest())
    except (OSError, AttributeError, TypeError, ValueError):
        return None
    return digest.hexdigest()


def fresh_manifest(model_dir=MODEL_DIR):
    """Return the manifest of `model_dir`'s extension if built from its sources as they are."""
    try:
        manifest = json.loads(manifest_path(model_dir).read_text())
        files = manifest['files']
        built = manifest['built'] is True and manifest['key'] == source_key(files, model_dir)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return manifest if built and extension_path(model_dir).is_file() else None


def load(model_dir=MODEL_DIR):
    """Return the extension module if it is built and fresh, else None (take the JIT's)."""
    if os.environ.get(CHOICE, '') == 'jit' or fresh_manifest(model_dir) is None:
        return None
    loaded = sys.modules.get(NAME)
    if loaded is not None:
        return loaded
    path = str(extension_path(model_dir))
    spec = importlib.util.spec_from_file_location(
        NAME, path, loader=importlib.machinery.ExtensionFileLoader(NAME, path))
    try:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except ImportError:      # another numpy's ABI, a truncated file: take the JIT's
        return None
    sys.modules[NAME] = module
    return module


def _signatures():
    """Return {name: (the function to compile, its numba signature)}; imports numba."""
    from bike_lean_ros.model import dop853, kernels
    import numba
    from numba import types

    real, matrix = types.Array(types.float64, 1, 'C'), types.Array(types.float64, 2, 'C')
    energies = types.Tuple((real, real, types.float64, types.float64))
    integrate = dop853.integrate

    def integrate_plain(state, torques, duration, step_size, guess, model, tolerances,
                        limits, known):
        # dop853.Advanced as a plain tuple (the extension cannot box a named tuple).
        advanced = integrate(state, torques, duration, step_size, guess, model, tolerances,
                             limits, known)
        return (advanced[0], advanced[1], advanced[2], advanced[3], advanced[4],
                advanced[5], advanced[6], advanced[7], advanced[8])

    advanced = types.Tuple((real, types.float64, types.float64, types.int64, types.float64,
                            types.int64, real, matrix, energies))
    return {
        'rates': (kernels.rates.py_func, types.UniTuple(real, 2)(
            real, types.boolean, types.float64, real)),
        'derivative': (kernels.derivative.py_func, types.Tuple((real, types.float64))(
            real, real, types.boolean, types.float64, real)),
        'energies': (kernels.energies.py_func, energies(
            real, types.boolean, types.float64, real, real, types.float64)),
        'integrate': (numba.njit(integrate_plain).py_func, advanced(
            real, real, types.float64, types.float64, types.float64,
            types.Tuple((types.boolean, real, real, types.float64)),
            types.UniTuple(types.float64, 2), types.UniTuple(types.float64, 2),
            types.Tuple((real, matrix, real)))),
    }


def _compiled_from(model_dir):
    """Return every file the kernels' modules were read from, as 'root/relative path'."""
    files = set()
    for module in list(sys.modules.values()):
        name = getattr(module, '__name__', None) or ''
        origin = getattr(module, '__file__', None)
        if origin is None or not name.startswith('bike_lean_ros'):
            continue
        origin = pathlib.Path(origin).resolve()
        for root in _ROOTS:
            base = _root_dir(root, model_dir).resolve()
            if origin.is_relative_to(base):
                files.add(f'{root}/{origin.relative_to(base).as_posix()}')
    # dop853 reads scipy's coefficient tables by path, not as a module.
    files.add('scipy/integrate/_ivp/dop853_coefficients.py')
    files.add('bike_lean_ros/model/ahead.py')
    return sorted(files)


def replace_file(source, target):
    """
    Put a copy of `source` at `target` in one step (a new file, then a rename).

    A process that has the old extension loaded keeps its file: writing into it in place
    would change the code under that process.
    """
    import shutil
    target = pathlib.Path(target)
    partial = target.with_name(f'.{target.name}.{os.getpid()}.partial')
    try:
        shutil.copy2(source, partial)
        os.replace(partial, target)
    finally:
        partial.unlink(missing_ok=True)


def build(model_dir=MODEL_DIR):
    """Compile the extension into `model_dir`'s __pycache__ and write its manifest."""
    import tempfile
    from numba.pycc import CC

    target = extension_path(model_dir)
    target.parent.mkdir(parents=True, exist_ok=True)
    manifest_path(model_dir).unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=f'.{NAME}.') as scratch:
        compiler = CC(NAME)
        compiler.output_dir = scratch
        compiler.output_file = target.name
        compiler.verbose = False
        for name, (function, signature) in _signatures().items():
            compiler.export(name, signature)(function)
        compiler.compile()
        os.replace(pathlib.Path(scratch) / target.name, target)
    files = _compiled_from(model_dir)
    manifest = {'built': True, 'key': source_key(files, model_dir), 'files': files}
    _write_manifest(manifest, model_dir)
    return target


def _write_manifest(manifest, model_dir):
    """Write the manifest in one step (a reader never sees half of it)."""
    import tempfile
    path = manifest_path(model_dir)
    with tempfile.NamedTemporaryFile('w', dir=path.parent, prefix=f'.{NAME}.',
                                     delete=False) as out:
        out.write(json.dumps(manifest, indent=1) + '\n')
    os.chmod(out.name, 0o644)       # as any file the build writes (a temporary one is 0600)
    os.replace(out.name, path)


def record_unbuilt(reason, model_dir=MODEL_DIR):
    """Write a manifest that says the extension could not be built, and why."""
    manifest_path(model_dir).parent.mkdir(parents=True, exist_ok=True)
    _write_manifest({'built': False, 'why': reason}, model_dir)


def main(argv=None):
    """Build the extension into this copy's model directory; say where, or why not."""
    parser = argparse.ArgumentParser(
        prog='python -m bike_lean_ros.model.ahead',
        description="Compile the plant's kernels ahead of time (warm_up runs this).")
    parser.parse_args(argv)
    try:
        path = build()
    except KeyboardInterrupt:
        manifest_path().unlink(missing_ok=True)
        print(f'{parser.prog}: interrupted; nothing was built', file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as error:   # noqa: B902 - no compiler, a read-only directory: say so
        reason = ' '.join(f'{type(error).__name__}: {error}'.split())[:300]
        try:
            record_unbuilt(reason)
        except OSError:
            pass
        print(f'bike_lean_ros: the kernels were not compiled ahead of time ({reason}); the '
              "plant loads numba's JIT kernels instead", file=sys.stderr)
        return EXIT_FAILURE
    print(f'bike_lean_ros: kernels compiled ahead of time into {path}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
