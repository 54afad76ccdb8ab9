"""
Every bicycle ridden (analysis/bicycle_table.py).

The committed table is the command's; a bicycle the gains cannot hold is one line, exit 3.
"""

from bike_lean_ros.analysis import bicycle_table
from bike_lean_ros.control import config
from bike_lean_ros.core import paths
from cli_util import run_in_process
from conftest import ROOT
import pytest

TABLE = ROOT / 'docs' / 'figures' / bicycle_table.TABLE


@pytest.mark.parametrize('name', ['benchmark', 'yellow', 'fisher'])
def test_the_committed_table_rows_are_what_the_command_computes(name):
    settings = config.load(paths.config_file('controller.yaml'))
    row = bicycle_table.markdown_row(bicycle_table.ride(name, settings))
    assert row in TABLE.read_text().splitlines()


def test_the_benchmarks_row_is_the_papers_run():
    """The Benchmark with its own rider: the README's run (RMS 0.0776, peaks 20.1, 20.0)."""
    row = bicycle_table.ride('benchmark')
    assert row['rider'].startswith('its own') and not row['fell']
    assert row['weave'] == pytest.approx(4.292382536, abs=1e-9)
    assert row['rms_yaw_rate_error'] == pytest.approx(0.0776, abs=5e-5)
    assert row['peak_torques'][0] == pytest.approx(20.118, abs=5e-4)


def test_a_bicycle_the_gains_cannot_hold_is_one_line_and_exit_3(tmp_path):
    slow = tmp_path / 'slow.yaml'
    text = (ROOT / 'config' / 'controller.yaml').read_text()
    slow.write_text(text.replace('speed_range: [1.0, 12.0]', 'speed_range: [1.0, 3.0]'))
    assert slow.read_text() != text
    result = run_in_process(['simulate', '--bicycle', 'browser', '--rider', 'jason',
                             '--controller', 'lqr', '--controller-config', slow])
    assert result.returncode == 3
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and 'the gains cannot hold this bicycle' in lines[0], lines
    assert result.stdout == ''
