"""
The kernels compiled ahead of time (model/ahead.py): the JIT's results to the bit, no numba.

The checkout's extension is built by scripts/_env.sh (warm_up). On a machine without a C
compiler or Python's headers it cannot be: warm_up records why, the tests that need the
extension skip and say it, and the plant runs numba's JIT kernels (test_model, test_plant
and the rest pass on either).
"""

import json
import os
import shutil
import subprocess
import sys

from bike_lean_ros.core import paths
from bike_lean_ros.model import ahead, bicycle, warm_up
from bike_lean_ros.model.parameters import BicycleParameters
from bike_lean_ros.model.status import Advanced
from conftest import ROOT
import numpy as np
import pytest


def _extension():
    """Return the checkout's extension; skip where warm_up found that it cannot be built."""
    module = ahead.load()
    if module is None:
        manifest = ahead.manifest_path()
        said = json.loads(manifest.read_text()) if manifest.is_file() else {}
        if said.get('built') is False:    # no C compiler, no Python headers: the JIT's run
            pytest.skip(f'the kernels could not be compiled ahead of time on this machine '
                        f'(warm_up said: {said.get("why")}); the plant runs the JIT kernels')
        pytest.fail('the checkout has no fresh extension of model/ahead.py: source '
                    'scripts/_env.sh to build it')
    return module


def _same(first, second):
    """Return whether two kernel results (arrays, numbers, nested tuples) are bit-equal."""
    if isinstance(first, tuple):
        return len(first) == len(second) and all(map(_same, first, second))
    return np.array_equal(np.asarray(first), np.asarray(second), equal_nan=True)


def test_the_extension_integrates_as_the_jit_kernels_do_to_the_bit():
    extension = _extension()
    from bike_lean_ros.model import dop853, kernels
    model = bicycle.Bicycle(BicycleParameters.from_yaml(paths.config_file('bicycle.yaml')))
    rng = np.random.default_rng(20081)
    for inputs, limits in ((2, (1.0, 1.0)), (3, (1.0, 1.0)), (2, (0.025, 1.0))):
        state = model.upright_state(4.0)
        state[0] = 0.02
        known, step, guess = bicycle._UNKNOWN[inputs], 0.005, 0.0
        for _ in range(150):
            torques = rng.normal(size=inputs) * 4.0
            arguments = (state, torques, 0.005, step, guess, model._kernel_model,
                         (1e-11, 1e-11), limits, known)
            jit = dop853.integrate(*arguments)
            ahead_of_time = Advanced._make(extension.integrate(*arguments))
            assert _same(tuple(jit), tuple(ahead_of_time)), (inputs, limits)
            if jit.status != 0:
                break
            state, step, guess = jit.state, jit.step_size, jit.pitch_guess
            known = (jit.end_slope, jit.end_input, torques)
        # The fall case ends in a fall; the others run their 150 steps.
        assert (jit.status == 1) == (limits[0] < 1.0), jit
        free, p, masses, gravity = model._kernel_model
        assert _same(kernels.rates(state, free, guess, p),
                     extension.rates(state, free, guess, p))
        assert _same(kernels.derivative(state, torques, free, guess, p),
                     extension.derivative(state, torques, free, guess, p))
        assert _same(kernels.energies(state, free, guess, p, masses, gravity),
                     extension.energies(state, free, guess, p, masses, gravity))


_PROBE = """
import sys
from bike_lean_ros import sim
from bike_lean_ros.core import paths
from bike_lean_ros.model import bicycle
from bike_lean_ros.model.parameters import BicycleParameters
model = bicycle.Bicycle(BicycleParameters.from_yaml(paths.config_file('bicycle.yaml')))
plant = sim.Plant(model, model.upright_state(5.0))
plant.step((1.0, 0.5), 0.005)
plant.outputs()
print(bicycle.compiled_kind(), *(name in sys.modules for name in ('numba', 'llvmlite', 'scipy')))
"""


