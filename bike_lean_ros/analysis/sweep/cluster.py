"""
Running a sweep's points on dask.distributed, the rows written as they arrive.

A LocalCluster of one-thread worker processes (SIGINT ignored in them: a Ctrl-C is the
sweep's), or the scheduler at `--scheduler ADDRESS` (whose workers need this package). A
task that fails (an exception outside the run, a worker that died) is a row with its
error, never a crashed sweep; a KeyboardInterrupt leaves the rows done so far in the CSV.
"""

import csv
import os
import pathlib
import sys
import time
from typing import NamedTuple

from bike_lean_ros.analysis.sweep.rows import cell, COLUMNS, CSV_NAME, prepare_output, \
    read_rows
from bike_lean_ros.analysis.sweep.runs import failed_row, run_point
from bike_lean_ros.analysis.sweep.spec import SweepError
from bike_lean_ros.core.arguments import DEFAULT_CONNECT_TIMEOUT
from bike_lean_ros.core.errors import quote_text

WORKER_CONFIG = {'distributed.worker.profile.enabled': False}


class SweepResult(NamedTuple):
    """What a sweep's run gives: every row of DIR/sweep.csv, the rows run now, its time."""

    rows: list                      # dicts of strings, as read back from the CSV
    new: list                       # dicts of COLUMNS, as run_point returned them
    seconds: float                  # [s] wall time of this invocation's runs


def _quiet_dask():
    """Silence the logs of dask and its event loop; return the level they were set to."""
    import logging
    for name in ('distributed', 'tornado', 'asyncio'):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    return logging.CRITICAL


def connect(workers=None, scheduler=None, timeout=DEFAULT_CONNECT_TIMEOUT):
    """
    Return (client, cluster or None) to run the points on.

    A LocalCluster of `workers` one-thread processes, or a client of the scheduler at
    `scheduler` reached within `timeout` seconds; SweepError if it cannot be had.
    """
    import signal

    import dask
    from distributed import Client, LocalCluster
    level = _quiet_dask()
    if scheduler:
        try:
            with dask.config.set({'distributed.comm.timeouts.connect': f'{timeout}s'}):
                return Client(scheduler, timeout=f'{timeout}s', set_as_default=False), None
        except (OSError, TimeoutError, ValueError) as error:
            raise SweepError(f'--scheduler: cannot connect to {quote_text(scheduler, 120)}: '
                             f'{quote_text(" ".join(str(error).split()), 200)}') from None
    # The workers' statistical profiler samples every thread's stack each 10 ms, under the
    # GIL: it costs a run that is mostly Python calls between numba kernels. The spawned
    # workers take this process's dask config (a worker restarted later too).
    dask.config.set(WORKER_CONFIG)
    # The worker processes ignore SIGINT (inherited): a Ctrl-C is the sweep's to handle,
    # and a worker that took it would print its own traceback.
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1,
                               threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=level)
    finally:
        signal.signal(signal.SIGINT, previous)
    return Client(cluster, set_as_default=False), cluster


def close(client, cluster):
    """Close the client and the cluster it started, quietly."""
    import contextlib
    with contextlib.suppress(Exception):
        client.close(timeout=10)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=20)


def _progress(total, initial):
    """Return a tqdm progress bar on stderr of `total` runs, `initial` of them done."""
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, unit='run', desc='sweep', file=sys.stderr,
                mininterval=0.5, dynamic_ncols=True, leave=True)


def run_sweep(spec, out, context, workers=None, scheduler=None, progress=True,
              connect_timeout=DEFAULT_CONNECT_TIMEOUT):
    """
    Run every point of `spec` not yet in `out`; return the SweepResult.

    Rows go to DIR/sweep.csv as they arrive (flushed each); a KeyboardInterrupt leaves the
    rows done so far in it and propagates.
    """
    from distributed import as_completed
    out = pathlib.Path(out)
    rows = prepare_output(out, spec, context['id'])
    done = {r['point'] for r in rows}
    todo = [p for p in spec.points if p.key not in done]
    bar = _progress(len(spec.points), len(spec.points) - len(todo)) if progress else None
    started = time.perf_counter()
    new = []
    client = cluster = None
    try:
        with open(out / CSV_NAME, 'a', newline='', encoding='utf-8') as f:
            writer = csv.writer(f, lineterminator='\n')
            if todo:
                client, cluster = connect(workers, scheduler, connect_timeout)
                shared = client.scatter(context, broadcast=True, hash=False)
                futures = client.map(run_point, todo, context=shared, pure=False)
                by_key = {future.key: point for future, point in zip(futures, todo)}
                for future in as_completed(futures, loop=client.loop):
                    point = by_key[future.key]
                    if future.status == 'finished':
                        row = future.result()
                    else:
                        error = future.exception()
                        row = failed_row(point, context['parameters'], context,
                                         f'{type(error).__name__}: {error}')
                    future.release()
                    writer.writerow([cell(row[c]) for c in COLUMNS])
                    f.flush()
                    new.append(row)
                    if bar is not None:
                        bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            close(client, cluster)
    seconds = time.perf_counter() - started
    return SweepResult(read_rows(out / CSV_NAME), new, seconds)
