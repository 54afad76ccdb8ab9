"""
The live view end to end: `bringup --view` and `bike-lean view BAG` in a real browser.

Debian's chromium (/usr/bin/chromium), driven by Playwright with `executable_path` (no
browser download), opens the printed URL; the screenshot must show the bicycle: pixels of
the frame's, the rider's and the wheels' colours (`view.layout.COLOURS`) inside the 3D view.
No request of the page may get an answer from beyond 127.0.0.1 (the page's policy). Without
chromium, Playwright or the Rerun SDK the tests skip and say which is missing.
"""

import os
import pathlib
import re
import signal
import time

from bike_lean_ros.view import layout, live
import numpy as np
import pids
import pytest
from test_view import one_error_line, state_bag

pytestmark = pytest.mark.graph
CHROMIUM = '/usr/bin/chromium'
FLAGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
         '--disable-component-update', '--disable-sync', '--no-first-run']
VIEWPORT = {'width': 1000, 'height': 600}
BROWSER_DEADLINE = 480.0   # [s wall] a software-rendered page on a loaded machine is slow
SHOT_PERIOD = 1.5         # [s wall] between screenshots until the bicycle shows
URL = re.compile(r'(http://127\.0\.0\.1:\d+/\?url=\S+)')


def need_browser():
    if not os.access(CHROMIUM, os.X_OK):
        pytest.skip(f'no chromium at {CHROMIUM} (apt-get install chromium; .ci/run does)')
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        pytest.skip('Playwright is not installed (pip install -r requirements-view.txt)')
    why = live.available()
    if why:
        pytest.skip(why)


