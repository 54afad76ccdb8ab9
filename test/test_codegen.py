"""The committed generated module is exactly what the generator writes from the derivation."""

import os
import subprocess
import sys

from conftest import ROOT


def test_generator_reproduces_the_committed_module(tmp_path, request):
    committed = ROOT / 'bike_lean_ros' / 'model' / '_generated_eom.py'
    if os.environ.get('PYTHONHASHSEED') == '0':     # scripts/test: as the generator runs
        from bike_lean_ros.codegen import generate_eom
        text = generate_eom.generate(request.getfixturevalue('derivation'))
    else:     # sympy's printing order may follow the hash seed: the generator fixes it
        output = tmp_path / '_generated_eom.py'
        subprocess.run([sys.executable, '-m', 'bike_lean_ros.codegen.generate_eom',
                        '--output', str(output)], check=True, cwd=ROOT,
                       env=dict(os.environ, PYTHONHASHSEED='0'), capture_output=True)
        text = output.read_text()
    assert text == committed.read_text()


def test_generated_module_is_marked_generated():
    text = (ROOT / 'bike_lean_ros' / 'model' / '_generated_eom.py').read_text()
    assert text.startswith('# GENERATED FILE: DO NOT EDIT.')
    assert 'python -m bike_lean_ros.codegen.generate_eom' in text.splitlines()[1]
