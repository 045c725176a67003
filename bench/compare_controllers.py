"""The controller comparison on equal terms (issue 16, item 4), by one command:

    .venv/bin/python bench/compare_controllers.py [--quick]

Flies every pairing of quad_sitl.compare.PAIRINGS with its sweep-tuned gains
(config/scenarios/compare/<pairing>.yaml, bench/tune_controllers.py), and ASMC/ADRC also with
the project's hand-tuned gains (paper.yaml; realistic.yaml on the realistic vehicle), on three
scenarios: paper (ideal), realistic (rotor lag, noise, delay, Dryden wind, payload
feed-forward for every law) and figure_eight (payload steps, ideal). Each run goes through
quad_sitl.compare.load, which enforces the symmetric terms. Pairings that were also tuned on the
realistic vehicle (config/scenarios/compare/realistic/<pairing>.yaml) fly there too.

Writes docs/comparison.md (tables), docs/comparison_summary.md (headline) and
docs/comparison_80s.png (3-D position error of every run around the 80 s release).
``--quick``: 90 s of each scenario (the 80 s release included), written under out/ instead.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import pickle
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from quad_sitl import compare, sim  # noqa: E402

SCENARIOS = (("paper", "paper (ideal)"), ("realistic", "realistic vehicle"),
             ("figure_eight", "figure eight (ideal)"))
COMPARE_DIR = ROOT / "config" / "scenarios" / "compare"
COMPARE_VERSION = 1  #: bump when quad_sitl.compare's metrics change (invalidates --cache)


def tuned_sections(pairing, where=None):
    """The pairing's swept gains {section: mapping} from ``where`` (default COMPARE_DIR), or
    None when it has no file there."""
    path = (COMPARE_DIR if where is None else where) / f"{compare.slug(pairing)}.yaml"
    if not path.exists():
        return None
    data = yaml.safe_load(path.read_text())
    return {sec: data[sec] for sec in compare.sections(pairing) if sec in data}


def entries():
    """(label, pairing, gains {section: mapping} or None for the scenario's own, scenarios).

    ASMC/ADRC comes both ways (protocol item 6): with the project's gains (the scenario's own)
    and, once swept, with the sweep's. A pairing without a paper sweep flies the laws' default
    gains, labelled "not swept"; a pairing re-tuned on the realistic vehicle (protocol item 7,
    COMPARE_DIR/realistic/) flies there with those gains as well."""
    out = [("asmc/adrc (project gains)", "asmc/adrc", None, None)]
    for p in compare.PAIRINGS:
        secs = tuned_sections(p)
        if secs is not None:
            out.append((f"{p} (sweep)", p, secs, None))
        elif p != "asmc/adrc":  # not swept (yet): the scenario's / the laws' default gains
            out.append((f"{p} (not swept)", p, {}, None))
    # the baselines' own defaults (designs / PX4's, made for real vehicles), on the realistic
    # vehicle: whether a failure there is the structure's or the ideal-tuned gains'
    out.append(("se3/se3 (defaults)", "se3/se3", {}, ("realistic",)))
    out.append(("pid/pid (PX4 defaults)", "pid/pid", {}, ("realistic",)))
    for p in compare.PAIRINGS:
        secs = tuned_sections(p, COMPARE_DIR / "realistic")
        if secs is not None:
            out.append((f"{p} (sweep on realistic)", p, secs, ("realistic",)))
    return out


def fly(scn, pairing, secs, duration_s):
    over = {"controller": pairing, **(secs or {})}
    sc = compare.load(scn, pairing, over)
    t0 = time.perf_counter()
    tr = sim.run(sc, duration_s=duration_s)
    wall = time.perf_counter() - t0
    return sc, tr, compare.evaluate(sc, tr), wall


def _job(scn, pairing, secs, duration_s, cache=None, cached_only=False):
    """One run in a worker: (metrics, the columns the figure needs, wall s). With ``cache`` (a
    folder) a run already flown with the same inputs is read back (the runs are
    deterministic)."""
    key = hashlib.sha1(repr((scn, pairing, secs, duration_s, COMPARE_VERSION)).encode())
    path = cache / f"{key.hexdigest()[:16]}.pkl" if cache is not None else None
    if path is not None and path.exists():
        return pickle.loads(path.read_bytes())
    if cached_only:
        return None
    _sc, tr, m, wall = fly(scn, pairing, secs, duration_s)
    cols = ("t_s", "x_m", "y_m", "z_m", "x_ref_m", "y_ref_m", "z_ref_m")
    out = (m, {c: np.asarray(tr[c]) for c in cols}, wall)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(pickle.dumps(out))
    return out


def _f(v, fmt="{:.4f}"):
    v = float(v)
    return "—" if not math.isfinite(v) else fmt.format(v)


def _rec(v):
    v = float(v)
    return "never" if not math.isfinite(v) else f"{v:.1f}"


def _cell(per, scn):
    m = per.get(scn)
    if m is None:
        return "—"
    return "diverged" if bool(m["diverged"]) else _f(m["max_ss_m"])


def _exc(per, scn):
    m = per.get(scn)
    if m is None or not m["events"] or bool(m["diverged"]):
        return "—"
    return _f(m["events"][-1]["excursion_m"], "{:.3f}")


def table(rows, band):
    head = ("| controller | max ss (m) | RMS ss (m) | att ss (deg) | excursion 30/55/80 s (m) | "
            f"recovery to {band * 100:g} cm 30/55/80 s (s) | saturated (s) | diverged |")
    lines = [head, "|" + "---|" * 8]
    for label, m in rows:
        exc = "/".join(_f(ev["excursion_m"], "{:.3f}") for ev in m["events"]) \
            if not bool(m["diverged"]) else "—"
        rec = "/".join(_rec(ev["recovery_s"]) for ev in m["events"])
        div = "**yes**" if bool(m["diverged"]) else "no"
        if bool(m["diverged"]):
            lines.append(f"| {label} | — | — | — | {exc} | — | {_f(m['saturation_s'], '{:.1f}')}"
                         f" | {div} |")
            continue
        lines.append(f"| {label} | {_f(m['max_ss_m'])} | {_f(m['rms_ss_m'])} | "
                     f"{_f(m['att_ss_deg'], '{:.3f}')} | {exc} | {rec} | "
                     f"{_f(m['saturation_s'], '{:.1f}')} | {div} |")
    return lines


def figure(traces, path, t_lo=72.0, t_hi=95.0):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(SCENARIOS), 1, figsize=(11, 11), sharex=True)
    styles = ["-", "--", "-.", ":"]
    for ax, (scn, title) in zip(axes, SCENARIOS):
        k = 0
        for label, scn2, tr in traces:
            if scn2 != scn:
                continue
            t = np.asarray(tr["t_s"])
            sel = (t >= t_lo) & (t <= t_hi)
            e = np.sqrt(sum((np.asarray(tr[f"{a}_m"]) - np.asarray(tr[f"{a}_ref_m"])) ** 2
                            for a in "xyz"))
            ax.semilogy(t[sel], np.clip(e[sel], 1e-4, 10.0), styles[(k // 10) % 4], lw=1.3,
                        label=label, color=f"C{k % 10}")
            k += 1
        ax.axvline(80.0, color="k", lw=0.8, alpha=0.6)
        ax.axhline(compare.RECOVERY_BAND_M, color="grey", lw=0.8, ls=":")
        ax.set_ylim(1e-4, 3.0)
        ax.set_ylabel("|position error| (m)")
        ff = "fed forward to every law" if scn == "realistic" else "fed forward to none"
        ax.set_title(f"{title}: -2.5 kg released at 80 s ({ff})", fontsize=10)
        ax.set_xlim(t_lo, t_hi)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, ncol=2, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="90 s per scenario, output under out/")
    ap.add_argument("--duration", type=float, help="seconds per scenario (output under out/)")
    ap.add_argument("--cache", help="folder keeping each run's results (reused when the "
                    "same run is asked again)")
    ap.add_argument("--only", help="POS/ATT or labels,...: fly and cache only these (with "
                    "--cache), write nothing")
    ap.add_argument("--cached-only", action="store_true", help="with --cache: use only runs "
                    "already cached, list the others as not flown")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    args = ap.parse_args(argv)
    duration = args.duration or (90.0 if args.quick else None)
    out_dir = ROOT / ("out" if args.quick or args.duration else "docs")
    out_dir.mkdir(exist_ok=True)
    results = {scn: [] for scn, _ in SCENARIOS}
    traces = []
    summary = {}
    jobs = [(label, pairing, secs, scn) for label, pairing, secs, only in entries()
            for scn, _title in SCENARIOS if only is None or scn in only]
    if args.only:  # fly (and cache) only these pairings' runs; no output files
        jobs = [j for j in jobs if j[1] in args.only.split(",") or j[0] in args.only.split(",")]
    cache = Path(args.cache) if args.cache else None
    missing = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futs = [pool.submit(_job, scn, pairing, secs, duration, cache, args.cached_only)
                for _l, pairing, secs, scn in jobs]
        for (label, _pairing, _secs, scn), fut in zip(jobs, futs):
            got = fut.result()
            if got is None:
                missing.append(f"{label} on {scn}")
                continue
            m, tr, wall = got
            results[scn].append((label, m))
            traces.append((label + (" (diverged)" if bool(m["diverged"]) else ""), scn, tr))
            summary.setdefault(label, {})[scn] = m
            print(f"{scn:13s} {label:34s} max ss {_f(m['max_ss_m'])} m, att "
                  f"{_f(m['att_ss_deg'], '{:.3f}')} deg, diverged {bool(m['diverged'])} "
                  f"({wall:.0f} s)", flush=True)
    if args.only:
        return
    cmd = " ".join([".venv/bin/python bench/compare_controllers.py",
                    *(sys.argv[1:] if argv is None else argv)])
    lines = ["# Controller comparison on equal terms", "",
             f"Generated by `{cmd}` (protocol: docs/baselines.md, \"Comparison protocol\"; "
             "tuned gains: config/scenarios/compare/). Steady state: t >= 15 s without the "
             "5 s after each payload event; errors are the largest per-axis error (max), "
             "the 3-D RMS, the largest Euler-angle error; excursion: the largest 3-D error "
             "in the 5 s after an event; recovery: from when on the 3-D error stays below "
             f"{compare.RECOVERY_BAND_M * 100:g} cm (0 = never left); saturated: time with the "
             "commanded thrust at a bound or a commanded torque at its limit (100 Hz "
             "samples); diverged: a 3-D error above 2 m after 5 s or a tilt above 1.2 rad.", ""]
    for scn, title in SCENARIOS:
        lines += [f"## {title} (`{scn}`)", ""]
        lines += table(results[scn], compare.RECOVERY_BAND_M)
        lines.append("")
    if missing:
        lines += ["Not flown in this run (`--cached-only`, no cached result): "
                  + "; ".join(missing) + ".", ""]
    lines += ["![errors around the 80 s release](comparison_80s.png)", ""]
    (out_dir / "comparison.md").write_text("\n".join(lines))
    figure(traces, out_dir / "comparison_80s.png")
    head = ["| controller | paper max ss (m) | figure-8 max ss (m) | 80 s excursion paper / "
            "fig-8 (m) | realistic max ss (m) | realistic att ss (deg) |",
            "|---|---|---|---|---|---|"]
    for label, per in summary.items():
        real = per.get("realistic")
        att = "—" if real is None or bool(real["diverged"]) else _f(real["att_ss_deg"], "{:.1f}")
        head.append(f"| {label} | {_cell(per, 'paper')} | {_cell(per, 'figure_eight')} | "
                    f"{_exc(per, 'paper')} / {_exc(per, 'figure_eight')} | "
                    f"{_cell(per, 'realistic')} | {att} |")
    (out_dir / "comparison_summary.md").write_text("\n".join(head) + "\n")
    print("wrote", out_dir / "comparison.md", out_dir / "comparison_summary.md",
          out_dir / "comparison_80s.png")


if __name__ == "__main__":
    main()
