"""
A design read back from control.designs is the design computed, bit for bit, or none at all.

Each test keeps its designs in its own tmp_path (the `where` argument, or the environment).
"""

import json
import os
import pathlib
import pickle
import subprocess
import sys

from bike_lean_ros.control import config, designs, modes, stability
from bike_lean_ros.core import blas, names
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
# One setting of each kind of law: every mode, the actuator, the gain schedule, lqi's action.
VARIANTS = [{'mode': mode} for mode in names.CONTROLLER_MODES] + [
    {'actuator_enabled': True}, {'mode': 'steer', 'gain_schedule': True},
    {'mode': 'lean_steer', 'integral_action': True}]


def _settings(**changes):
    return config.validate(changes)


def _refuse_to_design(*args, **kwargs):
    raise AssertionError('designed again, although the design was on file')


def _torques(controller, count=25):
    """Return the controller's torques for a fixed random sequence of states."""
    rng = np.random.default_rng(7)
    controller.reset()
    return np.array([controller(rng.normal(size=len(names.STATES)), rng.normal(size=2),
                                rng.normal(size=2)) for _ in range(count)])


@pytest.mark.parametrize('changes', VARIANTS, ids=lambda c: '-'.join(map(str, c.values())))
def test_a_design_read_back_gives_the_torques_of_the_design_bit_for_bit(
        free, tmp_path, monkeypatch, changes):
    settings = _settings(**changes)
    computed, envelope = designs.designed(free, settings, where=tmp_path)
    assert len(list(tmp_path.glob('*.pickle'))) == 1
    monkeypatch.setattr(modes, 'build', _refuse_to_design)
    monkeypatch.setattr(stability, 'envelope', _refuse_to_design)
    read, read_envelope = designs.designed(free, settings, where=tmp_path)
    assert read is not computed and type(read) is type(computed)
    assert read_envelope == envelope
    assert np.array_equal(_torques(read), _torques(computed))


def test_another_setting_bicycle_or_code_is_another_design(free, parameters, monkeypatch):
    settings = _settings()
    base = designs.key(free, settings)
    assert designs.key(free, settings) == base
    assert designs.key(free, dict(settings, design_speed=6.0)) != base
    assert designs.key(free, settings, mode='lqi') != base
    heavier = Bicycle(BicycleParameters(dict(parameters.values, mBR=parameters['mBR'] + 1e-9)))
    assert designs.key(heavier, settings) != base
    assert designs.key(Bicycle(parameters, rigid_rider=True), settings) != base
    monkeypatch.setattr(designs, 'code_key', lambda: 'another version of the code')
    assert designs.key(free, settings) != base


def test_the_code_key_covers_the_model_control_and_core_modules_and_scipy(monkeypatch):
    listed = []
    monkeypatch.setattr(designs.ahead, 'source_key', lambda files: listed.extend(files))
    designs.code_key.__wrapped__()
    for module in ('model/linear.py', 'model/_generated_eom.py', 'control/lqr.py',
                   'control/stability.py', 'control/designs.py', 'core/names.py'):
        assert f'bike_lean_ros/{module}' in listed
    assert 'scipy/version.py' in listed


def test_a_model_with_other_equations_is_not_kept(parameters, tmp_path):
    from bike_lean_ros.model import bicycle
    other = Bicycle(parameters, terms=dict(bicycle._REAL))
    assert designs.key(other, _settings()) is None
    designs.designed(other, _settings(), where=tmp_path)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('content', [
    b'', b'\x00\xff\xfe garbage \x80\x04', pickle.dumps([1, 2]), pickle.dumps((1, 2)),
    pickle.dumps(('a controller', 'an envelope')), b'x' * (designs.MAX_BYTES + 1)],
    ids=['empty', 'binary', 'a list', 'two numbers', 'two strings', 'too large'])
def test_a_file_that_is_not_a_design_is_designed_again_and_replaced(
        free, tmp_path, monkeypatch, content):
    settings = _settings()
    path = tmp_path / f'{designs.key(free, settings)}.pickle'
    path.write_bytes(content)
    controller, envelope = designs.designed(free, settings, where=tmp_path)
    assert isinstance(envelope, stability.Envelope) and controller.mode == 'lqr'
    monkeypatch.setattr(modes, 'build', _refuse_to_design)
    assert designs.designed(free, settings, where=tmp_path)[1] == envelope


def test_a_truncated_design_is_designed_again(free, tmp_path):
    settings = _settings()
    designs.designed(free, settings, where=tmp_path)
    (path,) = tmp_path.glob('*.pickle')
    path.write_bytes(path.read_bytes()[:100])
    assert designs.designed(free, settings, where=tmp_path)[0].mode == 'lqr'
    assert designs._read(path) is not None


def test_a_directory_that_cannot_be_written_leaves_the_design_uncached(free, tmp_path):
    blocker = tmp_path / 'a file'
    blocker.write_text('not a directory')
    controller, envelope = designs.designed(free, _settings(), where=blocker / 'designs')
    assert controller.mode == 'lqr' and envelope.speed_low > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a file']


