"""The suite's own rules (test/conftest.py): with CI=true a skip is a failure, unless the test is
marked ``may_skip_in_ci``; locally a skip stays a skip."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

PROBE = '''
import pytest

def test_needs_a_tool():
    pytest.skip("the tool is not installed")

@pytest.mark.may_skip_in_ci("the CI machine has no GPU")
def test_needs_a_gpu():
    pytest.skip("no GPU")

def test_runs():
    pass
'''


def _run(tmp_path, ci):
    shutil.copy(HERE / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "test_probe.py").write_text(PROBE)
    (tmp_path / "pytest.ini").write_text("[pytest]\nmarkers =\n    may_skip_in_ci: allowed\n")
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "PYTEST_ADDOPTS")}
    if ci:
        env["CI"] = "true"
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:randomly",
                           "-p", "no:cacheprovider", "-rs", str(tmp_path)], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=120)


def test_in_ci_a_skip_is_a_failure(tmp_path):
    r = _run(tmp_path, ci=True)
    assert r.returncode == 1, r.stdout
    assert "1 failed, 1 passed, 1 skipped" in r.stdout, r.stdout
    assert "test_needs_a_tool skipped with CI=true: Skipped: the tool is not installed" in r.stdout


def test_locally_a_skip_stays_a_skip(tmp_path):
    r = _run(tmp_path, ci=False)
    assert r.returncode == 0 and "1 passed, 2 skipped" in r.stdout, r.stdout
