"""The campaign's report: statistics with intervals, figures and a markdown summary.

* success rate per cell with its 95 % Wilson score interval;
* the mean RMS and max steady-state position errors with 95 % percentile-bootstrap intervals
  (2000 resamples, a fixed generator: the report is reproducible), the p95 of the max error;
* per payload event: the mass-estimate error (mean |m_hat - m| once the transient is over), its
  settling time and the excursion (max |e| in the transient window), means over the trials;
* escalations: the success rate at each level (Wilson) and the failure level, the first level
  whose success rate falls below the threshold, with an interval: from the first level whose
  Wilson lower bound is below it (failure plausible) to the first whose upper bound is (failure
  established), ">" when not reached; the delay margin (AdaptiveQuadBench's protocol): per trial
  the last delay before its first failure (flight error above 1 m), its median over the trials
  with a bootstrap interval.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

Z95 = 1.959963984540054
BOOT = 2000


def wilson(k: int, n: int, z: float = Z95):
    """Wilson score interval of k successes in n trials."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    den = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, c - h), min(1.0, c + h))


def bootstrap(x, stat=np.mean, n_boot: int = BOOT, seed: int = 0):
    """(estimate, lo, hi): the 95 % percentile bootstrap interval of ``stat`` (NaNs dropped)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return (float("nan"),) * 3
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, (n_boot, x.size))
    bs = stat(x[idx], axis=1)
    return (float(stat(x)), float(np.percentile(bs, 2.5)), float(np.percentile(bs, 97.5)))


def _ci(t, fmt="{:.4f}"):
    est, lo, hi = t
    if not np.isfinite(est):
        return "n/a"
    return f"{fmt.format(est)} [{fmt.format(lo)}, {fmt.format(hi)}]"


def cell_table(df):
    """One dict per matrix cell."""
    rows = []
    m = df[df["group"] == "matrix"]
    for (ctrl, sc, lv), g in m.groupby(["controller", "scenario", "level"], sort=False):
        n = len(g)
        k = int(g["success"].sum())
        r = {"controller": ctrl, "scenario": sc, "level": lv, "n": n, "success": k,
             "rate": k / n, "wilson": wilson(k, n)}
        for c in ("rms_error_m", "max_error_m"):
            if c in g:
                r[c] = bootstrap(g[c])
        if "max_error_m" in g:
            v = g["max_error_m"].to_numpy(float)
            v = v[np.isfinite(v)]
            r["p95_max_error_m"] = float(np.percentile(v, 95)) if v.size else float("nan")
        evs = []
        j = 0
        while f"ev{j}_t_s" in g:
            e = {"t_s": float(g[f"ev{j}_t_s"].iloc[0])}
            for c in ("excursion_m", "mass_error_kg", "settle_s"):
                col = f"ev{j}_{c}"
                if col in g:
                    e[c] = bootstrap(g[col])
                    if c == "settle_s":
                        e["never"] = int((~np.isfinite(g[col].to_numpy(float))).sum())
            evs.append(e)
            j += 1
        r["events"] = evs
        rows.append(r)
    return rows


def escalation_table(df, spec):
    """Per escalation and controller: levels, success rates, the failure level (and margin)."""
    out = []
    for esc in spec.escalations:
        e = df[df["group"] == esc.name]
        for ctrl in spec.controllers:
            g = e[e["controller"] == ctrl].sort_values(["esc_index", "seed"])
            levels, rates, cis = [], [], []
            for _, gi in g.groupby("esc_index"):
                n, k = len(gi), int(gi["success"].sum())
                levels.append(float(gi["esc_value"].iloc[0]))
                rates.append(k / n)
                cis.append(wilson(k, n))

            thr = esc.threshold

            def first(values, thr=thr, levels=levels):
                return next((lv for lv, v in zip(levels, values) if v < thr), None)

            r = {"escalation": esc.name, "factor": esc.factor, "controller": ctrl,
                 "threshold": thr, "levels": levels, "rates": rates, "wilson": cis,
                 "fail_level": first(rates),
                 "fail_lo": first([ci[0] for ci in cis]),
                 "fail_hi": first([ci[1] for ci in cis])}
            if esc.delay_margin and len(g):
                piv = g.pivot(index="seed", columns="esc_index", values="success")
                piv = piv.sort_index(axis=1)
                lv = np.asarray(levels)
                margins = []
                for _, row in piv.iterrows():
                    ok = row.to_numpy(bool)
                    bad = np.flatnonzero(~ok)
                    if bad.size == 0:
                        margins.append(lv[-1])  # censored: no failure up to the last level
                    elif bad[0] == 0:
                        margins.append(float("nan"))  # fails without delay: no margin
                    else:
                        margins.append(lv[bad[0] - 1])
                margins = np.asarray(margins, float)
                r["margins"] = margins
                r["margin_median"] = bootstrap(margins, np.median)
                r["no_margin"] = int(np.isnan(margins).sum())
                r["censored"] = int(np.sum(margins == lv[-1]))
            out.append(r)
    return out


def _lv(v, unit=""):
    return "not reached" if v is None else f"{v:g}{unit}"


def markdown(spec, cells, escs, n_trials, wall_s=None) -> str:
    lines = [f"# Campaign `{spec.name}`", ""]
    if spec.description:
        lines += [spec.description, ""]
    crit = ", ".join(f"{k} {v}" for k, v in spec.success.items())
    lines += [f"{n_trials} trials; {spec.seeds} seeds per cell; root seed {spec.seed}; "
              f"success: {crit}. Intervals: 95 % (Wilson for rates, percentile bootstrap for "
              "means).", ""]
    if cells:
        lines += ["| controller | scenario | level | n | success rate | RMS error (m) | "
                  "max error (m) | p95 max (m) |",
                  "|---|---|---|---:|---|---|---|---:|"]
        for r in cells:
            lo, hi = r["wilson"]
            lines.append(
                f"| {r['controller']} | {r['scenario']} | {r['level']} | {r['n']} | "
                f"{r['rate']:.2f} [{lo:.2f}, {hi:.2f}] | {_ci(r.get('rms_error_m'))} | "
                f"{_ci(r.get('max_error_m'))} | {r.get('p95_max_error_m', float('nan')):.4f} |")
        lines.append("")
        if any(r["events"] for r in cells):
            lines += ["Per payload event (means over the trials, 95 % bootstrap intervals):", "",
                      "| controller | level | event t (s) | excursion (m) | mass-estimate error "
                      "(kg) | settling (s) |", "|---|---|---:|---|---|---|"]
            for r in cells:
                for e in r["events"]:
                    never = f" ({e['never']} never)" if e.get("never") else ""
                    lines.append(
                        f"| {r['controller']} | {r['level']} | {e['t_s']:g} | "
                        f"{_ci(e.get('excursion_m', (math.nan,) * 3))} | "
                        f"{_ci(e.get('mass_error_kg', (math.nan,) * 3))} | "
                        f"{_ci(e.get('settle_s', (math.nan,) * 3), '{:.2f}')}{never} |")
            lines.append("")
    if escs:
        lines += ["## Escalations", "",
                  "| escalation | factor | controller | threshold | fails at | interval | "
                  "delay margin (s) |", "|---|---|---|---:|---|---|---|"]
        for r in escs:
            dm = ""
            if "margin_median" in r:
                dm = "median " + _ci(r["margin_median"], "{:.3f}")
                if r["no_margin"]:
                    dm += f", {r['no_margin']} fail at 0"
                if r["censored"]:
                    dm += f", {r['censored']} never fail"
            lines.append(f"| {r['escalation']} | {r['factor']} | {r['controller']} | "
                         f"{r['threshold']:g} | {_lv(r['fail_level'])} | "
                         f"[{_lv(r['fail_lo'])}, {_lv(r['fail_hi'])}] | {dm} |")
        lines.append("")
    if wall_s is not None:
        lines += [f"Flown in {wall_s:.1f} s wall.", ""]
    return "\n".join(lines)


def short_markdown(cells) -> str:
    """The matrix cells in a few lines (the README's table): per controller and condition the
    trials, the success rate [Wilson] and the mean RMS and max errors [bootstrap]."""
    multi = len({(r["scenario"], r["level"]) for r in cells}) > 1
    lines = ["| controller |" + (" condition |" if multi else "") + " n | success rate | "
             "RMS error (m) | max error (m) |",
             "|---|" + ("---|" if multi else "") + "---:|---|---|---|"]
    for r in cells:
        lo, hi = r["wilson"]
        cond = f" {r['scenario']} {r['level']} |" if multi else ""
        lines.append(f"| {r['controller']} |{cond} {r['n']} | {r['rate']:.3f} [{lo:.3f}, "
                     f"{hi:.3f}] | {_ci(r.get('rms_error_m'))} | {_ci(r.get('max_error_m'))} |")
    return "\n".join(lines) + "\n"


def figures(df, cells, escs, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    m = df[df["group"] == "matrix"]
    for col, label in (("max_error_m", "max steady-state position error (m)"),
                       ("rms_error_m", "RMS steady-state position error (m)")):
        if col not in m or m.empty:
            continue
        groups = list(m.groupby(["level", "controller"], sort=False))
        fig, ax = plt.subplots(figsize=(max(5, 1.1 * len(groups)), 4))
        data = [g[col].to_numpy(float)[np.isfinite(g[col].to_numpy(float))] for _, g in groups]
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(groups) + 1),
                      [f"{c}\n{lv}" for (lv, c), _ in groups], fontsize=8)
        ax.set_ylabel(label)
        ax.set_yscale("log")
        ax.set_title("per controller and condition")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        p = out / f"box_{col}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    by_esc = {}
    for r in escs:
        by_esc.setdefault(r["escalation"], []).append(r)
    for name, rs in by_esc.items():
        fig, ax = plt.subplots(figsize=(6, 4))
        span = max((max(r["levels"]) - min(r["levels"]) for r in rs if r["levels"]),
                   default=0.0) or 1.0
        for k, r in enumerate(rs):  # dodged by 1 % of the span per controller, to see each
            lv = np.asarray(r["levels"]) + (k - (len(rs) - 1) / 2) * 0.01 * span
            rate = np.asarray(r["rates"])
            ci = np.asarray(r["wilson"]).reshape(-1, 2)
            err = np.clip([rate - ci[:, 0], ci[:, 1] - rate], 0.0, None)
            ax.errorbar(lv, rate, yerr=err, marker="o", ms=3, capsize=2, label=r["controller"])
        ax.axhline(rs[0]["threshold"], color="k", ls=":", lw=1, label="threshold")
        ax.set_xlabel(rs[0]["factor"] + (" (first component)" if rs[0]["factor"].endswith(
            "_m_s") or rs[0]["factor"].endswith("offset_m") else ""))
        ax.set_ylabel("success rate (95 % Wilson)")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(f"escalation {name}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        p = out / f"escalation_{name}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def build(df, spec, out, wall_s=None) -> str:
    """Write OUT/report.md, OUT/table.md (:func:`short_markdown`), OUT/summary.json and the
    figures; return the markdown."""
    import json

    out = Path(out)
    cells = cell_table(df)
    escs = escalation_table(df, spec)
    md = markdown(spec, cells, escs, len(df), wall_s)
    (out / "report.md").write_text(md)
    (out / "table.md").write_text(short_markdown(cells))

    def clean(o):
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple, np.ndarray)):
            return [clean(v) for v in o]
        if isinstance(o, (float, np.floating)):
            return None if not np.isfinite(o) else float(o)
        if isinstance(o, np.integer):
            return int(o)
        return o

    (out / "summary.json").write_text(json.dumps(clean({"cells": cells, "escalations": escs}),
                                                 indent=1))
    figures(df, cells, escs, out)
    return md
