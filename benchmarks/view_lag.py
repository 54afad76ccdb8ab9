"""
How far behind the live view's page is: a page opened at once, and one opened late.

    python benchmarks/view_lag.py [--duration S] [--late S] [--out DIR]

Starts `bike-lean-bringup --mode paced --view` (its own ROS domain, localhost only), opens
the printed URL in headless chromium (/usr/bin/chromium, `--disable-gpu`: software
rendering, as a machine without a GPU has it) through Playwright, opens a second page
`--late` seconds later, and screenshots both pages twice, 15 s apart, into DIR. Read each
screenshot's time cursor (bottom right: the simulated time the page shows) and Rerun's
latency (top bar) beside the wall time printed for it. Needs the view extra, Playwright
and chromium (requirements-view.txt; `apt-get install chromium`).
"""

import argparse
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
FLAGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
         '--disable-component-update', '--disable-sync', '--no-first-run']
URL = re.compile(r'(http://127\.0\.0\.1:\d+/\?url=\S+)')


def wait_for_url(log_path, process):
    """Return the view's URL once bringup printed it."""
    while True:
        match = URL.search(log_path.read_text(errors='replace'))
        if match:
            return match.group(1)
        if process.poll() is not None:
            sys.exit(f'view_lag: bringup exited with {process.returncode}; see {log_path}')
        time.sleep(0.2)


def screenshots(url, late, out, start):
    """Open the pages and take the screenshots; print what each one is."""
    from playwright.sync_api import sync_playwright
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path='/usr/bin/chromium', args=FLAGS)
        viewport = {'width': 1000, 'height': 600}
        first = browser.new_page(viewport=viewport)
        first.goto(url, timeout=300_000)
        while time.monotonic() - start < late:
            time.sleep(0.2)
        second = browser.new_page(viewport=viewport)
        second.goto(url, timeout=300_000)
        print(f'view_lag: late page opened at {time.monotonic() - start:.1f} s', flush=True)
        shots = [('at_once', first), ('late', second)] * 2
        for k, (name, page) in enumerate(shots):
            while time.monotonic() - start < late + 10 + 15 * k:
                time.sleep(0.2)
            page.bring_to_front()
            path = out / f'{k}_{name}.png'
            page.screenshot(path=str(path), timeout=600_000)
            print(f'view_lag: {path}: taken at {time.monotonic() - start:.1f} s wall, load '
                  f'{os.getloadavg()[0]:.1f}', flush=True)
        browser.close()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--duration', type=float, default=60.0, help='simulated seconds')
    parser.add_argument('--late', type=float, default=25.0,
                        help='wall seconds before the second page opens')
    parser.add_argument('--out', default='view_lag', help='directory of the screenshots')
    args = parser.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '81'),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    log_path = out / 'bringup.log'
    with open(log_path, 'w') as log:
        bringup = subprocess.Popen(
            [sys.executable, '-m', 'bike_lean_ros.bringup', '--mode', 'paced', '--duration',
             str(args.duration), '--view', '--quiet'], cwd=ROOT, env=env, stdout=log,
            stderr=subprocess.STDOUT, start_new_session=True)
    try:
        url = wait_for_url(log_path, bringup)
        print(f'view_lag: load {os.getloadavg()[0]:.1f}; {url}', flush=True)
        screenshots(url, args.late, out, time.monotonic())
    finally:
        os.killpg(bringup.pid, signal.SIGINT)
        bringup.wait(60)
    return 0


if __name__ == '__main__':
    sys.exit(main())
