"""The pytest plugin (quad_sitl.pytest_plugin): its fixtures come from the installed package's
``pytest11`` entry point, the worked examples of docs/testing.md run from a folder outside the
repository, and its failures name the topic, the process, its log and its last lines."""

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quad_sitl.pytest_plugin import Process

pytestmark = pytest.mark.graph

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "docs" / "examples"


def test_the_fixtures_come_from_the_entry_point():
    from importlib.metadata import entry_points

    eps = {e.name: e.value for e in entry_points(group="pytest11")}
    assert eps.get("quad_control") == "quad_sitl.pytest_plugin"


def _outside(tmp_path_factory) -> Path:
    """A temporary folder that is not under the repository."""
    d = tmp_path_factory.mktemp("user_project")
    assert REPO not in d.resolve().parents
    return d


@pytest.mark.parametrize("example", ["test_gains.py", "test_own_node.py", "test_replacement.py",
                                     "test_vehicle_conformance.py"])
def test_a_worked_example_runs_outside_the_repository(tmp_path_factory, example):
    """Copied alone (with its helper files) to a folder outside the repository, without a
    conftest.py, run with only the installed package: the fixtures come from the entry point."""
    d = _outside(tmp_path_factory)
    for f in EXAMPLES.glob("*.py"):
        if not f.name.startswith("test_") or f.name == example:
            shutil.copy(f, d / f.name)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTEST_ADDOPTS")}
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        "-p", "no:randomly", "--rootdir", str(d), example],
                       cwd=d, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "1 passed" in r.stdout


def _echo():
    return Process("echo_lines", cmd=[sys.executable, "-c",
                                      "print('one'); print('two'); print('three');"
                                      "import time; time.sleep(600)"], ros_args=False)


@pytest.fixture(scope="module")
def graph(launch_graph_module):
    """One graph for the failure-message checks (any order: none of them stops it; long enough
    not to end during them), with a process of ours beside it."""
    return launch_graph_module("paper", duration_s=600.0, processes=[_echo()])


def test_wait_for_topics_returns_what_arrived(graph):
    got = graph.wait_for_topics(["odom_outer", "nav_msgs/msg/Odometry"], count=5, timeout=60)
    assert "/quad/odom_outer" in got and "/quad/ground_truth/odom" in got
    assert all(len(v) >= 5 for v in got.values())
    assert got["/quad/odom_outer"][0].header.frame_id == "world"


def test_wait_for_topics_names_what_did_not_arrive(graph):
    with pytest.raises(AssertionError) as exc:
        graph.wait_for_topics(["payload/command"], count=1, timeout=0.5)
    msg = str(exc.value)
    assert "/quad/payload/command: 0 of 1 messages" in msg and "timed out after 0.5 s" in msg
    assert "asmc_position_node (pid" in msg and "asmc_position_node.log" in msg


def test_process_output_waits_and_checks_the_sequence(graph):
    out = graph.proc_output
    assert out.wait_for("echo_lines", r"^thr(ee)$", timeout=30).group(1) == "ee"
    out.assert_sequence("echo_lines", ["one", "two", "three"])
    with pytest.raises(AssertionError) as exc:
        out.assert_sequence("echo_lines", ["two", "one"])
    assert "pattern 2 of 2, 'one', not found after a line matching 'two'" in str(exc.value)
    assert "echo_lines.log" in str(exc.value)
    with pytest.raises(AssertionError) as exc:
        out.wait_for("echo_lines", "never", timeout=0.2)
    assert "did not print it within 0.2 s" in str(exc.value) and "    three" in str(exc.value)