def wait_for(graph, name, text, seconds):
    """Wait until process `name` printed `text`; return its log."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        log = graph.log(name)
        if text in log:
            return log
        assert graph.processes[name].poll() is None, log[-3000:]
        time.sleep(0.2)
    raise AssertionError(f'{name} did not print {text!r}:\n{graph.log(name)[-3000:]}')


def colour_counts(png):
    """Return how many pixels of the 3D view (the left half) have each bicycle colour."""
    from PIL import Image
    image = np.asarray(Image.open(png).convert('RGB'), dtype=int)
    height, width, _ = image.shape
    scene = image[60:int(height * 0.8), :width // 2]
    counts = {}
    for part in ('frame', 'rider', 'rear_wheel'):
        # Shaded by the light: the hue's direction, at any brightness above the shadows.
        colour = np.array(layout.COLOURS[part], dtype=float)
        brightness = scene.sum(axis=2, keepdims=True) / max(colour.sum(), 1.0)
        close = np.abs(scene - colour * brightness).max(axis=2) < 28
        if part == 'rear_wheel':
            close &= scene.max(axis=2) < 80
        else:
            close &= (brightness[..., 0] > 0.45)
        counts[part] = int(close.sum())
    return counts


def screenshot_of_the_bicycle(url, path):
    """Open `url`; screenshot until the bicycle shows; return (counts, outside answers)."""
    from playwright.sync_api import Error, sync_playwright
    outside = []
    deadline = time.monotonic() + BROWSER_DEADLINE
    counts = {}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        try:
            page = browser.new_page(viewport=VIEWPORT)
            page.on('response', lambda r: outside.append(r.url) if not r.url.startswith(
                'http://127.0.0.1:') else None)
            page.goto(url, timeout=120_000)
            while time.monotonic() < deadline:
                time.sleep(SHOT_PERIOD)
                try:
                    page.screenshot(path=str(path), timeout=120_000)
                except Error:         # a page too busy to paint within the timeout
                    continue
                counts = colour_counts(path)
                if min(counts.values()) >= 40:
                    break
        finally:
            browser.close()
    return counts, outside


def test_the_live_view_shows_the_bicycle_and_stays_open(graph, tmp_path):
    need_browser()
    bag = tmp_path / 'run'
    bringup = graph.start('bringup', 'bike_lean_ros.bringup', args=(
        '--mode', 'realtime', '--duration', '4', '--view', '--quiet', '--record', str(bag)))
    log = wait_for(graph, 'bringup', 'bringup: view at', 240)
    url = URL.search(log).group(1)
    wait_for(graph, 'bringup', 'the view stays open', 240)   # the run is over, its summary out
    assert 'bike_lean_ros run summary' in graph.log('bringup')
    counts, outside = screenshot_of_the_bicycle(url, tmp_path / 'live.png')
    assert min(counts.values()) >= 40, counts
    assert not outside, outside
    viewer = pids.children(bringup.pid)
    bringup.send_signal(signal.SIGINT)
    assert bringup.wait(60) == 0, graph.log('bringup')[-3000:]
    deadline = time.monotonic() + 30.0
    while [p for p in viewer if pids.alive(p)] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in viewer if pids.alive(p)], graph.log('bringup')[-2000:]
    assert (bag / 'metadata.yaml').is_file()


def test_bike_lean_view_shows_a_recorded_run(graph, tmp_path):
    need_browser()
    bag = tmp_path / 'run'
    recording = graph.start('record', 'bike_lean_ros.bringup', args=(
        '--mode', 'lockstep', '--duration', '3', '--quiet', '--record', str(bag)))
    assert recording.wait(240) == 0, graph.log('record')[-3000:]
    view = graph.start('view', 'bike_lean_ros', args=('view', str(bag)))
    url = URL.search(wait_for(graph, 'view', 'open http', 240)).group(1)
    counts, outside = screenshot_of_the_bicycle(url, tmp_path / 'bag.png')
    assert min(counts.values()) >= 40, counts
    assert not outside, outside
    view.send_signal(signal.SIGINT)
    assert view.wait(30) == 130, graph.log('view')[-2000:]      # Ctrl-C: 130, one line


def test_a_viewer_that_dies_during_the_run_is_one_warning(graph):
    if live.available():
        pytest.skip(live.available())
    bringup = graph.start('bringup', 'bike_lean_ros.bringup', args=(
        '--mode', 'realtime', '--duration', '5', '--view', '--quiet'))
    wait_for(graph, 'bringup', 'bringup: view at', 240)
    viewer, = [p for p in pids.children(bringup.pid)
               if b'nodes.viewer' in pathlib.Path(f'/proc/{p}/cmdline').read_bytes()]
    os.kill(viewer, signal.SIGKILL)
    assert bringup.wait(240) == 0, graph.log('bringup')[-3000:]
    log = graph.log('bringup')
    assert log.count('warning: the viewer exited') == 1, log[-3000:]
    assert 'the run goes on' in log and 'bike_lean_ros run summary' in log


def fake_rerun(tmp_path):
    """Return a PYTHONPATH whose `rerun_cli` binary exits at once with an error."""
    package = tmp_path / 'fake' / 'rerun_cli'
    package.mkdir(parents=True)
    (package / '__init__.py').write_text('')
    binary = package / 'rerun'
    binary.write_text('#!/bin/sh\necho "error: no display here" >&2\nexit 3\n')
    binary.chmod(0o755)
    return str(tmp_path / 'fake') + os.pathsep + os.environ.get('PYTHONPATH', '')


def test_a_viewer_that_exits_at_its_start_is_one_line(graph, tmp_path):
    if live.available():
        pytest.skip(live.available())
    import subprocess
    import sys
    from conftest import ROOT
    env = dict(graph.env, PYTHONPATH=fake_rerun(tmp_path))
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.bringup', '--mode',
                             'lockstep', '--duration', '1', '--quiet', '--view'], cwd=ROOT,
                            capture_output=True, text=True, timeout=240, env=env)
    one_error_line(result, '--view', 'exited with status 3', 'no display here')
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros', 'view',
                             str(state_bag(tmp_path / 'bag'))], cwd=ROOT, capture_output=True,
                            text=True, timeout=240, env=env)
    one_error_line(result, 'exited with status 3', 'no display here')
