"""quad_sitl.launch.sched.cpu_plan: which CPUs a lockstep graph's processes get (no ROS)."""

import os
import threading

import pytest

from quad_sitl.launch import sched

CPUS = sorted(os.sched_getaffinity(0))
many = pytest.mark.skipif(len(CPUS) < 2, reason="needs 2 CPUs or more")


def test_off_realtime_and_a_bad_value_give_no_plan(monkeypatch, capfd):
    monkeypatch.setenv("QUAD_CPU_PIN", "off")
    assert sched.cpu_plan("lockstep") is None
    monkeypatch.setenv("QUAD_CPU_PIN", "auto")
    assert sched.cpu_plan("realtime") is None
    monkeypatch.setenv("QUAD_CPU_PIN", "9999")
    assert sched.cpu_plan("lockstep") is None
    assert "QUAD_CPU_PIN='9999' is not one of the CPUs" in capfd.readouterr().err


@many
def test_an_explicit_cpu_is_taken(monkeypatch):
    monkeypatch.setenv("QUAD_CPU_PIN", str(CPUS[0]))
    plan = sched.cpu_plan("lockstep")
    assert plan.critical == CPUS[0] and plan.others == frozenset(CPUS[1:])
    assert plan.cpus_for("quad_sim_node") == {CPUS[0]}
    assert plan.cpus_for("adrc_attitude_node") == plan.cpus_for("asmc_position_node")
    assert plan.cpus_for("trajectory_node") == set(CPUS[1:])


@many
def test_concurrent_graphs_claim_different_cpus_and_give_them_back(monkeypatch, tmp_path):
    monkeypatch.setenv("QUAD_CPU_PIN", "auto")
    monkeypatch.setattr(sched, "_CPU_LOCK_DIR", str(tmp_path))
    plans = [sched.cpu_plan("lockstep") for _ in CPUS]
    assert sorted(p.critical for p in plans) == CPUS  # one each, the last CPU first
    assert plans[0].critical == CPUS[-1]
    extra = sched.cpu_plan("lockstep")  # more graphs than CPUs: shares one, claims none
    assert extra.critical in CPUS and extra.fd is None
    plans[0].release()
    again = sched.cpu_plan("lockstep")
    assert again.critical == CPUS[-1] and again.fd is not None
    for p in plans[1:] + [again]:
        p.release()


@many
def test_a_plan_without_claim_takes_no_cpu(monkeypatch, tmp_path):
    """Graph.will_pin asks this way: it used to claim a CPU and give it back, which a graph
    starting at the same moment could see as taken."""
    monkeypatch.setenv("QUAD_CPU_PIN", "auto")
    monkeypatch.setattr(sched, "_CPU_LOCK_DIR", str(tmp_path))
    probe = sched.cpu_plan("lockstep", claim=False)
    assert probe is not None and probe.fd is None
    real = sched.cpu_plan("lockstep")  # the last CPU is still free
    assert real.critical == CPUS[-1] and real.fd is not None
    real.release()
    monkeypatch.setenv("QUAD_CPU_PIN", "off")
    assert sched.cpu_plan("lockstep", claim=False) is None


def test_pin_threads_and_restore(monkeypatch):
    before = os.sched_getaffinity(0), os.sched_getscheduler(0)
    saved = sched.pin_threads({CPUS[0]}, os.SCHED_BATCH)
    try:
        assert os.sched_getaffinity(0) == {CPUS[0]}
        assert os.sched_getscheduler(0) == os.SCHED_BATCH
    finally:
        sched.restore_pinned(saved)
    assert (os.sched_getaffinity(0), os.sched_getscheduler(0)) == before


def _in_a_thread_started_during(change, restore):
    """Start a thread while ``change()`` is in force, restore, and return that thread's
    affinity and policy after the restore (the thread still alive)."""
    seen, go, done = [], threading.Event(), threading.Event()

    def body():
        seen.append(threading.get_native_id())
        go.set()
        done.wait(30)

    saved = change()
    t = threading.Thread(target=body)
    t.start()
    go.wait(30)
    try:
        restore(saved)
        return os.sched_getaffinity(seen[0]), os.sched_getscheduler(seen[0])
    finally:
        done.set()
        t.join()


def test_a_thread_started_while_pinned_is_restored_too():
    """A thread born while the launcher is pinned inherits the pin; a thread that outlives the
    graph (a DDS thread of a context the process keeps) must not keep it."""
    before = os.sched_getaffinity(0), os.sched_getscheduler(0)
    got = _in_a_thread_started_during(lambda: sched.pin_threads({CPUS[0]}, os.SCHED_BATCH),
                                      sched.restore_pinned)
    assert got == before


def test_a_thread_started_while_promoted_is_restored_too():
    before = os.sched_getscheduler(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, before, os.sched_param(0))
    except PermissionError:
        pytest.skip("SCHED_FIFO is not permitted here")
    got = _in_a_thread_started_during(lambda: sched.promote_threads(10), sched.restore_threads)
    assert got[1] == before


def test_pin_policy_default_switch_and_a_bad_value(monkeypatch, capfd):
    monkeypatch.delenv("QUAD_PIN_SCHED", raising=False)
    assert sched.pin_policy() == os.SCHED_BATCH
    monkeypatch.setenv("QUAD_PIN_SCHED", "other")
    assert sched.pin_policy() == os.SCHED_OTHER
    monkeypatch.setenv("QUAD_PIN_SCHED", "fifo")
    assert sched.pin_policy() == os.SCHED_BATCH
    assert "QUAD_PIN_SCHED='fifo' is not one of batch, other" in capfd.readouterr().err