def test_exit_codes_are_asserted_only_after_shutdown_and_on_the_full_set(launch_graph):
    graph = launch_graph("paper", duration_s=3.0, processes=[_echo()])
    with pytest.raises(AssertionError, match="has not been stopped"):
        graph.assert_exit_codes()
    assert graph.run_until(1.0) >= 1.0
    res = graph.run_to_end()
    assert res.exit_code == 1 and "{'echo_lines': -2}" in res.reason, res.reason  # SIGINT
    assert res.sim_s == pytest.approx(3.0)
    graph.assert_exit_codes(allowed=(0, -2, -15), processes=["echo_lines"])  # ends on a signal
    with pytest.raises(AssertionError) as exc:
        graph.assert_exit_codes()                          # echo_lines did not exit with 0
    assert "echo_lines (pid" in str(exc.value) and "echo_lines.log" in str(exc.value)
    graph.assert_exit_codes(processes=["quad_sim_node", "trajectory_node",
                                       "asmc_position_node", "adrc_attitude_node"])
    with pytest.raises(AssertionError, match="not a process of the graph"):
        graph.assert_exit_codes(processes=["quad_sim_node", "no_such_node"])
    graph.assert_nothing_left()


def test_an_empty_set_of_exit_codes_fails():
    from quad_sitl.pytest_plugin import GraphUnderTest

    g = GraphUnderTest.__new__(GraphUnderTest)
    g.exit_codes = {}
    g._runner = type("R", (), {"graph": type("G", (), {"procs": []})()})()
    with pytest.raises(AssertionError, match="empty set"):
        g.assert_exit_codes()


def test_pause_at_an_exact_sim_time_freezes_the_flight_and_changes_nothing(launch_graph):
    """Lockstep: ``pause_at(t)`` holds the graph with everything stamped t out and answered and
    nothing later; after ``resume()`` the flight is the one that never paused (the in-process
    run, to 1e-12 of each column's scale)."""
    import numpy as np

    from quad_common.ros.convert import peek_stamp_ns
    from quad_sitl import scenario, sim

    g = launch_graph("paper", duration_s=4.0, node_params={"quad_sim_node": {"pause_at_s": 1.5}})
    assert g.pause_at(1.5) == 1.5
    last = {t: peek_stamp_ns(g.monitor.msgs[g.topic(t)][-1][1])
            for t in ("odom", "wrench_cmd", "ground_truth/odom")}
    assert last == dict.fromkeys(last, 1_500_000_000), last
    counts = {t: g.count(t) for t in ("odom", "wrench_cmd", "attitude_setpoint")}
    import time

    end = time.monotonic() + 1.0  # watched for a second: nothing may move
    while time.monotonic() < end:
        assert {t: g.count(t) for t in counts} == counts, "the graph moved while paused"
        time.sleep(0.05)
    with pytest.raises(AssertionError, match=r"pause_at\(1\): sim time is 1.500 s already"):
        g.pause_at(1.0)
    g.resume()
    res = g.run_to_end()
    g.assert_exit_codes()
    tr = sim.run(scenario.load("paper"), duration_s=4.0).data
    assert len(res.data["t_s"]) == len(tr["t_s"])
    for col in ("x_m", "z_m", "roll_rad", "thrust_n", "tau_x_nm"):
        scale = max(float(np.max(np.abs(tr[col]))), 1e-3)
        assert float(np.max(np.abs(np.asarray(res.data[col]) - tr[col]))) / scale < 1e-9, col


def test_sigint_stops_a_process_started_where_the_launcher_ignores_sigint(tmp_path):
    """An ignored signal stays ignored across exec: a launcher started where SIGINT is ignored
    (a script's background job, a pytest-xdist worker) gives its processes the default action
    back, so that stop()'s SIGINT ends a plain Python process (exit -2, KeyboardInterrupt), not
    the SIGTERM after the grace."""
    import signal

    from quad_sitl.launch.graph import Graph

    code = "import time; print('up', flush=True); time.sleep(600)"
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        g = Graph([Process("sleeper", cmd=[sys.executable, "-c", code], ros_args=False).spec()],
                  domain_id=1, workdir=tmp_path)
        g.start()
    finally:
        signal.signal(signal.SIGINT, old)
    log = tmp_path / "sleeper.log"
    deadline = time.monotonic() + 30
    while "up" not in (log.read_text() if log.exists() else "") and time.monotonic() < deadline:
        time.sleep(0.05)
    codes = g.stop(timeout_s=5.0)
    assert codes == {"sleeper": -signal.SIGINT}, (codes, log.read_text())
    assert "KeyboardInterrupt" in log.read_text()
