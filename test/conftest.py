import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)


# -- CI: a skip is a failure ---------------------------------------------------------------------
# CI (CI=true) is a fresh machine where we are root and can install what a test needs; a test that
# skips there hides what CI is for (issue: "nothing that matters skips silently in CI"). Locally a
# skip stays a skip (a laptop without ip/iptables, say). A test that may skip on the CI machine
# too says so with @pytest.mark.may_skip_in_ci("why").
def _ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def _skip_reason(rep) -> str:
    lr = rep.longrepr
    return lr[2] if isinstance(lr, tuple) and len(lr) == 3 else str(lr)


def _fail_the_skip(rep, where):
    rep.outcome = "failed"
    rep.longrepr = (f"{where} skipped with CI=true: {_skip_reason(rep)} -- in CI a skip is a "
                    "failure (test/conftest.py); mark it @pytest.mark.may_skip_in_ci(\"why\") if "
                    "the CI machine cannot run it")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    _shm_record(item, call, rep)
    if rep.skipped and _ci() and not hasattr(rep, "wasxfail") \
            and item.get_closest_marker("may_skip_in_ci") is None:
        _fail_the_skip(rep, item.nodeid)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    rep = outcome.get_result()
    if rep.skipped and _ci():  # a module-level importorskip
        _fail_the_skip(rep, collector.nodeid)


# -- where the time goes: the slowest files ------------------------------------------------------
_FILE_S: dict = {}


def pytest_runtest_logreport(report):
    _note_shm(report)
    f = report.nodeid.split("::", 1)[0]
    _FILE_S[f] = _FILE_S.get(f, 0.0) + float(getattr(report, "duration", 0.0) or 0.0)


def pytest_terminal_summary(terminalreporter):
    _shm_summary(terminalreporter)
    if not _FILE_S:
        return
    total = sum(_FILE_S.values())
    top = sorted(_FILE_S.items(), key=lambda kv: -kv[1])[:10]
    terminalreporter.write_sep("=", f"slowest files (setup + call + teardown; {total:.0f} s "
                                    f"in {len(_FILE_S)} files)")
    for f, s in top:
        terminalreporter.write_line(f"{s:8.1f} s  {100 * s / max(total, 1e-9):5.1f} %  {f}")


# -- nothing left in /dev/shm --------------------------------------------------------------------
# Every test graph ends its processes, and a killed one's Fast DDS files are removed
# (quad_sitl.launch.shm). The whole run is checked here: a Fast DDS file in /dev/shm that no live
# process uses (shm.unused: Fast DDS's own rule) and that was not there when the run started
# fails it, except a port file without its lock (shm.split_orphan_ports), which is removed and
# reported. Only the controller checks (pytest-xdist workers end before it).
_SHM_AT_START: set = set()
_SHM_LEFT: list = []
_SHM_ORPHANS: list = []
# a Fast DDS file name -> the last tests after which it was new: as many as there are workers
# (a test on another worker that ran meanwhile sees the file appear too)
_SHM_NEW_AFTER: dict = {}
_SHM_WORKERS = [1]
_SHM_BEFORE: dict = {}  # in each process: the names before the test that runs


def _shm_names() -> set:
    try:
        return {n for n in os.listdir("/dev/shm") if "fastrtps" in n}
    except OSError:
        return set()


def _controller(config) -> bool:
    return not hasattr(config, "workerinput")


def pytest_sessionstart(session):
    _SHM_WORKERS[0] = max(1, getattr(session.config.option, "numprocesses", None) or 1)
    if _controller(session.config):
        from quad_sitl.launch import shm

        _SHM_AT_START.update(shm.unused())


def pytest_runtest_setup(item):
    _SHM_BEFORE[item.nodeid] = _shm_names()


def _shm_record(item, call, rep):
    """At teardown, the Fast DDS names the test left (cheap: a listing, no /proc)."""
    if call.when == "teardown":
        new = sorted(_shm_names() - _SHM_BEFORE.pop(item.nodeid, set()))
        if new:
            rep.user_properties.append(("shm_new", new))


def _note_shm(report):
    if report.when == "teardown":  # in the controller too, from the workers' reports
        for key, names in getattr(report, "user_properties", ()):
            if key == "shm_new":
                for n in names:  # the last ones: names are reused (ports by number)
                    seen = [t for t in _SHM_NEW_AFTER.get(n, []) if t != report.nodeid]
                    _SHM_NEW_AFTER[n] = (seen + [report.nodeid])[-_SHM_WORKERS[0]:]


@pytest.hookimpl(tryfirst=True)
def pytest_sessionfinish(session, exitstatus):
    if not _controller(session.config):
        return
    import time

    from quad_sitl.launch import shm

    time.sleep(shm.orphan_wait_s())  # a port file just made again is judged once old enough
    orphans, left = shm.split_orphan_ports(sorted(set(shm.unused()) - _SHM_AT_START))
    # a port file without its lock is one a live writer made again for a reader that was gone
    # (no process's leftover): removed, as `fastdds shm clean` would, and counted
    _SHM_ORPHANS.extend(shm.remove(orphans))
    _SHM_LEFT[:] = left
    if _SHM_LEFT and session.exitstatus == pytest.ExitCode.OK:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def _shm_summary(terminalreporter):
    if not _controller(terminalreporter.config):
        return
    if _SHM_LEFT:
        terminalreporter.write_sep("=", "/dev/shm: FAILED")
        terminalreporter.write_line(
            f"the run left {len(_SHM_LEFT)} Fast DDS file(s) in /dev/shm that no process uses: "
            + ", ".join(_SHM_LEFT[:12]) + (" ..." if len(_SHM_LEFT) > 12 else ""))
        for n in _SHM_LEFT[:12]:
            terminalreporter.write_line(f"  {n}: {_new_after(n)}")
    else:
        terminalreporter.write_line(
            f"/dev/shm: the run left no unused Fast DDS file ({len(_SHM_AT_START)} there "
            "before it)")
    if _SHM_ORPHANS:
        terminalreporter.write_line(
            f"/dev/shm: removed {len(_SHM_ORPHANS)} port file(s) without a lock that live "
            "writers made again for readers that were gone: " + ", ".join(
                f"{n} ({_new_after(n)})" for n in _SHM_ORPHANS))


def _new_after(name) -> str:
    tests = _SHM_NEW_AFTER.get(name)
    if not tests:
        return "not there after any test's teardown (made later)"
    return "new after " + " or ".join(reversed(tests))
