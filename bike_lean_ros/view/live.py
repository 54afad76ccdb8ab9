"""
The view in Rerun: its web viewer served on one host only, and what is logged to it.

`Server` runs Rerun's own server (`rerun --serve-web`, from the rerun-sdk wheel) in a
process of its own, bound to `host` (127.0.0.1 unless told otherwise): it keeps what was
logged, up to a memory limit, and serves the web viewer. A bag's view keeps all of it
(BAG_MEMORY: every page sees the whole run); the live view keeps the newest few tens of
seconds (LIVE_MEMORY), so that a page opened late starts near the present instead of
playing the run from t = 0, which a software-rendered page takes minutes to get through
(docs/viewing.md, measured). `Sink` logs `view.layout`'s description to it: the
blueprint (a 3D view that follows the first bicycle, and each bicycle's plots), the ground,
each bicycle's frames and plot samples. Rerun's usage analytics are off: the server and the
SDK read their settings from a directory of this run (XDG_CONFIG_HOME, XDG_DATA_HOME), where
analytics.json says `analytics_enabled: false`; nothing is written to the user's own
Rerun settings. Only `Sink` imports rerun, when it is built.
"""

import contextlib
import http.server
import importlib.util
import json
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
import urllib.error
import urllib.parse
import urllib.request

from bike_lean_ros.core.children import die_with_parent
from bike_lean_ros.core.errors import BadInput
from bike_lean_ros.view import layout
import numpy as np

RERUN_VERSION = '0.41'       # the API this module is written against (requirements-view.txt)
INSTALL = ("pip install 'bike_lean_ros[view]' (in a checkout: bash scripts/main --view "
           'installs it into .venv)')
BAG_MEMORY = '1GiB'          # what the server keeps of a bag (all of it) for every page
LIVE_MEMORY = '10MiB'        # of a live run: its newest part, for a page that comes late
START_TIMEOUT = 60.0         # [s wall] for the server to listen
LOOPBACK = ('127.0.0.1', 'localhost', '::1')
ANY_HOST = ('0.0.0.0', '::', '')


class ViewError(BadInput):
    """The view cannot start (no Rerun, a port, the viewer exited); one line, exit 2."""


def available():
    """Return why the view cannot run ('' if the Rerun SDK is there), without importing it."""
    try:
        spec = importlib.util.find_spec('rerun')
    except (ImportError, ValueError):
        spec = None
    if spec is None or importlib.util.find_spec('rerun_cli') is None:
        return f'the view needs the Rerun SDK (rerun-sdk), which is not installed: {INSTALL}'
    return ''


def check_port(text, option='--view-port'):
    """Return the port of an option's text (0: a free one); ViewError if it is not one."""
    text = str(text).strip()
    if not text.isdigit() or not 0 <= int(text) <= 65535:
        raise ViewError(f'{option}: expected a TCP port in [1, 65535] (0: a free one), got '
                        f'{text[:50]!r}')
    return int(text)


def check_host(text, option='--view-host'):
    """Return the address to listen on; ViewError if it is not one of this machine's."""
    text = str(text).strip()
    try:
        with socket.socket(_family(text), socket.SOCK_STREAM) as probe:
            probe.bind((text, 0))
    except (OSError, UnicodeError, ValueError) as error:
        reason = getattr(error, 'strerror', None) or str(error) or type(error).__name__
        raise ViewError(f'{option}: cannot listen on {text[:100]!r}: {reason}') from None
    return text


def _family(host):
    return socket.AF_INET6 if ':' in host else socket.AF_INET


