"""Gain sweeps: a grid of ASMC/ADRC parameters flown as one vectorised (batched) simulation.

Grid keys name a Params field, ``asmc.gamma2`` or ``adrc.omega_c_rad_s``; for a vector field the
value applies to every component unless components are named: ``asmc.lambda_[0,1]`` (x and y)
(the grammar of quad_sitl.overrides).
"""

from __future__ import annotations

import itertools

import numpy as np

from quad_sitl import metrics, sim
from quad_sitl.overrides import apply_column

DEFAULT_GRID = (
    ("asmc.lambda_[0,1]", (1.0, 2.0, 3.0, 4.0)),
    ("asmc.k[0,1]", (2.0, 4.0, 6.0, 8.0)),
    ("asmc.gamma1", (2.0, 5.0, 10.0, 20.0)),
    ("asmc.gamma2", (0.25, 0.5, 1.0, 2.0)),
)


def run_grid(scenario, grid, duration_s=None, progress=None):
    """Fly every combination of ``grid`` [(key, values), ...] at once; return (combos, results)."""
    keys = [k for k, _ in grid]
    combos = list(itertools.product(*[v for _, v in grid]))
    n = len(combos)
    cols = np.asarray(combos, dtype=float).reshape(n, len(keys))
    params = {"asmc": scenario.asmc, "adrc": scenario.adrc}
    for j, key in enumerate(keys):
        apply_column(params, key, cols[:, j].copy())
    tr = sim.run(scenario, position_params=params["asmc"], attitude_params=params["adrc"],
                 batch=n,
                 duration_s=duration_s, progress=progress)
    res = metrics.compute_for(tr.data, [e.t_s for e in scenario.events], scenario.metrics)
    return keys, combos, res, tr


def ranked_rows(keys, combos, res):
    ss = res["steady_state"]
    rows = []
    for i, combo in enumerate(combos):
        ex, ey, ez = (ss["max_abs_error_m"][a][i] for a in "xyz")
        att = ss["max_attitude_error_deg"][i]
        worst = max(ex, ey, ez)
        if not np.isfinite(worst):
            worst = float("inf")
        rows.append((worst, att, ex, ey, ez, combo))
    rows.sort(key=lambda r: (r[0], r[1]))
    return rows


def format_ranked(keys, rows, top=15):
    head = "".join(f"{k:>20s}" for k in keys)
    lines = [f"{'rank':>4s}{head}{'X max':>10s}{'Y max':>10s}{'Z max':>10s}{'att deg':>9s}"]
    for r, (_worst, att, ex, ey, ez, combo) in enumerate(rows[:top], 1):
        vals = "".join(f"{v:>20g}" for v in combo)
        lines.append(f"{r:>4d}{vals}{ex:>10.4f}{ey:>10.4f}{ez:>10.4f}{att:>9.3f}")
    return "\n".join(lines)