def test_a_directory_to_read_only_still_gives_its_designs(free, tmp_path, monkeypatch):
    settings = _settings()
    envelope = designs.designed(free, settings, where=tmp_path)[1]

    def refuse(*args, **kwargs):      # what a read-only directory does (root may write all)
        raise PermissionError('read-only file system')
    monkeypatch.setattr(designs.os, 'utime', refuse)
    monkeypatch.setattr(modes, 'build', _refuse_to_design)
    assert designs.designed(free, settings, where=tmp_path)[1] == envelope


def test_errors_of_a_design_pass_through_and_are_not_kept(free, tmp_path):
    with pytest.raises(stability.EnvelopeError, match='not stable'):
        designs.designed(free, _settings(speed_range=[1.0, 3.0]), where=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_where_the_designs_live_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv(designs.CHOICE, raising=False)
    monkeypatch.setenv('HOME', str(tmp_path / 'home'))
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path / 'cache'))
    assert designs.directory() == tmp_path / 'cache' / 'bike_lean_ros' / 'designs'
    monkeypatch.setenv('XDG_CACHE_HOME', 'relative/ignored')   # the XDG spec: absolute only
    assert designs.directory() == tmp_path / 'home' / '.cache' / 'bike_lean_ros' / 'designs'
    monkeypatch.setenv(designs.CHOICE, str(tmp_path / 'chosen'))
    assert designs.directory() == tmp_path / 'chosen'
    monkeypatch.setenv(designs.CHOICE, 'off')
    assert designs.directory() is None


def test_off_keeps_nothing(free, tmp_path, monkeypatch):
    monkeypatch.setenv(designs.CHOICE, 'off')
    monkeypatch.setenv('HOME', str(tmp_path))
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))
    assert designs.designed(free, _settings())[0].mode == 'lqr'
    assert list(tmp_path.iterdir()) == []


def test_the_least_recently_used_designs_go_beyond_keep(free, tmp_path, monkeypatch):
    monkeypatch.setattr(designs, 'KEEP', 2)
    speeds = (5.0, 6.0, 7.0)
    for age, speed in enumerate(speeds):
        designs.designed(free, _settings(design_speed=speed), where=tmp_path)
        for path in tmp_path.glob('*.pickle'):      # each earlier one a minute older
            stat = path.stat()
            os.utime(path, (stat.st_atime - 60, stat.st_mtime - 60))
    kept = {path.stem for path in tmp_path.glob('*.pickle')}
    assert kept == {designs.key(free, _settings(design_speed=v)) for v in speeds[1:]}
    assert not list(tmp_path.glob('.*'))            # no partial file left


_PROBE = """
import sys
from bike_lean_ros.control import config, designs
from bike_lean_ros.core import paths
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
model = Bicycle(BicycleParameters.from_yaml(paths.config_file('bicycle.yaml')))
controller, envelope = designs.designed(model, config.validate({}))
print(controller.mode, 'scipy' in sys.modules)
"""


def test_a_controller_that_reads_its_design_starts_without_scipy(tmp_path):
    env = dict(os.environ, **{designs.CHOICE: str(tmp_path)})
    seen = []
    for _ in range(2):
        result = subprocess.run([sys.executable, '-c', _PROBE], cwd=ROOT, env=env,
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, result.stderr
        seen.append(result.stdout.split())
    assert seen == [['lqr', 'True'], ['lqr', 'False']]


_KEY = """
import json, sys
from bike_lean_ros.control import config, designs
from bike_lean_ros.core import blas, paths
from bike_lean_ros.model.bicycle import Bicycle
from bike_lean_ros.model.parameters import BicycleParameters
model = Bicycle(BicycleParameters.from_yaml(paths.config_file('bicycle.yaml')))
print(json.dumps([designs.key(model, config.validate({})), blas.fingerprint()['openblas'],
                  'scipy' in sys.modules]))
"""


def _key_in_a_process(**environment):
    """Return [key, OpenBLAS kernels, scipy loaded] of the paper's design in a new process."""
    result = subprocess.run([sys.executable, '-c', _KEY], cwd=ROOT, capture_output=True,
                            env=dict(os.environ, **environment), text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_a_design_of_another_blas_kernel_is_another_design(free):
    # One written by a process whose OpenBLAS ran another kernel (OPENBLAS_CORETYPE) differs
    # from this process's in its last bits: it must not be read back here.
    here = designs.key(free, _settings())
    kernels = blas.fingerprint()['openblas']
    assert kernels, 'numpy runs on an OpenBLAS that names its kernel (its wheels do)'
    other = 'Sandybridge' if kernels[0][0] != 'Sandybridge' else 'Haswell'
    key, their_kernels, _ = _key_in_a_process(OPENBLAS_CORETYPE=other)
    assert their_kernels[0][0] == other and key != here
    threads = str(kernels[0][1] + 1)        # another thread count: another design too
    assert _key_in_a_process(OPENBLAS_NUM_THREADS=threads)[0] != here


def test_a_process_without_scipy_keys_the_design_as_one_with_it(free):
    assert 'scipy.linalg' in sys.modules    # here: scipy's OpenBLAS loaded beside numpy's
    key, _, scipy_loaded = _key_in_a_process()
    assert not scipy_loaded and key == designs.key(free, _settings())