def _bind(host, port):
    """Return a socket bound to (host, port), SO_REUSEADDR as servers bind (OSError if not)."""
    sock = socket.socket(_family(host), socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
    except OSError:
        sock.close()
        raise
    return sock


def free_port(host, option='--view-port', port=0, avoid=()):
    """Return `port` if it is free on `host` (0: a free one); ViewError if it is in use."""
    for _ in range(20):
        try:
            with _bind(host, port) as sock:
                found = sock.getsockname()[1]
        except OSError as error:
            raise ViewError(f'{option}: {port}: cannot listen on {host}: '
                            f'{error.strerror or error}') from None
        if found not in avoid:
            return found
    raise ViewError(f'{option}: no free port on {host}')


SETTINGS_PREFIX = 'bike_lean_view_'


def _remove_orphans(tmp):
    """
    Remove the settings directories of viewers whose process is gone (killed, say).

    `Server.stop` removes its own; a viewer killed by SIGKILL cannot. Each directory is
    named after the process that made it, and one whose process lives is left alone.
    """
    for path in pathlib.Path(tmp).glob(SETTINGS_PREFIX + '*_*'):
        pid = path.name[len(SETTINGS_PREFIX):].split('_', 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(path, ignore_errors=True)
        except OSError:
            pass            # a process of another user: alive


def settings_home():
    """Return a new directory of Rerun settings with its usage analytics off."""
    tmp = tempfile.gettempdir()
    _remove_orphans(tmp)
    home = pathlib.Path(tempfile.mkdtemp(prefix=f'{SETTINGS_PREFIX}{os.getpid()}_', dir=tmp))
    settings = home / 'rerun'
    settings.mkdir()
    (settings / 'analytics.json').write_text(json.dumps({
        'analytics_enabled': False, 'analytics_id': '0' * 32, 'metadata': {},
        'config_file_path': str(settings / 'analytics.json'),
        'data_dir_path': str(settings / 'analytics')}))
    return home


def environment(home, base=None):
    """Return the environment of a process that runs Rerun: its settings under `home`."""
    return dict(os.environ if base is None else base, XDG_CONFIG_HOME=str(home),
                XDG_DATA_HOME=str(home), RERUN_ANALYTICS='0')


class Front(http.server.ThreadingHTTPServer):
    """
    The web viewer's page, from Rerun's own web server, with a Content-Security-Policy.

    The policy lets the page connect to this view only (its own origin and the gRPC port):
    the web viewer's usage analytics, its update check and its web fonts do not leave the
    machine (Rerun's web viewer has no setting for that).
    """

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, host, port, server):
        self.view = server
        self.address_family = _family(host)
        try:
            super().__init__((host, port), _FrontHandler)
        except OSError as error:
            raise ViewError(f'--view-port: {port}: cannot listen on {host}: '
                            f'{error.strerror or error}') from None

    def policy(self):
        grpc = f'http://{self.view.public_host()}:{self.view.grpc_port}'
        return ("default-src 'self'; script-src 'self' 'unsafe-inline' 'unsafe-eval' "
                "'wasm-unsafe-eval'; style-src 'self' 'unsafe-inline'; img-src 'self' data: "
                f"blob:; font-src 'self' data:; worker-src 'self' blob:; connect-src 'self' "
                f'{grpc} http://127.0.0.1:{self.view.grpc_port}')


class _FrontHandler(http.server.BaseHTTPRequestHandler):
    """GET and HEAD from Rerun's web server, the policy added; quiet."""

    def do_GET(self):
        view = self.server.view
        url = f'http://{view.local_host()}:{view.rerun_web_port}{self.path}'
        try:
            with urllib.request.urlopen(url, timeout=30) as upstream:
                body, status, headers = upstream.read(), upstream.status, upstream.headers
        except urllib.error.HTTPError as error:
            body, status, headers = error.read(), error.code, error.headers
        except (OSError, ValueError):
            self.send_error(502, 'the viewer (rerun) does not answer')
            return
        self.send_response(status)
        for key in ('Content-Type', 'Cache-Control'):
            if headers.get(key):
                self.send_header(key, headers[key])
        self.send_header('Content-Length', str(len(body)))
        self.send_header('Content-Security-Policy', self.server.policy())
        self.end_headers()
        if self.command != 'HEAD':
            self.wfile.write(body)

    do_HEAD = do_GET

    def log_message(self, *args):
        pass


class Server:
    """Rerun's gRPC and web viewer server, listening on `host` only, in a process of its own."""

    def __init__(self, host='127.0.0.1', web_port=0, memory=BAG_MEMORY):
        self.host = host
        self.memory = memory            # rerun's --server-memory-limit
        self.home = settings_home()
        self.env = environment(self.home)
        self.front = Front(host, web_port, self)     # the page, under a CSP (its port)
        self.web_port = self.front.server_address[1]
        taken = [self.web_port]
        for name in ('rerun_web_port', 'grpc_port'):
            taken.append(free_port(host, option='--view-port (its other ports)', avoid=taken))
            setattr(self, name, taken[-1])
        self.process = None
        self.log_path = self.home / 'rerun.log'

    def start(self):
        """Start the server; return once both ports listen (ViewError if it exits first)."""
        binary = pathlib.Path(importlib.util.find_spec('rerun_cli').origin).parent / 'rerun'
        command = [str(binary), '--serve-web', '--bind', self.host, '--port',
                   str(self.grpc_port), '--web-viewer-port', str(self.rerun_web_port),
                   '--server-memory-limit', self.memory]
        if self.host not in LOOPBACK:        # the page comes from this host, not localhost
            command += ['--cors-allow-origin', f'http://*:{self.web_port}']
        with open(self.log_path, 'wb') as log:
            self.process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=log,
                                            stderr=subprocess.STDOUT, env=self.env,
                                            start_new_session=True,
                                            preexec_fn=die_with_parent())
        deadline = time.monotonic() + START_TIMEOUT
        while not all(self.listening(p) for p in (self.rerun_web_port, self.grpc_port)):
            if self.process.poll() is not None:
                raise ViewError(self.exit_reason())
            if time.monotonic() > deadline:
                self.stop()
                raise ViewError(f'the viewer (rerun) did not listen within '
                                f'{START_TIMEOUT:g} s')
            time.sleep(0.05)
        threading.Thread(target=self.front.serve_forever, name='view_front',
                         daemon=True).start()
        return self

    def local_host(self):
        """Return the address this machine reaches the server at."""
        return '127.0.0.1' if self.host in ANY_HOST else self.host

    def listening(self, port):
        address = (self.local_host(), port)
        with contextlib.suppress(OSError), socket.create_connection(address, 0.5):
            return True
        return False

    def last_line(self):
        """Return the last line the server printed (its error), without colour codes."""
        try:
            lines = self.log_path.read_text(errors='replace').strip().splitlines()
        except OSError:
            lines = []
        text = lines[-1] if lines else 'no output'
        return ''.join(c for c in text if c.isprintable())[:300]

    def public_host(self):
        """Return the host name a browser uses (this machine's name when bound to all)."""
        if self.host in ANY_HOST:
            return socket.gethostname()
        return f'[{self.host}]' if ':' in self.host else self.host

    @property
    def grpc_url(self):
        """Return the URL the SDK logs to."""
        host = '127.0.0.1' if self.host in ANY_HOST else self.public_host()
        return f'rerun+http://{host}:{self.grpc_port}/proxy'

    @property
    def url(self):
        """Return the URL to open in a browser."""
        host = self.public_host()
        data = urllib.parse.quote(f'rerun+http://{host}:{self.grpc_port}/proxy', safe='')
        return f'http://{host}:{self.web_port}/?url={data}'

    def alive(self):
        return self.process is not None and self.process.poll() is None

    def exit_reason(self):
        """Return the line that says the server exited, and why."""
        return (f'the viewer (rerun) exited with status {self.process.returncode}: '
                f'{self.last_line()}')

    def stop(self):
        """Stop the page and the server (SIGINT, then SIGKILL); remove its settings."""
        with contextlib.suppress(OSError):
            self.front.server_close()
        if self.process is not None and self.process.poll() is None:
            for sig, wait in ((signal.SIGINT, 5.0), (signal.SIGKILL, 5.0)):
                with contextlib.suppress(ProcessLookupError):
                    self.process.send_signal(sig)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    self.process.wait(wait)
                    break
        shutil.rmtree(self.home, ignore_errors=True)


