"""
One BLAS thread for the entry points (nodes, bringup, bike-lean), set before numpy loads.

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
