"""``--through-graph K``: K sampled trials flown again through the node graph, each in its own
ROS domain, and checked against their in-process (batched) result.

A trial's factors are written as scenario overrides (:func:`quad_sitl.campaign.trials.
trial_overrides`) over its cell's scenario file: the graph's four processes read that file as
they read any scenario (``RunOptions.scenario_overrides``, ``quad_sitl.launch.specs.
derived_scenario``). The graph's trace gives the kept metrics by the campaign's own function
(:func:`quad_sitl.campaign.trials.trial_metrics`), and each must equal the campaign's row to
``RTOL`` (the graph equals the in-process run to ~1e-12 relative; a batch member equals its
single run to the bit). Trials whose factors a scenario file cannot say (``thrust_scale``, the
initial state) are refused before anything flies.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from quad_sitl.campaign import trials as trials_mod
from quad_sitl.campaign.spec import SpecError

RTOL = 1e-9  #: relative tolerance of a kept metric, graph against in-process
ATOL = 1e-12  #: absolute floor (metrics that are 0)


def check_expressible(spec, k: int) -> None:
    """Refuse ``--through-graph K`` before the campaign flies: K a positive integer, every
    cell's factors sayable in a scenario file (SpecError, one line)."""
    if k < 1:
        raise SpecError([f"--through-graph: {k} is not a positive integer"])
    bad = sorted({n for c in trials_mod.cells(spec) for n, _ in c.factors
                  if n in trials_mod.NOT_IN_SCENARIO})
    if bad:
        raise SpecError([f"--through-graph: the factors {', '.join(bad)} cannot be written in a "
                         "scenario file (the graph's vehicle takes no initial state nor thrust "
                         "scale); drop them from the spec or fly without --through-graph"])


def pick(df, k: int, seed: int) -> list[int]:
    """K distinct row indices of the results, drawn with ``default_rng(seed)`` (reproducible)."""
    rng = np.random.default_rng(seed)
    n = len(df)
    return sorted(int(i) for i in rng.choice(n, size=min(k, n), replace=False))


def _graph_metrics(data: dict, sc) -> dict:
    """The campaign's metrics of one graph trace (its channels made (T, 1) batches)."""
    d = {k: (np.asarray(v, dtype=float) if k == "t_s" else np.asarray(v, dtype=float)[:, None])
         for k, v in data.items()}
    with np.errstate(all="ignore"):
        res = trials_mod.trial_metrics(SimpleNamespace(data=d), sc, 1)
    return {k: v[0] for k, v in res.items()}


def _close(a, b) -> bool:
    if isinstance(a, (bool, np.bool_)) or isinstance(b, (bool, np.bool_)):
        return bool(a) == bool(b)
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= ATOL + RTOL * max(abs(a), abs(b))


def compared(row: dict, metrics: dict) -> list[str]:
    """The kept columns of a campaign ``row`` that the graph's ``metrics`` also have."""
    return [k for k in row if k in metrics and not k.endswith("_t_s")]


def compare_row(row: dict, metrics: dict, ok: bool) -> list[str]:
    """The kept columns of the campaign's ``row`` that the graph's ``metrics`` (and success
    ``ok``) do not match: ``["max_error_m 0.0123 != 0.0124", ...]``."""
    bad = []
    if bool(row["success"]) != ok:
        bad.append(f"success {bool(row['success'])} != {ok}")
    for k in compared(row, metrics):
        if not _close(row[k], metrics[k]):
            bad.append(f"{k} {row[k]!r} != {metrics[k]!r}")
    return bad


def fly_one(spec, cell, seed: int, row: dict, workdir: Path, runner_fn=None):
    """Fly trial (cell, seed) through the graph in a private domain; (mismatches, note): the
    mismatching columns (empty: equal) and what was compared, or ``None`` and why the graph
    failed."""
    from quad_common import scenario_file
    from quad_sitl import scenario as scenario_mod
    from quad_sitl.testing import private_domain_id, release_domain_id, run_scenario

    over = trials_mod.trial_overrides(spec, cell, seed)
    _, base_path = scenario_file.load_mapping(cell.scenario, over)
    sc = scenario_mod.load(str(base_path), over)
    domain = private_domain_id()
    try:
        res = (runner_fn or run_scenario)(str(base_path), domain_id=domain,
                                          workdir=str(workdir), scenario_overrides=over)
    finally:
        release_domain_id(domain)
    if res.exit_code != 0 or not res.data:
        return None, f"the graph failed (exit {res.exit_code}: {res.reason})"
    m = _graph_metrics(res.data, sc)
    ok = bool(trials_mod.success({k: np.asarray([v]) for k, v in m.items()}, spec.success,
                                 cell.delay_failure_m)[0])
    cols = compared(row, m)
    rel = [abs(float(row[k]) - float(m[k])) / max(abs(float(row[k])), abs(float(m[k])), ATOL)
           for k in cols if np.isfinite(float(row[k])) and np.isfinite(float(m[k]))]
    return compare_row(row, m, ok), (f"success and {len(cols)} metrics, max relative "
                                     f"difference {max(rel, default=0.0):.1e}")


def through_graph(spec, df, k: int, out: Path, stream) -> bool:
    """Re-fly K sampled trials of the results ``df`` through the graph; one verdict line per
    trial on ``stream``; True when every one equals its in-process row."""
    by_key = {c.key: c for c in trials_mod.cells(spec)}
    rows = df.to_dict("records")
    all_ok = True
    for i in pick(df, k, spec.seed):
        row = rows[i]
        cell, seed = by_key[row["cell"]], int(row["seed"])
        name = trials_mod.trace_name(cell.key, seed)[:-4]
        wd = Path(out) / "through_graph" / name
        wd.mkdir(parents=True, exist_ok=True)
        bad, reason = fly_one(spec, cell, seed, row, wd)
        if bad is None:
            all_ok = False
            stream.write(f"through-graph: {cell.key} seed {seed}: FAIL: {reason}\n")
        elif bad:
            all_ok = False
            stream.write(f"through-graph: {cell.key} seed {seed}: MISMATCH: "
                         f"{'; '.join(bad[:4])}{' ...' if len(bad) > 4 else ''}\n")
        else:
            stream.write(f"through-graph: {cell.key} seed {seed}: equal ({reason}, "
                         f"rtol {RTOL:g})\n")
        stream.flush()
    return all_ok
