"""The installed copy adopts the checkout's numba cache of the same sources (warm_up)."""

import os
import subprocess
import sys

from bike_lean_ros.model import warm_up
from conftest import ROOT


def test_only_the_cache_of_identical_sources_is_adopted_with_their_time(tmp_path):
    source, target = tmp_path / 'checkout', tmp_path / 'installed'
    for folder in (source / '__pycache__', target):
        folder.mkdir(parents=True)
    for name, text in (('kernels', 'a = 1\n'), ('dop853', 'b = 2\n'),
                       ('_generated_eom', 'c = 3\n')):
        (source / f'{name}.py').write_text(text)
        (target / f'{name}.py').write_text(text if name != 'dop853' else 'b = 3\n')
    os.utime(source / 'kernels.py', ns=(1_000_000_123, 2_000_000_456))
    entries = ('kernels.pitch-76.py311.nbi', 'kernels.pitch-76.py311.1.nbc',
               'dop853.integrate-192.py311.nbi', 'other.f-1.py311.nbi')
    for entry in entries:
        (source / '__pycache__' / entry).write_bytes(entry.encode())

    # dop853 differs; _generated_eom has no cache to adopt.
    assert warm_up.adopt_cache(source, target) == ['kernels']
    assert sorted(p.name for p in (target / '__pycache__').iterdir()) == sorted(entries[:2])
    assert (target / '__pycache__' / entries[1]).read_bytes() == entries[1].encode()
    assert (target / 'kernels.py').stat().st_mtime_ns == 2_000_000_456


def test_a_missing_source_directory_adopts_nothing(tmp_path):
    (tmp_path / 'installed').mkdir()
    assert warm_up.adopt_cache(tmp_path / 'none', tmp_path / 'installed') == []


def test_a_missing_cache_from_is_one_line_and_exit_2(tmp_path):
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros.model.warm_up',
                             '--cache-from', str(tmp_path / 'none')], cwd=ROOT,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result
    assert result.stderr.splitlines() == [
        f'python -m bike_lean_ros.model.warm_up: error: --cache-from: {tmp_path / "none"}: '
        'no such directory'], result.stderr
