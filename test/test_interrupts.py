"""
Ctrl-C in `bike-lean`: exit 130 and one line, in every subcommand (issue 10).

simulate keeps the CSV rows computed so far; a Ctrl-C that numpy turns into an ImportError
is still an interrupt; a second Ctrl-C prints no traceback.
"""

import csv
import os
import pathlib
import signal
import subprocess
import sys
import time

from bike_lean_ros import sim
from cli_util import command, ros_env, TIMEOUT, write_bag
from conftest import ROOT
import pids
import pytest


def _wait_for(condition, process, what, timeout=TIMEOUT):
    """Poll `condition` until true; fail if the process ends first or the time runs out."""
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None:
            pytest.fail(f'the process ended ({process.returncode}) before {what}: '
                        f'{process.stderr.read()[-2000:]}')
        if time.monotonic() > deadline:
            pytest.fail(f'no {what} within {timeout} s')
        time.sleep(0.02)


def _interrupt(process):
    process.send_signal(signal.SIGINT)
    try:
        _, err = process.communicate(timeout=TIMEOUT)
    finally:
        if process.poll() is None:
            process.kill()
    return err


def _rows(path):
    lines = path.read_text().splitlines()
    return len(lines) - 1 if lines else 0


def test_ctrl_c_during_simulate_keeps_the_rows_and_exits_130(tmp_path):
    out = tmp_path / 'run.csv'
    process = subprocess.Popen(command('simulate', '--controller', 'lqr', '--duration', 3600,
                                       '--rate', 500, '--output', out),
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    try:
        _wait_for(lambda: out.exists() and _rows(out) >= 200, process, 'CSV rows')
        seen = _rows(out)
        err = _interrupt(process)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, err
    assert 'Traceback' not in err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith('bike-lean: interrupted at t = '), err
    rows = list(csv.reader(out.open()))
    assert rows[0][0] == 'time [s]'
    kept = rows[1:]
    assert len(kept) >= seen
    assert f'keeps the {len(kept)} rows computed' in lines[0]
    # Every row complete, one tick apart: nothing lost, nothing torn.
    assert all(len(r) == len(sim.CSV_COLUMNS) for r in kept)
    times = [float(r[0]) for r in kept]
    assert times == pytest.approx([k / 500 for k in range(len(kept))], abs=1e-9)


@pytest.mark.parametrize('args, ready', [
    (['simulate', '--controller', 'lqr', '--duration', 3600], None),
    pytest.param(['bench', '--quick'], 'bench:', marks=pytest.mark.graph),   # ROS runs
    (['figures', '--out', '{tmp}/figures'], None),
    (['simulate', '--duration', 1000, '--dt', 0.001], None),
])
def test_ctrl_c_in_any_subcommand_exits_130_in_one_line(tmp_path, args, ready):
    args = [str(a).format(tmp=tmp_path) for a in args]
    process = subprocess.Popen(command(*args), cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=ros_env(),
                               start_new_session=True)
    try:
        # Interrupt once the subcommand runs: its module is imported (python -X importtime
        # is not needed: the first line of progress, or the lazy import of numpy).
        marker = tmp_path / 'started'
        if ready is None:
            _wait_for_import(process, marker)
        else:
            _wait_for_line(process, ready)
        err = _interrupt(process)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, err[-2000:]
    assert 'Traceback' not in err
    lines = [line for line in err.splitlines() if not line.startswith('bench: ')]
    assert len(lines) == 1 and lines[0].startswith('bike-lean: '), err[-2000:]
    assert 'interrupted' in lines[0]


@pytest.mark.graph
def test_ctrl_c_in_the_fleet_benchmark_alone_exits_130_in_one_line_and_stops_its_graphs():
    process = subprocess.Popen([sys.executable, '-m', 'bike_lean_ros.bench.fleet', '--quick'],
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env=ros_env(), start_new_session=True)
    graphs = []
    try:
        _wait_for_line(process, 'bench: 9. markers round 1')
        # Interrupted while a bringup of it runs (in a session of its own, as bench starts it).
        _wait_for(lambda: graphs.extend(pids.children(process.pid)) or graphs, process,
                  "the benchmark's first bringup")
        err = _interrupt(process)
        left = [p for p in graphs if pids.alive(p)]     # stopped on the way out, or not
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        pids.kill(graphs)
    assert process.returncode == 130, err[-2000:]
    assert 'Traceback' not in err
    assert [line for line in err.splitlines() if not line.startswith('bench: ')] == [
        'bench.fleet: interrupted'], err[-2000:]
    assert not left, left


def test_a_ctrl_c_while_the_bench_starts_a_process_comes_once_it_is_known(monkeypatch,
                                                                          tmp_path):
    # Raised inside Popen, after the fork, it left a bringup running that nobody stopped
    # (seen beside two busy processes: 2 of 15 runs of the test above).
    from bike_lean_ros.bench import processes
    monkeypatch.setattr(processes, 'ros_env', lambda: dict(os.environ))
    monkeypatch.setattr(processes, '_STARTED', [])
    real_popen = subprocess.Popen

    def popen_interrupted(*args, **kwargs):
        process = real_popen(*args, **kwargs)
        signal.raise_signal(signal.SIGINT)       # as a Ctrl-C just after the fork
        return process
    monkeypatch.setattr(processes.subprocess, 'Popen', popen_interrupted)
    sleeper = [sys.executable, '-c', 'import time; time.sleep(60)']
    with pytest.raises(KeyboardInterrupt):
        processes.start(sleeper, tmp_path / 'sleeper.log')
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    [process] = processes._STARTED
    assert process.poll() is None
    # The child does not inherit a held SIGINT: stop_started's first signal stops it.
    began = time.monotonic()
    processes.stop_started()
    assert process.returncode is not None and time.monotonic() - began < 15.0
    assert processes._STARTED == []


def test_ctrl_c_turned_into_an_import_error_is_still_an_interrupt(monkeypatch, capsys):
    # numpy's PyCapsule_Import turns a SIGINT that lands while its C extensions load into an
    # ImportError with no KeyboardInterrupt in the chain (seen in CI: `figures` interrupted
    # during `import numpy`).
    from bike_lean_ros import cli

    def handler(args):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            pass            # swallowed, as a C extension does
        raise ImportError('PyCapsule_Import could not import module "datetime"')

    monkeypatch.setattr(cli, 'resolve', lambda args: handler)
    try:
        assert cli.main(['linearize', '--speed', '5']) == 130
        assert capsys.readouterr().err == 'bike-lean: interrupted\n'
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN     # a second Ctrl-C: quiet
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def test_an_import_error_of_its_own_is_an_internal_error(monkeypatch, capsys):
    from bike_lean_ros import cli

    def handler(args):
        raise ImportError('no module named nothing')

    monkeypatch.setattr(cli, 'resolve', lambda args: handler)
    assert cli.main(['linearize', '--speed', '5']) == 1
    assert capsys.readouterr().err.startswith('bike-lean: internal error: ImportError: no module')


@pytest.mark.graph      # replay starts rclpy
def test_ctrl_c_during_replay_exits_130_in_one_line(tmp_path):
    from rosbags.typesys import get_typestore, Stores
    float64 = get_typestore(Stores.ROS2_JAZZY).types['std_msgs/msg/Float64']
    bag = tmp_path / 'bag'
    write_bag(bag, [('/speed_ref', 'std_msgs/msg/Float64', float64(data=5.0))])
    # No graph: the replay waits for a subscriber that never comes, until Ctrl-C.
    process = subprocess.Popen(command('replay', bag), cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=ros_env(),
                               start_new_session=True)
    try:
        _wait_for_line(process, 'waiting for 1 subscriber(s) of speed_ref')
        err = _interrupt(process)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, err
    assert 'Traceback' not in err
    assert err.strip().splitlines() == ['bike-lean: replay interrupted (0 of 1 messages '
                                        'replayed)']


def _wait_for_line(process, marker):
    """Read stderr until a line holds `marker` (the process's progress)."""
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        if not line:
            pytest.fail(f'the process ended before printing {marker!r}')
        if marker in line:
            return
    pytest.fail(f'no {marker!r} within {TIMEOUT} s')


def _wait_for_import(process, marker):
    """Wait until the process has imported numpy (the subcommand is running)."""
    _wait_for(lambda: _maps_numpy(process.pid), process, 'the subcommand to start')


def _maps_numpy(pid):
    try:
        return 'numpy' in pathlib.Path(f'/proc/{pid}/maps').read_text()
    except OSError:
        return False


def test_an_interrupt_caught_after_exec_of_a_string_still_exits_130(tmp_path):
    # A KeyboardInterrupt that leaves exec() of a string (as while a dataclass or a
    # namedtuple is made during an import) sets CPython's flag of an unhandled interrupt;
    # after `python -m`, CPython killed itself with SIGINT (-2) although main returned 130.
    (tmp_path / 'interrupted_in_exec.py').write_text(
        'import sys\n'
        'from bike_lean_ros import cli\n'
        "cli.resolve = lambda args: lambda a: exec('raise KeyboardInterrupt')\n"
        "sys.exit(cli.main(['linearize', '--speed', '5']))\n")
    result = subprocess.run([sys.executable, '-m', 'interrupted_in_exec'], cwd=ROOT,
                            capture_output=True, text=True, timeout=TIMEOUT,
                            env=dict(os.environ, PYTHONPATH=str(tmp_path)))
    assert result.returncode == 130, result
    assert result.stderr == 'bike-lean: interrupted\n'


def test_a_ctrl_c_that_lands_while_the_hook_runs_is_sent_again_after_it():
    # Starting the hook's thread waits for it; on a loaded machine its SIGINT can come in
    # that wait (seen in CI), where a KeyboardInterrupt would be dropped as well. The handler
    # lets it go there, and the thread sends it again until one is raised outside.
    import threading
    import weakref

    from bike_lean_ros import cli

    class Thing:
        pass

    def interrupted(ref):
        raise KeyboardInterrupt

    interrupts = cli._Interrupts()
    interrupts.in_hook = True
    assert interrupts(signal.SIGINT, None) is None and interrupts.count == 0
    interrupts.in_hook = False
    start = threading.Thread.start

    def start_and_signal(thread):
        start(thread)
        signal.raise_signal(signal.SIGINT)        # lands inside the hook
    previous = signal.signal(signal.SIGINT, interrupts)
    previous_hook = sys.unraisablehook
    sys.unraisablehook = interrupts.unraisable_hook(lambda unraisable: None)
    threading.Thread.start = start_and_signal
    try:
        thing = Thing()
        ref = weakref.ref(thing, interrupted)
        with pytest.raises(KeyboardInterrupt):
            del thing
            deadline = time.monotonic() + TIMEOUT
            while time.monotonic() < deadline:
                time.sleep(0.001)
        assert interrupts.count == 1       # the one let go in the hook is not counted
        assert ref() is None
    finally:
        threading.Thread.start = start
        sys.unraisablehook = previous_hook
        signal.signal(signal.SIGINT, previous)


def test_a_ctrl_c_that_python_drops_in_a_callback_is_raised_again():
    # A Ctrl-C during an import can land in a weakref callback of importlib's module locks,
    # where Python prints the KeyboardInterrupt as "Exception ignored" and drops it: the
    # command then ran on to its end and exited 0. bike-lean's hook sends SIGINT again.
    import weakref

    from bike_lean_ros import cli

    class Thing:
        pass

    def interrupted(ref):
        raise KeyboardInterrupt

    def failed(ref):
        raise ValueError('dropped as before')

    interrupts, others = cli._Interrupts(), []
    previous = signal.signal(signal.SIGINT, interrupts)
    previous_hook = sys.unraisablehook
    sys.unraisablehook = interrupts.unraisable_hook(others.append)
    try:
        thing = Thing()
        ref = weakref.ref(thing, interrupted)
        with pytest.raises(KeyboardInterrupt):
            del thing                   # the callback's KeyboardInterrupt: dropped, then
            deadline = time.monotonic() + TIMEOUT
            while time.monotonic() < deadline:      # raised again by the hook's SIGINT
                time.sleep(0.001)
        assert interrupts.count == 1
        assert ref() is None
        thing = Thing()
        ref = weakref.ref(thing, failed)
        del thing
        assert [type(u.exc_value) for u in others] == [ValueError]
    finally:
        sys.unraisablehook = previous_hook
        signal.signal(signal.SIGINT, previous)
