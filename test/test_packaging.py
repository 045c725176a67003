"""``pip install`` works outside the Makefile: the wheel in an empty venv runs sim, report, run.

The wheel is built from this checkout and installed into a new venv (no system site packages,
no PYTHONPATH, no editable install) from the wheel and the package registry alone -- pip's own
configuration and cache apply, which is what makes a second run quick. Then, from a temporary
working directory outside the repository, so that config/ must come from the installed
``share/quad_control/config``: ``quad-sitl sim --duration 2``, ``quad-sitl report`` of the
reference bag, a 2 s ``quad-sitl run`` in its own ROS_DOMAIN_ID, a worked example of
docs/testing.md with the wheel's pytest plugin, and the one-line error of the missing ``mujoco``
extra.

Marked ``graph`` (it starts the node graph, and installing takes minutes without a pip cache).
Skipped only when there is neither a network nor a pip cache to install from.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from quad_sitl.testing import private_domain_id

REPO = Path(__file__).resolve().parents[1]
REF = REPO / "bags" / "reference" / "paper-35s"


def _network() -> bool:
    try:
        socket.create_connection(("pypi.org", 443), timeout=5).close()
        return True
    except OSError:
        return False


def _pip_cache() -> bool:
    r = subprocess.run([sys.executable, "-m", "pip", "cache", "dir"], capture_output=True,
                       text=True)
    d = Path(r.stdout.strip()) if r.returncode == 0 else None
    return bool(d and d.is_dir() and any(p.is_file() for p in d.rglob("*")))


def _clean_env(**extra):
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "AMENT_PREFIX_PATH", "PYTHONHOME")}
    env.update(extra)
    return env


def _run(cmd, cwd, env, timeout):
    r = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                       timeout=timeout)
    return r


@pytest.mark.graph
@pytest.mark.timeout(1800)  # builds and installs a venv: 9 min at load 16 on 2 cores
def test_wheel_in_an_empty_venv_runs_sim_report_and_run(tmp_path):
    if not _network() and not _pip_cache():
        pytest.skip("no network and no pip cache: nothing to install the dependencies from")
    env = _clean_env()
    wheels = tmp_path / "wheels"
    src = tmp_path / "src"  # a copy without the build leftovers of the working tree
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "*.egg-info", "__pycache__", "out", "bags", ".pytest_cache"))
    r = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", wheels, src], tmp_path,
             env, 600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    (wheel,) = wheels.glob("quad_control-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", venv], check=True)
    pip = venv / "bin" / "pip"
    r = _run([pip, "install", wheel], tmp_path, env, 1500)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    sitl = venv / "bin" / "quad-sitl"
    assert sitl.is_file(), sorted(p.name for p in (venv / "bin").iterdir())
    work = tmp_path / "work"  # outside the repository
    work.mkdir()
    py = venv / "bin" / "python"
    r = _run([py, "-c", "import quad_sitl, quad_common.scenario_file as f; "
              "print(quad_sitl.__file__); print(f.config_dir())"], work, env, 60)
    assert r.returncode == 0, r.stderr
    assert str(REPO) not in r.stdout and str(venv) in r.stdout, r.stdout

    r = _run([sitl, "sim", "--duration", "2", "--quiet"], work, env, 300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "X error" in r.stdout

    r = _run([sitl, "report", REF, "--out", work / "report"], work, env, 600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "report: 3500 outer ticks (0 incomplete)" in r.stdout, r.stdout
    for f in ("results.txt", "results.json", "recording.json", "overview.png", "path_3d.png"):
        assert (work / "report" / f).is_file(), f

    domain = private_domain_id()
    r = _run([sitl, "run", "--duration", "2", "--quiet", "--domain-id", domain,
              "--json", work / "run.json"], work, _clean_env(ROS_DOMAIN_ID=str(domain)), 600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert (work / "run.json").is_file()

    # the pytest plugin comes with the package (its pytest11 entry point): a worked example of
    # docs/testing.md, alone in a folder outside the repository, runs with the wheel's fixtures
    r = _run([pip, "install", "pytest"], tmp_path, env, 600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    user = work / "user_tests"
    user.mkdir()
    shutil.copy(REPO / "docs" / "examples" / "test_gains.py", user)
    r = _run([py, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir", user,
              "test_gains.py"], user, _clean_env(), 600)
    assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout[-3000:] + r.stderr[-3000:]

    if subprocess.run([py, "-c", "import mujoco"], capture_output=True).returncode != 0:
        r = _run([sitl, "run", "--vehicle", "mujoco", "--duration", "1"], work, env, 120)
        assert r.returncode == 2, r.stdout + r.stderr
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and "pip install 'quad_control[mujoco]'" in lines[0], r.stderr
        assert "Traceback" not in r.stderr
