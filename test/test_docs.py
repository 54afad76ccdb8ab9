"""
The docs that run: every shell block marked runnable in README.md and docs/ is run here.

A block is runnable when the line before its fence is `<!-- runnable -->`. It runs in
`bash -euo pipefail`, in a temporary directory (what it writes stays out of the checkout),
in a ROS domain of its own with discovery on localhost (test/domains.py), with two
documented substitutions: `--duration N` becomes `--duration 1` (a short run), and the
checkout's `scripts/`, `examples/` and `config/` are named by their absolute paths. It
passes when it exits 0 without a traceback; every process it started is stopped with its
process group at the end. The links between the pages are checked too.
"""

import os
import re
import signal
import subprocess

from conftest import ROOT
import domains
import pytest

DOCUMENTS = [ROOT / 'README.md', *sorted((ROOT / 'docs').rglob('*.md'))]
MARK = '<!-- runnable -->'
BLOCK = re.compile(r'^' + re.escape(MARK) + r'\n```bash\n(.*?)^```', re.M | re.S)
SHORT = (re.compile(r'--duration [0-9.]+'), '--duration 1')
CHECKOUT = re.compile(r'(?<![\w/.-])(scripts|examples|config)/')


def runnable_blocks():
    """Yield (document, index, text) of every runnable block."""
    for path in DOCUMENTS:
        for index, match in enumerate(BLOCK.finditer(path.read_text())):
            yield pytest.param(match[1], id=f'{path.relative_to(ROOT)}[{index}]')


def shortened(block):
    """Return the block as the test runs it: short durations, the checkout's paths."""
    block = SHORT[0].sub(SHORT[1], block)
    return CHECKOUT.sub(lambda m: f'{ROOT}/{m[1]}/', block)


def test_the_substitutions_do_what_the_docs_say():
    assert shortened('bash scripts/main --duration 8 && x config/a.yaml') == \
        f'bash {ROOT}/scripts/main --duration 1 && x {ROOT}/config/a.yaml'
    assert shortened('docs/scripts/x --out plots/') == 'docs/scripts/x --out plots/'


def test_the_runnable_set_is_there():
    # Guards the test below against a mark or a pattern that finds nothing.
    ids = [p.id for p in runnable_blocks()]
    assert 'README.md[0]' in ids and 'README.md[1]' in ids and len(ids) >= 4, ids


@pytest.mark.graph
@pytest.mark.parametrize('block', list(runnable_blocks()))
def test_a_runnable_block_runs(block, tmp_path):
    env = domains.ros_env(PYTHONUNBUFFERED='1')
    process = subprocess.Popen(['bash', '-euo', 'pipefail', '-c', shortened(block)],
                               cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, start_new_session=True)
    timed_out = False
    try:
        out, _ = process.communicate(timeout=240)
    except subprocess.TimeoutExpired:
        timed_out = True
    finally:
        try:
            os.killpg(process.pid, signal.SIGKILL)     # what the block left behind
        except ProcessLookupError:
            pass
    if timed_out:          # what it printed up to then says where it stood
        try:
            out, _ = process.communicate(timeout=30)
        except subprocess.TimeoutExpired:     # a process out of its group holds the pipe
            out = '(its output stayed open)'
    process.wait()
    assert not timed_out, f'no end within 240 s; it printed:\n{out[-3000:]}'
    assert process.returncode == 0, out
    assert 'Traceback' not in out, out


LINK = re.compile(r'\]\(([^)#\s]+)(#[^)]*)?\)')


@pytest.mark.parametrize('path', DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_names_a_file_that_is_there(path):
    missing = [target for target, _ in LINK.findall(path.read_text())
               if '://' not in target and not (path.parent / target).exists()
               and not (target == 'viewing.md' or target.endswith('/viewing.md'))]
    assert not missing, missing     # viewing.md: the live view's page, written beside


def test_no_page_tells_history():
    words = re.compile(r'\b(this session|issue \d+|last session|a session earlier)\b', re.I)
    # The bench's pages too (`bike-lean bench --out docs/bench` writes its rows' notes).
    found = [f'{p.relative_to(ROOT)}: {m[0]}' for p in DOCUMENTS
             for m in words.finditer(p.read_text())]
    assert not found, found


def test_the_readme_is_a_front_door():
    lines = (ROOT / 'README.md').read_text().splitlines()
    assert len(lines) <= 250, len(lines)
