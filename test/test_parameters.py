"""Bad parameter files give one clear error naming the file and the key, and exit 2."""

import subprocess
import sys

from bike_lean_ros.model.parameters import BicycleParameters, ParameterError
from conftest import BICYCLE_YAML
import pytest
import yaml


def _values():
    data = yaml.safe_load(BICYCLE_YAML.read_text())
    return dict(data['/**']['ros__parameters'])


def _write(tmp_path, values, ros_form=True):
    path = tmp_path / 'bicycle.yaml'
    data = {'/**': {'ros__parameters': values}} if ros_form else values
    path.write_text(yaml.safe_dump(data))
    return path


CASES = [
    # (change to the paper's values, key named in the error, words in the error)
    (lambda v: v.pop('mBR'), 'mBR', 'missing'),
    (lambda v: v.update(mBX=1.0), 'mBX', 'unknown'),
    (lambda v: v.update(rR='big'), 'rR', 'expected a number'),
    (lambda v: v.update(rR=True), 'rR', 'expected a number'),
    (lambda v: v.update(mF=float('nan')), 'mF', 'finite'),
    (lambda v: v.update(mH=0.0), 'mH', 'positive'),
    (lambda v: v.update(rF=-0.35), 'rF', 'positive'),
    (lambda v: v.update(IBFxz=5.0), 'IBFxx/IBFyy/IBFzz/IBFxz', 'positive definite'),
    (lambda v: v.update(IHyy=-0.06), 'IHxx/IHyy/IHzz/IHxz', 'positive definite'),
    (lambda v: v.update(IFyy=0.5), 'IFxx/IFyy', 'triangle inequality'),
    (lambda v: v.update(IBRzz=20.0), 'IBRxx/IBRyy/IBRzz/IBRxz', 'triangle inequality'),
    (lambda v: v.update(hR=1.2), 'hR', "rider's mass centre"),
    (lambda v: v.update(hR=-0.1), 'hR', 'positive'),
    (lambda v: v.update(lam=2.0), 'lam', 'steer axis'),
]


@pytest.mark.parametrize('change, key, words', CASES)
def test_invalid_parameter_is_rejected_naming_file_and_key(tmp_path, change, key, words):
    values = _values()
    change(values)
    path = _write(tmp_path, values)
    with pytest.raises(ParameterError) as error:
        BicycleParameters.from_yaml(path)
    message = str(error.value)
    assert message.startswith(f'{path}: {key}:')
    assert words in message


def test_paper_parameters_load_in_plain_and_ros_params_form(tmp_path):
    values = _values()
    plain = BicycleParameters.from_yaml(_write(tmp_path, values, ros_form=False))
    assert plain.values == BicycleParameters.from_yaml(BICYCLE_YAML).values


@pytest.mark.parametrize('text, words', [
    ('a: [1, 2\n', 'not valid YAML'),
    ('- 1\n- 2\n', 'mapping'),
])
def test_malformed_yaml_is_rejected(tmp_path, text, words):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ParameterError, match=words):
        BicycleParameters.from_yaml(path)


def test_missing_file_is_rejected(tmp_path):
    with pytest.raises(ParameterError, match='cannot read'):
        BicycleParameters.from_yaml(tmp_path / 'none.yaml')


def test_cli_exits_2_without_traceback_on_a_bad_parameter_file(tmp_path):
    values = _values()
    values['mR'] = -2.0
    path = _write(tmp_path, values)
    result = subprocess.run([sys.executable, '-m', 'bike_lean_ros', 'linearize',
                             '--params', str(path), '--speed', '5'],
                            capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stdout == ''
    assert 'Traceback' not in result.stderr
    assert result.stderr.strip() == (f'bike-lean: error: {path}: mR: must be positive, '
                                     'got -2.0')
