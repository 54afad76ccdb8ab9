"""ament_flake8 passes on the package, its tests and setup.py."""

from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

ROOT = Path(__file__).resolve().parents[1]
# Explicit paths, so that .venv and build/ are never linted.
PATHS = [str(ROOT / p) for p in ('bike_lean_ros', 'examples', 'test', 'setup.py')]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8_reports_no_errors_in_package_tests_and_setup_py(monkeypatch):
    monkeypatch.chdir(ROOT)
    # ament_flake8 uses its own configuration file (max-line-length 99),
    # not the [flake8] section of setup.cfg.
    rc, errors = main_with_errors(argv=PATHS)
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)
