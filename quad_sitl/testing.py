"""launch_testing-style helpers for pytest: bring a graph up in a private ROS domain, wait for
topics with timeouts, and after shutdown assert every exit code.

launch_testing / launch_pytest are not installable here; this module gives the same shape with
the launcher's own API, and works the same on a full ROS install. For pytest, the package's
plugin (quad_sitl.pytest_plugin: the ``launch_graph`` fixtures, registered by installing the
package; docs/testing.md) is built on it. Use it in your own tests::

    from quad_sitl.testing import launched_graph, run_scenario

    def test_my_vehicle_hovers():
        with launched_graph("hover", duration_s=10) as g:      # processes are up
            assert g.wait_until(lambda: g.monitor.clock_ns >= 5e9, timeout_s=60)
            odom = g.monitor.decoded(g.topic("odom"))
            assert odom[-1][1].header.frame_id == "world"
        assert g.exit_codes and set(g.exit_codes.values()) == {0}   # after shutdown

    def test_my_gains():
        res = run_scenario("paper", duration_s=40)             # start, fly, stop
        assert res.exit_code == 0
        assert res.results["steady_state"]["max_abs_error_m"]["x"] < 0.01

The vehicle is ``vehicle=`` (``"sim"``, ``"mujoco"``, a registered entry point or an
executable, as ``quad-sitl run --vehicle``): ``run_scenario("paper", vehicle="mujoco")``.

A bridge to your own vehicle gets the conformance check of the vehicle-bridge contract in its CI
with the ``vehicle_check`` fixture (import it into your conftest.py)::

    from quad_sitl.testing import vehicle_check  # noqa: F401 - a pytest fixture

    def test_my_bridge_conforms(vehicle_check):
        report = vehicle_check("my_bridge")      # started alone, checked, stopped
        assert report.passed, report.format()

Every graph gets its own ROS_DOMAIN_ID (:func:`private_domain_id`) and discovery stays on
localhost, so that two test runs never hear each other; every process is ended by its PID.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from quad_common.ros import interface
from quad_sitl import vehicle_check as vc
from quad_sitl.launch import domains
from quad_sitl.launch.run import GraphDied, Runner, RunOptions, RunResult  # noqa: F401

_claimed: list = []  # domains.Claim: one per domain id this process holds
_MAX_HELD = 16  # a test process has a few graphs up at once; 6 such processes fit in 101


def private_domain_id() -> int:
    """A ROS domain id in 1..101 that no other process on this machine holds
    (quad_sitl.launch.domains: an ``flock`` on ``$TMPDIR/quad_control-domains/<id>.lock``).

    Each call claims a fresh id; the lock lives as long as this process (the kernel drops it
    when the process ends, however it ends) or until :func:`release_domain_id`, so concurrent
    test runs, and the graphs ``quad-sitl run`` starts meanwhile, never share a domain.
    """
    if len(_claimed) >= _MAX_HELD:  # long sessions: give back the oldest (its graph is gone)
        _claimed.pop(0).release()
    c = domains.claim()
    _claimed.append(c)
    return c.domain


def release_domain_id(domain: int):
    """Give back a domain id claimed by :func:`private_domain_id` (its lock is dropped)."""
    for i, c in enumerate(_claimed):
        if c.domain == domain:
            c.release()
            del _claimed[i]
            return


def domain_held(domain: int) -> bool:
    """Whether this process still holds the lock of ``domain`` (:func:`private_domain_id`)."""
    return any(c.domain == domain for c in _claimed)


def child_pids(pid: int) -> list:
    """The pids of the direct children of process ``pid`` (every thread's, from /proc)."""
    out = []
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            out += [int(c) for c in Path(f"/proc/{pid}/task/{task}/children").read_text().split()]
        except OSError:
            pass
    return out


class LaunchedGraph(Runner):
    """A :class:`Runner` that exposes its pieces while the graph is up."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        #: the exit code of every process once the graph has stopped (None before)
        self.exit_codes: dict | None = None

    def topic(self, name: str) -> str:
        return interface.resolve(self.namespace, name)

    def __exit__(self, *exc):
        super().__exit__(*exc)
        self.exit_codes = dict(self.graph.exit_codes)


@contextlib.contextmanager
def launched_graph(scenario="paper", *, duration_s=None, namespace="/quad", mode="lockstep",
                   domain_id=None, **kw):
    """Context manager: the four nodes + a listener, up; stopped (by PID) on exit.

    The listener takes every topic of the contract, the 500 Hz ones too (``listen_all=True``;
    pass ``listen_all=False`` for the launcher's faster results-only listener)."""
    kw.setdefault("listen_all", True)
    g = _runner(LaunchedGraph, scenario, namespace, mode, duration_s, domain_id, kw)
    with g:
        yield g


def run_scenario(scenario="paper", *, duration_s=None, namespace="/quad", mode="lockstep",
                 domain_id=None, **kw) -> RunResult:
    """Fly a scenario through the graph to its end and return the :class:`RunResult`.

    As ``quad-sitl run``, the listener leaves out odom and wrench_cmd (the results come from
    ``ground_truth/odom`` and ``wrench_applied``); pass ``listen_all=True`` to keep them."""
    return _runner(Runner, scenario, namespace, mode, duration_s, domain_id, kw).run()


def _runner(cls, scenario, namespace, mode, duration_s, domain_id, kw: dict):
    """A ``cls`` (:class:`Runner`) of a test graph in a private domain unless one is given;
    ``kw``: :class:`RunOptions` fields, ``progress`` and ``sink``."""
    kw = dict(kw)
    kw.setdefault("keep_messages", True)  # a test reads what the graph published, realtime too
    hooks = {k: kw.pop(k) for k in ("progress", "sink") if k in kw}
    opts = RunOptions(namespace=namespace, mode=mode, duration_s=duration_s,
                      domain_id=private_domain_id() if domain_id is None else domain_id, **kw)
    return cls(scenario, opts, **hooks)


def check_vehicle(vehicle="sim", scenario="check", *, namespace="/quad", mode="lockstep",
                  env=None, timeout_s=120.0):
    """Start ``vehicle`` alone in a private domain, run ``check-vehicle`` against it, stop it;
    returns the :class:`quad_sitl.vehicle_check.Report` (``.passed``, ``.item(name)``,
    ``.format()``). ``env`` adds environment variables for the vehicle process."""
    g = vc.vehicle_alone_graph(vehicle, scenario, namespace=namespace,
                               domain_id=private_domain_id(), mode=mode, env=env)
    with g:
        rep = vc.check(g.namespace, domain_id=g.domain_id, scenario=scenario,
                       timeout_s=timeout_s, label=f"vehicle {vehicle}, {mode}")
        dead = g.dead()
        if dead:
            p, rc = dead[0]
            rep.add("vehicle process alive", False, f"exited with code {rc}:\n{p.tail()}")
    return rep


try:
    import pytest as _pytest
except ImportError:  # pragma: no cover - only the fixture needs pytest
    _pytest = None

if _pytest is not None:
    @_pytest.fixture
    def vehicle_check():
        """A pytest fixture: ``vehicle_check(vehicle, scenario="check", mode=..., env=...)``
        runs :func:`check_vehicle` (each call a vehicle started and stopped by PID)."""
        return check_vehicle
