"""
A controller's design, computed once and read back at every later start.

`designed(model, settings)` is `modes.build` and `stability.envelope`, read back from a
file of the same design when one was computed before.

A design is a pure function of the bicycle's parameters, the controller's settings, this
package's model and control code, numpy's and scipy's versions and the BLAS kernels they
run on (`core.blas.fingerprint`: the processor, OPENBLAS_CORETYPE, the threads); its key
is the SHA-256 of all of them, so a design read back is the one this process would
compute, bit for bit, whichever process designed it first (a kernel of another
OPENBLAS_CORETYPE differs from this one's in the last bits, ~1e-12). A controller node
that finds its design starts without importing scipy (0.3 s) and without designing (0.05
to 0.1 s); one that does not designs as before and leaves the file for the next start. The
file holds exactly what the design returned (pickled), so a design read back gives the
same torques, bit for bit.

Where the files live (one place): `BIKE_LEAN_ROS_DESIGN_CACHE` names a directory, or is
`off`; else `$XDG_CACHE_HOME/bike_lean_ros/designs`, `~/.cache/...` without it. A file that
cannot be read back, for whatever reason, is designed again and replaced; a directory that
cannot be written leaves the design uncached. At most KEEP files stay (the least recently
used go). Like numba's cache, the files are pickles: the directory is the user's own.
"""

import functools
import hashlib
import json
import os
import pathlib
import pickle
import threading

from bike_lean_ros.core import blas
from bike_lean_ros.model import ahead
import numpy as np

CHOICE = 'BIKE_LEAN_ROS_DESIGN_CACHE'   # a directory, or 'off'
KEEP = 64                 # designs kept in the directory
MAX_BYTES = 1 << 20       # a larger file is not a design of ours
FORMAT = 1                # the layout of a file; a new one is a new key
# The code a design is computed by (every module of these packages) and the library whose
# numerics it calls (scipy's version file: its version and git revision).
_SOURCE_PACKAGES = ('model', 'control', 'core')
_LIBRARY_FILES = ('scipy/version.py',)


def directory():
    """Return the directory of the designs, or None when they are not kept (`off`)."""
    chosen = os.environ.get(CHOICE, '')
    if chosen == 'off':
        return None
    if chosen:
        return pathlib.Path(chosen)
    base = os.environ.get('XDG_CACHE_HOME') or ''
    try:
        base = pathlib.Path(base) if os.path.isabs(base) else pathlib.Path.home() / '.cache'
    except RuntimeError:                  # no home directory to be found
        return None
    return base / 'bike_lean_ros' / 'designs'


@functools.cache
def code_key():
    """Return the SHA-256 of the code a design depends on, or None if it cannot be read."""
    package = pathlib.Path(__file__).resolve().parent.parent
    files = sorted(f'bike_lean_ros/{name}/{path.name}' for name in _SOURCE_PACKAGES
                   for path in (package / name).glob('*.py'))
    return ahead.source_key(files + list(_LIBRARY_FILES))


def key(model, settings, mode=None):
    """Return the hex SHA-256 that names a design's file, or None if it is not kept."""
    code = code_key()
    if code is None or not model.default_terms:
        return None
    described = {
        'format': FORMAT, 'code': code, 'numpy': np.__version__, 'mode': mode,
        'parameters': model.parameters.as_tuple, 'rigid_rider': model.rigid_rider,
        'compiled': model.compiled, 'settings': settings, 'blas': blas.fingerprint()}
    try:
        text = json.dumps(described, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError):       # a setting JSON cannot hold exactly
        return None
    return hashlib.sha256(text.encode()).hexdigest()


def designed(model, settings, mode=None, where=None):
    """
    Return (controller, envelope) of `modes.build(model, settings, mode)` and its envelope.

    From the design's file in `where` (default `directory()`) if it holds one, else
    designed now and written there. DesignError and EnvelopeError pass through, uncached.
    """
    where = directory() if where is None else pathlib.Path(where)
    name = None if where is None else key(model, settings, mode)
    path = None if name is None else where / f'{name}.pickle'
    if path is not None:
        found = _read(path)
        if found is not None:
            return found
    from bike_lean_ros.control import modes, stability
    controller = modes.build(model, settings, mode)
    envelope = stability.envelope(model, controller, settings)
    if path is not None:
        _write(path, pickle.dumps((controller, envelope), pickle.HIGHEST_PROTOCOL))
    return controller, envelope


def _read(path):
    """Return the (controller, envelope) in the file at path, or None."""
    from bike_lean_ros.control import modes, stability
    try:
        with open(path, 'rb') as stream:
            data = stream.read(MAX_BYTES + 1)
        if len(data) > MAX_BYTES:
            return None
        controller, envelope = pickle.loads(data)
    except Exception:   # noqa: B902 - a file not of ours can fail to load in any way pickle has
        return None
    try:
        os.utime(path)                    # recently used: kept when the directory is pruned
    except OSError:                       # a directory to read, not to write
        pass
    if type(controller).__module__ != modes.__name__ or \
            not isinstance(envelope, stability.Envelope):
        return None
    return controller, envelope


def _write(path, data):
    """Put data at path in one step (a new file, then a rename); prune the directory."""
    partial = path.with_name(f'.{path.name}.{os.getpid()}.{threading.get_ident()}.partial')
    try:
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        partial.write_bytes(data)
        os.replace(partial, path)
        _prune(path.parent)
    except OSError:                       # not writable: the design stays uncached
        pass
    finally:
        try:
            partial.unlink(missing_ok=True)
        except OSError:
            pass


def _prune(where):
    """Remove the least recently used designs beyond KEEP."""
    def used(path):
        try:
            return path.stat().st_mtime
        except OSError:
            return 0.0
    files = sorted(where.glob('*.pickle'), key=used, reverse=True)
    for old in files[KEEP:]:
        old.unlink(missing_ok=True)