def test_a_plant_that_steps_on_the_extension_never_imports_numba_or_scipy():
    _extension()
    result = subprocess.run([sys.executable, '-c', _PROBE], cwd=ROOT, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ['ahead', 'of', 'time', 'False', 'False', 'False']
    jit = subprocess.run([sys.executable, '-c', _PROBE], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, env=dict(os.environ, **{ahead.CHOICE: 'jit'}))
    assert jit.returncode == 0, jit.stderr
    assert jit.stdout.split()[:4] == ['numba', 'JIT', 'True', 'True']


def test_the_paper_run_on_either_kernels_writes_the_same_file(tmp_path):
    _extension()
    outputs = {}
    for kind in ('ahead', 'jit'):
        outputs[kind] = tmp_path / f'{kind}.csv'
        env = dict(os.environ, **{ahead.CHOICE: kind})
        result = subprocess.run(
            [sys.executable, '-m', 'bike_lean_ros', 'simulate', '--controller', 'lqr',
             '--duration', '4', '--output', str(outputs[kind])],
            cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
        assert result.returncode == 0, result.stderr
    rows = outputs['ahead'].read_text().splitlines()
    assert len(rows) > 800       # 4 s at 200 Hz, and a header
    assert rows == outputs['jit'].read_text().splitlines()


def _copy_tree(tmp_path):
    """Copy the extension, its manifest and the files it lists; return the model dir."""
    manifest = json.loads(ahead.manifest_path().read_text())
    model_dir = tmp_path / 'bike_lean_ros' / 'model'
    for entry in manifest['files']:
        root, relative = entry.split('/', 1)
        if root == 'bike_lean_ros':
            (model_dir.parent / relative).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ahead.MODEL_DIR.parent / relative, model_dir.parent / relative)
    ahead.extension_path(model_dir).parent.mkdir()
    shutil.copy2(ahead.extension_path(), ahead.extension_path(model_dir))
    shutil.copy2(ahead.manifest_path(), ahead.manifest_path(model_dir))
    return model_dir


def test_an_extension_is_taken_only_while_every_file_it_was_built_from_is_the_same(tmp_path):
    _extension()
    model_dir = _copy_tree(tmp_path)
    assert ahead.fresh_manifest(model_dir) is not None
    kernels_py = model_dir / 'kernels.py'
    kernels_py.write_text(kernels_py.read_text() + '# an edit\n')
    assert ahead.fresh_manifest(model_dir) is None
    shutil.copy2(ahead.MODEL_DIR / 'kernels.py', kernels_py)
    assert ahead.fresh_manifest(model_dir) is not None
    (model_dir.parent / 'core' / 'names.py').unlink()
    assert ahead.fresh_manifest(model_dir) is None


@pytest.mark.parametrize('manifest', [
    b'\x00\xff\xfe binary', b'[]', b'{"built": true}', b'{"built": false, "why": "no cc"}',
    b'{"built": true, "key": "0", "files": ["../../etc/passwd"]}',
    b'{"built": true, "key": "0", "files": [7]}'])
def test_a_manifest_that_does_not_hold_means_the_jit_kernels(tmp_path, manifest):
    _extension()
    model_dir = _copy_tree(tmp_path)
    ahead.manifest_path(model_dir).write_bytes(manifest)
    assert ahead.fresh_manifest(model_dir) is None
    assert ahead.load(model_dir) is None


def test_a_fresh_manifest_without_its_extension_means_the_jit_kernels(tmp_path):
    _extension()
    model_dir = _copy_tree(tmp_path)
    ahead.extension_path(model_dir).unlink()
    assert ahead.fresh_manifest(model_dir) is None


def test_the_installed_copy_adopts_the_extension_only_for_the_same_sources(tmp_path):
    _extension()
    source, target = _copy_tree(tmp_path / 'checkout'), _copy_tree(tmp_path / 'installed')
    for path in (ahead.extension_path(target), ahead.manifest_path(target)):
        path.unlink()
    assert warm_up.adopt_ahead(source, target)
    assert ahead.extension_path(target).read_bytes() == ahead.extension_path().read_bytes()
    assert ahead.fresh_manifest(target) is not None
    (target / 'dop853.py').write_text('# another integrator\n')
    for path in (ahead.extension_path(target), ahead.manifest_path(target)):
        path.unlink()
    assert not warm_up.adopt_ahead(source, target)
    assert not ahead.manifest_path(target).exists()
