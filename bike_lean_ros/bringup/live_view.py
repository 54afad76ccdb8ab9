"""
`bringup --view`: the viewer node in a process of its own, its URL, the view kept open.

`start` checks the options (one line, exit 2: no Rerun SDK, a bad `--view-port` or
`--view-host`, a port in use, a viewer that exits before it listens), starts
`python -m bike_lean_ros.ros.nodes.viewer` for the graph (or, with `--bicycles`, for every
bicycle of the fleet), waits for the URL it prints (after its subscriptions are made) and
prints it, all before any node of the graph starts, so that the viewer is matched by the
time the plant's first tick goes out. The plant never waits for the viewer: a viewer that
exits, even before the first tick, gives one warning and the run goes on. `hold` keeps the
view open after the run (its summary printed) until SIGINT or SIGTERM, then stops the viewer.
"""

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time

from bike_lean_ros.core.children import die_with_parent
from bike_lean_ros.core.errors import BadInput, EXIT_FELL
from bike_lean_ros.model.parameters import ParameterError

START_TIMEOUT = 120.0     # [s wall] for the viewer to print its URL (imports, Rerun's server)
URL_PREFIX = 'viewer: open '


def add_arguments(parser):
    """Add --view, --view-port and --view-host to bringup's parser."""
    parser.add_argument('--view', action='store_true',
                        help='show the run live in a browser (Rerun web viewer; needs the '
                        "view extra: pip install 'bike_lean_ros[view]'); the URL is printed "
                        'and the view stays open after the run until Ctrl-C')
    parser.add_argument('--view-port', metavar='PORT', default='0',
                        help='port of the web viewer (default 0: a free one)')
    parser.add_argument('--view-host', metavar='HOST', default='127.0.0.1',
                        help='address the viewer listens on (default 127.0.0.1: this machine '
                        'only; 0.0.0.0 shows the run to every host that reaches this one)')


class View:
    """The viewer node's process, its URL, and what it last said on stderr."""

    def __init__(self, process):
        self.process = process
        self.url = ''
        self.last_error = ''
        self.started = threading.Event()
        self.stopping = False

    def read_stdout(self):
        for line in self.process.stdout:
            text = line.decode(errors='replace').strip()
            if text.startswith(URL_PREFIX) and not self.url:
                self.url = text[len(URL_PREFIX):]
                self.started.set()
        self.started.set()

    def read_stderr(self):
        for line in self.process.stderr:
            text = line.decode(errors='replace').rstrip()
            if text.startswith('viewer: error: '):
                self.last_error = text[len('viewer: error: '):]
            elif text.startswith('[') and self.url and ('WARN' in text or 'ERROR' in text):
                print(text, file=sys.stderr, flush=True)

    def watch(self):
        """Warn once if the viewer exits while the run goes on."""
        status = self.process.wait()
        if not self.stopping:
            time.sleep(0.2)       # its last line
            print(f'\nbringup: warning: the viewer exited with status {status}'
                  f'{": " + self.last_error if self.last_error else ""}; the run goes on '
                  'without it', file=sys.stderr, flush=True)

    def stop(self):
        self.stopping = True
        for sig, wait in ((signal.SIGINT, 10.0), (signal.SIGKILL, 5.0)):
            if self.process.poll() is not None:
                return
            with contextlib.suppress(ProcessLookupError):
                self.process.send_signal(sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(wait)


def viewer_command(args, params_dir, ros_arguments):
    """Return the viewer node's command line (`ros_arguments`: the graph's, bringup's)."""
    fleet = getattr(args, 'fleet_bicycles', None)
    namespaces = [b.namespace for b in fleet] if fleet else ['']
    arguments = list(ros_arguments)
    if (params_dir / 'bicycle.yaml').is_file():
        arguments += ['--params-file', str(params_dir / 'bicycle.yaml')]
    listed = ','.join(f"'{ns}'" for ns in namespaces)
    arguments += ['-p', f'namespaces:=[{listed}]', '-p', f'view_host:={args.view_host}',
                  '-p', f'view_port:={args.view_port}']
    return [sys.executable, '-m', 'bike_lean_ros.ros.nodes.viewer', '--executor',
            args.executor] + arguments


def check(args):
    """Check --view's options: return the checked {view_port, view_host} (ParameterError)."""
    if not getattr(args, 'view', False):
        for option, given, default in (('--view-port', args.view_port, '0'),
                                       ('--view-host', args.view_host, '127.0.0.1')):
            if str(given) != default:
                raise ParameterError(f'{option}: an option of the web viewer; give it with '
                                     '--view')
        return {}
    # Imported here: bringup without --view starts sooner without the viewer's modules.
    from bike_lean_ros.view import live
    try:
        # The options' values first, as `bike-lean view` checks them: a bad one is named
        # whether or not the SDK is there.
        checked = {'view_port': live.check_port(args.view_port),
                   'view_host': live.check_host(args.view_host)}
        why = live.available()
        if why:
            raise live.ViewError(f'--view: {why}')
        return checked
    except BadInput as error:
        raise ParameterError(str(error)) from None


def start(args, params_dir, ros_arguments):
    """Start the viewer for `bringup --view` and print its URL; None without --view."""
    if not args.view:
        return None
    from bike_lean_ros.view import live
    try:
        live.free_port(args.view_host, port=args.view_port)
    except BadInput as error:
        raise ParameterError(str(error)) from None
    command = viewer_command(args, params_dir, ros_arguments)
    view = View(subprocess.Popen(command, stdin=subprocess.DEVNULL,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 start_new_session=True, env=dict(os.environ),
                                 preexec_fn=die_with_parent()))
    for reader in (view.read_stdout, view.read_stderr):
        threading.Thread(target=reader, daemon=True).start()
    if not view.started.wait(START_TIMEOUT) or not view.url:
        view.stop()
        with contextlib.suppress(subprocess.TimeoutExpired):
            view.process.wait(1.0)
        time.sleep(0.1)
        reason = view.last_error or f'exited with status {view.process.returncode}'
        raise ParameterError(f'--view: the viewer did not start: {reason}')
    threading.Thread(target=view.watch, daemon=True).start()
    print(f'bringup: view at {view.url}', flush=True)
    return view


def hold(view, stop, status):
    """After the run: keep the view open until a signal (unless one came); return status."""
    if view is None:
        return status
    if status in (0, EXIT_FELL) and not stop and view.process.poll() is None:
        print(f'bringup: the view stays open at {view.url} until Ctrl-C', flush=True)
        signals = []
        previous = {s: signal.signal(s, lambda number, frame: signals.append(number))
                    for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            while not signals and view.process.poll() is None:
                time.sleep(0.1)
        finally:
            for number, handler in previous.items():
                signal.signal(number, handler)
    view.stop()
    return status
