"""ament_pep257 passes on the package, its tests and setup.py."""

from pathlib import Path

from ament_pep257.main import main
import pytest

ROOT = Path(__file__).resolve().parents[1]
# Explicit paths, so that .venv and build/ are never linted.
PATHS = [str(ROOT / p) for p in ('bike_lean_ros', 'examples', 'test', 'setup.py')]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257_reports_no_docstring_errors_in_package_tests_and_setup_py(monkeypatch):
    monkeypatch.chdir(ROOT)
    rc = main(argv=PATHS)
    assert rc == 0, 'Found code style errors / warnings'
