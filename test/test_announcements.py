"""Recorders that say they are there (core/announcements.py), without ROS."""

import subprocess
import sys

from bike_lean_ros.core import announcements
import pytest


@pytest.fixture(autouse=True)
def runtime_dir(tmp_path, monkeypatch):
    monkeypatch.setenv('XDG_RUNTIME_DIR', str(tmp_path))
    return tmp_path


def test_none_is_announced_before_anyone_announces():
    assert not announcements.directory().exists()
    assert announcements.announced(7, '/') == 0


def test_an_announcement_counts_for_its_domain_and_namespace_only_until_withdrawn():
    path = announcements.announce(7, '/bike1')
    assert announcements.announced(7, '/bike1') == 1
    assert announcements.announced(7, '/') == 0
    assert announcements.announced(7, '/bike') == 0
    assert announcements.announced(17, '/bike1') == 0
    assert announcements.announced(7, '/bike1/inner') == 0
    nested = announcements.announce(7, '/bike1/inner')
    assert announcements.announced(7, '/bike1') == 1     # not the nested namespace's
    announcements.withdraw(path)
    announcements.withdraw(path)                         # gone already: nothing happens
    assert announcements.announced(7, '/bike1') == 0
    assert announcements.announced(7, '/bike1/inner') == 1
    announcements.withdraw(nested)


def test_the_entry_of_a_process_that_is_gone_is_removed_by_the_next_reader():
    child = subprocess.Popen([sys.executable, '-c', ''])
    child.wait()
    path = announcements.announce(3, '/', pid=child.pid)
    assert path.exists()
    assert announcements.announced(3, '/') == 0
    assert not path.exists()


def test_a_process_id_taken_by_another_process_does_not_count():
    path = announcements.announce(3, '/')
    path.write_text('1')        # started at another time than this process did
    assert announcements.announced(3, '/') == 0
    assert announcements.started(announcements.os.getpid()) not in ('', '1')


def test_the_directory_is_this_users_alone(runtime_dir):
    announcements.announce(3, '/')
    folder = announcements.directory()
    assert folder.parent.parent == runtime_dir
    assert folder.stat().st_mode & 0o077 == 0