def blueprint(rrb, bikes):
    """Return the blueprint of `view.layout`: the 3D view beside each bicycle's plots."""
    def plots(bike):
        return rrb.Vertical(*[rrb.TimeSeriesView(origin=layout.plot_entity(bike, p.name),
                                                 name=p.title)
                              for p in layout.PLOTS], name=bike)
    side = plots(bikes[0]) if len(bikes) == 1 else rrb.Tabs(*[plots(b) for b in bikes])
    scene = rrb.Spatial3DView(
        origin=layout.follow_entity(bikes), contents='/world/**',
        name='3D (REP 103: x forward, y left, z up; the camera follows '
        f'{bikes[0]})',
        background=layout.BACKGROUND,
        line_grid=rrb.LineGrid3D(visible=True, spacing=1.0, color=(170, 175, 165)),
        eye_controls=rrb.EyeControls3D(kind='Orbital', position=layout.EYE,
                                       look_target=layout.LOOK_AT))
    return rrb.Blueprint(rrb.Horizontal(scene, side, column_shares=[3, 2]),
                         rrb.TimePanel(timeline=layout.TIMELINE, play_state='Following'),
                         collapse_panels=True)


class Sink:
    """Logs `view.layout`'s entities to a Rerun server at `grpc_url`."""

    def __init__(self, grpc_url, bikes, recording_id=None):
        os.environ.setdefault('RUST_LOG', 'off')   # the SDK's own log lines: we say it
        import rerun as rr
        import rerun.blueprint as rrb
        self.rr = rr
        self.bikes = list(bikes)
        self.stream = rr.RecordingStream(layout.APPLICATION, recording_id=recording_id)
        self.stream.connect_grpc(grpc_url, default_blueprint=blueprint(rrb, self.bikes))
        self.log_static()

    def log(self, entity, archetype, static=False):
        self.stream.log(entity, archetype, static=static)

    def log_static(self):
        """Log the ground, the view's axes and each plot line's name and colour."""
        rr, h = self.rr, layout.GROUND_HALF_SIZE
        self.log('world', rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.log('world/ground', rr.Mesh3D(
            vertex_positions=[(-h, -h, -0.002), (h, -h, -0.002), (h, h, -0.002),
                              (-h, h, -0.002)],
            triangle_indices=[(0, 1, 2), (0, 2, 3)], albedo_factor=layout.COLOURS['ground']),
            static=True)
        for bike in self.bikes:
            for plot in layout.PLOTS:
                for series in plot.series:
                    self.log(layout.plot_entity(bike, plot.name, series.key), rr.SeriesLines(
                        colors=[series.colour], names=[series.label], widths=[1.5]),
                        static=True)

    def log_frame(self, bike, time_s, shapes, track=(), whole_track=True):
        """
        Log one frame of a bicycle at simulation time `time_s` [s], and its ground track.

        The newest part of the track goes with every frame, all of it (thinned:
        `view.layout.thin_track`) if `whole_track`.
        """
        rr = self.rr
        self.stream.set_time(layout.TIMELINE, duration=float(time_s))
        colour = layout.COLOURS
        for shape in shapes:
            if shape.kind == 'point':
                continue
            entity = layout.world_entity(bike, shape.part)
            if shape.kind in ('disc', 'cylinder'):
                self.log(entity, rr.Cylinders3D(
                    lengths=[shape.length], radii=[shape.radius], centers=[shape.centre],
                    quaternions=[shape.quaternion], colors=[colour[shape.part]],
                    fill_mode='Solid'))
            elif shape.kind == 'ball':
                self.log(entity, rr.Ellipsoids3D(centers=[shape.centre], radii=[shape.radius],
                                                 colors=[colour[shape.part]],
                                                 fill_mode='Solid'))
            else:
                self.log(entity, rr.LineStrips3D([shape.points], colors=[colour[shape.part]],
                                                 radii=[layout.STRIP_RADIUS]))
        contact = [s.points[0] for s in shapes if s.part == 'contact']
        x, y, _ = contact[0] if contact else (0.0, 0.0, 0.0)
        self.log(layout.world_entity(bike, 'follow'), rr.Transform3D(translation=(x, y, 0.0)))
        track = list(track)
        for part, points, due in (('track', layout.thin_track(track), whole_track),
                                  ('track_tail', track[-layout.TAIL_POINTS:], True)):
            if due and len(points) >= 2:
                self.log(layout.world_entity(bike, part), rr.LineStrips3D(
                    [[(x, y, 0.0) for x, y, *_ in points]], colors=[colour['track']],
                    radii=[layout.TRACK_RADIUS]))

    def log_path(self, bike, points):
        """Log a path to follow (REP 103 (x, y) points), static."""
        self.log(layout.world_entity(bike, 'path'), self.rr.LineStrips3D(
            [[(float(x), float(y), 0.001) for x, y in points]],
            colors=[layout.COLOURS['path']], radii=[layout.TRACK_RADIUS]), static=True)

    def log_plots(self, bike, times, columns):
        """Log plot samples: `times` [s] and {series key: values} of the same length."""
        rr = self.rr
        times = np.asarray(times, dtype=float)
        if not len(times):
            return
        for plot in layout.PLOTS:
            for series in plot.series:
                values = columns.get(series.key)
                if values is None:
                    continue
                values = np.asarray(values, dtype=float)
                keep = np.isfinite(values)
                if not keep.any():
                    continue
                self.rr.send_columns(
                    layout.plot_entity(bike, plot.name, series.key),
                    indexes=[rr.TimeColumn(layout.TIMELINE, duration=times[keep])],
                    columns=rr.Scalars.columns(scalars=values[keep]), recording=self.stream)

    def flush(self, timeout=10.0):
        self.stream.flush(timeout_sec=timeout)


def hold(server, already_stopped=lambda: False, poll=0.2, signals=None):
    """
    Keep the view open until SIGINT or SIGTERM; return '' then, or why it closed early.

    The signal handlers are this function's for as long as it runs (the previous ones are
    put back); the signals received are appended to `signals` if given.
    """
    signals = [] if signals is None else signals
    previous = {s: signal.signal(s, lambda number, frame: signals.append(number))
                for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while not signals and not already_stopped():
            if not server.alive():
                return server.exit_reason()
            time.sleep(poll)
        return ''
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
