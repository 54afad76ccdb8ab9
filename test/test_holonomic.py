"""The pitch that grounds the front wheel: one Newton solve, compiled and as Python."""

import math
import subprocess
import sys

from bike_lean_ros.model import kernels
from bike_lean_ros.model.bicycle import PitchError
from conftest import ROOT
import numpy as np
import pytest


def test_the_python_pitch_is_the_compiled_kernels_to_the_last_bit(free):
    rng = np.random.default_rng(2)
    for lean, steer in rng.uniform([-1.2, -1.2], [1.2, 1.2], size=(200, 2)):
        ours = free.pitch(lean, steer, guess=0.0)
        compiled = kernels.pitch(lean, steer, 0.0, free._p_array)
        assert ours == compiled or (math.isnan(ours) and math.isnan(compiled)), (lean, steer)
    # No root (the wheel cannot reach the ground): NaN from both, a PitchError from ours.
    assert math.isnan(kernels.pitch(0.0, 0.0, math.nan, free._p_array))
    with pytest.raises(PitchError):
        free.pitch(0.0, 0.0, guess=math.nan)


def test_linearizing_imports_no_numba():
    code = ('import sys\n'
            'from bike_lean_ros.core import paths\n'
            'from bike_lean_ros.model import linear\n'
            'from bike_lean_ros.model.bicycle import Bicycle\n'
            'from bike_lean_ros.model.parameters import BicycleParameters\n'
            "model = Bicycle(BicycleParameters.from_yaml(paths.config_file('bicycle.yaml')))\n"
            'linear.linearize(model, 5.0)\n'
            "print('numba' in sys.modules)\n")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'False'
