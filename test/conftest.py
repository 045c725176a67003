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
    if rep.skipped and _ci() and not hasattr(rep, "wasxfail") \
            and item.get_closest_marker("may_skip_in_ci") is None:
        _fail_the_skip(rep, item.nodeid)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    rep = outcome.get_result()
    if rep.skipped and _ci():  # a module-level importorskip
        _fail_the_skip(rep, collector.nodeid)
