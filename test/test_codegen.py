"""The committed generated module is exactly what the generator writes from the derivation."""

import os
import subprocess
import sys

from conftest import ROOT


def test_generator_reproduces_the_committed_module(tmp_path):
    output = tmp_path / '_generated_eom.py'
    env = dict(os.environ, PYTHONHASHSEED='0')
    subprocess.run([sys.executable, '-m', 'bike_lean_ros.codegen.generate_eom', '--output',
                    str(output)], check=True, cwd=ROOT, env=env, capture_output=True)
    committed = ROOT / 'bike_lean_ros' / 'model' / '_generated_eom.py'
    assert output.read_text() == committed.read_text()


def test_generated_module_is_marked_generated():
    text = (ROOT / 'bike_lean_ros' / 'model' / '_generated_eom.py').read_text()
    assert text.startswith('# GENERATED FILE: DO NOT EDIT.')
    assert 'python -m bike_lean_ros.codegen.generate_eom' in text.splitlines()[1]
