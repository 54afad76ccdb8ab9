"""
One BLAS thread for the entry points (set before numpy loads); what decides BLAS's bits.

Every matrix here is at most 16x16 (the linearization, the LQR and the envelope): OpenBLAS
threads only contend with the graph's and the machine's own threads for the cores. Measured
on the 2-core machine at a load of 4: the paper's LQR design 0.40 s with the default
threads, 0.038 s with one; the reference envelope 2.2 s against 0.10 s. A user's
OPENBLAS_NUM_THREADS stays as set; importing the library itself changes nothing.
"""

import os


def single_threaded():
    """Ask OpenBLAS for one thread unless the user chose (takes effect before numpy loads)."""
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')


# What chooses the numerical kernels of BLAS and LAPACK, and so the last bits of a result:
# the variables that pick a kernel or a thread count (OPENBLAS_CORETYPE, *_NUM_THREADS)...
_BLAS_VARIABLES = ('OPENBLAS_', 'GOTO_', 'OMP_', 'MKL_', 'BLIS_', 'VECLIB_')
# ...the processor OpenBLAS's dynamic dispatch reads (its identity in /proc/cpuinfo)...
_CPU_FIELDS = ('vendor_id', 'cpu family', 'model', 'model name', 'flags', 'Features',
               'CPU implementer', 'CPU part')
# ...and the kernel that an OpenBLAS loaded in this process chose (wheels prefix names).
_OPENBLAS_NAMES = [(f'{prefix}get_corename{suffix}', f'{prefix}get_num_threads{suffix}')
                   for prefix in ('scipy_openblas_', 'openblas_') for suffix in ('64_', '')]


def fingerprint():
    """
    Return a JSON-able dict of what decides the bits of BLAS's results in this process.

    The variables that choose a kernel or threads, the processor's identity, and the
    kernels and thread counts that the OpenBLAS libraries loaded so far chose (numpy's,
    once numpy is imported; scipy's too once loaded: the same kernel on the same processor
    and variables, so a process that has not loaded it yet has the same fingerprint). Two
    processes with equal fingerprints, the same libraries and the same inputs compute the
    same bits; one with `OPENBLAS_CORETYPE` set to another kernel does not.
    """
    kernels = {_kernel(path) for path in _loaded_openblas()} - {None}
    return {'environment': {k: v for k, v in sorted(os.environ.items())
                            if k.startswith(_BLAS_VARIABLES)},
            'cpu': _cpu(), 'openblas': sorted(kernels)}


def _cpu():
    """Return the first processor's identity from /proc/cpuinfo, and the machine's kind."""
    import platform
    fields = {'machine': platform.machine()}
    try:
        with open('/proc/cpuinfo') as stream:
            for line in stream:
                if not line.strip():
                    break                       # the first processor's block only
                name, _, value = line.partition(':')
                if name.strip() in _CPU_FIELDS:
                    fields[name.strip()] = value.strip()
    except OSError:                             # not Linux: the machine's kind only
        pass
    return fields


def _loaded_openblas():
    """Return the paths of the OpenBLAS libraries mapped into this process (Linux)."""
    try:
        with open('/proc/self/maps') as stream:
            paths = {line.split(None, 5)[-1].strip() for line in stream
                     if len(line.split(None, 5)) == 6}
    except OSError:
        return []
    return sorted(p for p in paths if 'openblas' in os.path.basename(p).lower())


def _kernel(path):
    """Return (kernel, threads) an OpenBLAS library chose, or None if it does not say."""
    import ctypes
    try:
        library = ctypes.CDLL(path)             # loaded already: its handle, no new load
    except OSError:
        return None
    for corename, threads in _OPENBLAS_NAMES:
        if hasattr(library, corename) and hasattr(library, threads):
            getattr(library, corename).restype = ctypes.c_char_p
            return (getattr(library, corename)().decode(errors='replace'),
                    int(getattr(library, threads)()))
    return None
