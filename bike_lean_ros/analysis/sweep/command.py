"""`bike-lean sweep SPEC.yaml --out DIR`: from the options to the files and the totals."""

import hashlib
import json
import os
import pathlib

from bike_lean_ros.analysis.sweep.cluster import run_sweep
from bike_lean_ros.analysis.sweep.heatmaps import write_figures
from bike_lean_ros.analysis.sweep.rows import CSV_NAME, read_rows
from bike_lean_ros.analysis.sweep.spec import load_spec, SweepError
from bike_lean_ros.analysis.sweep.summary import summary_markdown, SUMMARY_NAME
from bike_lean_ros.analysis.sweep.table import fraction, table
from bike_lean_ros.core.arguments import DEFAULT_CONNECT_TIMEOUT
from bike_lean_ros.core.errors import Interrupted


def _identity(spec, parameters, settings):
    """Return the hash of what a sweep's rows depend on: the spec, the bicycle, the settings."""
    text = json.dumps({'spec': spec.sha256, 'parameters': parameters,
                       'settings': settings, 'version': 1}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cmd_sweep(args):
    """Run `bike-lean sweep`; print where the outputs are and one line of totals."""
    from bike_lean_ros.control import config
    from bike_lean_ros.model import catalog
    parameters = catalog.require_rider(catalog.from_arguments(args))
    settings = config.load(args.controller_config)
    spec = load_spec(args.spec, settings, parameters['rR'])
    scheduler = args.scheduler
    if scheduler is not None and args.workers is not None:
        raise SweepError("--workers: a scheduler's workers are its own; give --workers or "
                         '--scheduler, not both')
    if args.connect_timeout is not None and scheduler is None:
        raise SweepError('--connect-timeout: it is the time to reach a --scheduler; give it '
                         'with --scheduler')
    timeout = DEFAULT_CONNECT_TIMEOUT if args.connect_timeout is None else args.connect_timeout
    identity = _identity(spec, parameters.values, settings)
    context = {'id': identity, 'parameters': dict(parameters.values), 'settings': settings,
               'scenarios': spec.scenarios, 'duration': spec.duration,
               'measured': getattr(parameters, 'measured', None) is not None}
    workers = args.workers or (os.cpu_count() or 1)
    where = f'scheduler {scheduler}' if scheduler else f'LocalCluster, {workers} workers'
    try:
        rows, new, seconds = run_sweep(spec, args.out, context, None if scheduler else workers,
                                       scheduler, progress=not args.quiet,
                                       connect_timeout=timeout)
    except KeyboardInterrupt:
        kept = len(read_rows(pathlib.Path(args.out) / CSV_NAME))
        raise Interrupted(f'interrupted; {pathlib.Path(args.out) / CSV_NAME} keeps the {kept} '
                          f'rows done of {len(spec.points)} (run again to resume)') from None
    keys = {p.key for p in spec.points}
    data = table(rows, keys)
    title = pathlib.Path(spec.source).name
    files = write_figures(data, args.out, title) if len(data['point']) else []
    summary = pathlib.Path(args.out) / SUMMARY_NAME
    summary.write_text(summary_markdown(spec, data, new, seconds, where, settings),
                       encoding='utf-8')
    import numpy as np
    share, n = fraction(data['upright'])
    print(f'{len(data["point"])} points ({len(new)} run now, {seconds:.1f} s, {where}); '
          f'upright {share:.3f} of {n}; failed '
          f'{int(np.sum(~np.isfinite(data["upright"])))}')
    for path in [pathlib.Path(args.out) / CSV_NAME, *files, summary]:
        print(path)
    return 0
