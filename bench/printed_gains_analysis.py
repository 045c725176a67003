"""Why the paper's printed gains give the X/Y errors they do: a linear analysis of the outer loop.

Model, per axis (Lambda, K, Gamma_1 diagonal; ideal inner loop, i.e. U_1 acts as commanded):

    plant        m e''  = U - m xi_d'' + F                    (gravity cancels in z)
    control      U      = m_hat (xi_d'' - lam e' - K s) - D_hat,   s = e' + lam e
    adaptation   D_hat' = Gamma s

With the exact mass (m_hat = m) this is the brief's  s' = -K s + D_tilde/m,  D_hat' = Gamma s,
e' = s - lam e, and the disturbance-to-error transfer function is

    E/F (p) = p / ((p + lam) (m p^2 + m K p + Gamma)).

With m_hat != m (the controller's gains multiply m_hat, the plant's inertia is m):

    E/F (p) = p / (m p^3 + m_hat (lam + K) p^2 + (m_hat K lam + Gamma) p + Gamma lam).

At the disturbance frequency w = 0.1 rad/s the p^3 and p^2 terms are negligible for every gain
set here, so the disturbance stiffness is

    |F/E| ~= | Gamma lam / w  +  j (m_hat K lam + Gamma) |      (N/m)

the first term the integral (Delta_hat) action, the second the proportional (sliding) action.
Both carry lam: with lam_x = 0.1 rad/s (a 10 s error time constant, the same as the disturbance
period / 2 pi) and Gamma_x = 0.7 both are small.

The mass estimate: in z, m_hat' = -gamma2 s.Ubar ~= -gamma2 g s_z, so m_tilde g and Delta_hat_z
are two integrators of the same s_z; their sum D = Delta_hat_z + m_tilde g obeys
D' = (Gamma_z + gamma2 g^2) s_z (so z sees Gamma_eff = Gamma_z + gamma2 g^2) and any change of D
(a payload step m g, or the force F_z) is split between them in the fixed ratio
r = gamma2 g^2 / (Gamma_z + gamma2 g^2) to m_hat.  In x/y the mass error enters as the force
-m_tilde Ubar ~= -m_tilde xi_d'' (0.08 N per kg at the helix frequency 0.2 rad/s); the reference
acceleration has no other effect with an ideal inner loop (it is fed forward exactly).

The script prints the predictions, runs the simulator (the paper scenario with the printed and
with the tuned gains, and constant-mass runs that match the model's assumptions) and compares.

Usage (from the repository root)::

    PYTHONPATH=. python bench/printed_gains_analysis.py           # ~2 min of simulation
    PYTHONPATH=. python bench/printed_gains_analysis.py --quick   # shorter validation runs
    PYTHONPATH=. python bench/printed_gains_analysis.py --no-sim  # predictions only
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from quad_sitl import (  # noqa: E402
    metrics,  # noqa: E402
    scenario,
    sim,
)

W_DIST = 0.1  # rad/s, the paper's force disturbance sin(0.1 t) (1 N per axis)
W_HELIX = 0.2  # rad/s, the helix X = 2 sin(0.2 t), Y = 2 cos(0.2 t)
F_AMP = 1.0  # N
AXES = "xyz"
# (t_start, t_end, total mass) of the steady-state windows of the paper scenario
SEGMENTS = ((15.0, 30.0, 3.875), (35.0, 55.0, 2.375), (60.0, 80.0, 3.375), (85.0, 120.0, 0.875))


def ef(w, m, m_hat, lam, k, gam):
    """|E/F|(j w) in m/N for plant mass m and controller mass estimate m_hat."""
    p = 1j * w
    den = m * p**3 + m_hat * (lam + k) * p**2 + (m_hat * k * lam + gam) * p + gam * lam
    return abs(p / den)


def stiffness_terms(w, m_hat, lam, k, gam):
    """(integral Gamma lam / w, proportional m_hat K lam + Gamma) in N/m: |F/E| ~= |a + j b|."""
    return gam * lam / w, m_hat * k * lam + gam


def gains(sc, axis, with_mass_adaptation):
    """(lam, K, Gamma_eff) of one axis; z includes gamma2 g^2 when m_hat adapts."""
    a = sc.asmc
    i = AXES.index(axis)
    gam = a.gamma1[i]
    if axis == "z" and with_mass_adaptation:
        gam = gam + a.gamma2 * a.gravity_m_s2**2
    return a.lambda_[i], a.k[i], gam


def split_ratio(sc):
    g = sc.asmc.gravity_m_s2
    q = sc.asmc.gamma2 * g * g
    return q / (sc.asmc.gamma1[2] + q)


def fm(v):
    """A length in m, 4 decimals, or 2 significant digits below 1 mm."""
    return f"{v:.4f} m" if abs(v) >= 1e-3 else f"{v:.1e} m"


def fmt_row(cells, widths):
    return "".join(f"{c:>{w}}" if i else f"{c:<{w}}" for i, (c, w) in enumerate(zip(cells, widths)))


def section_predictions(sets):
    print("1. Linear prediction, exact mass (m_hat = m), ideal inner loop, F = 1 N sin(0.1 t)")
    print("   |E/F| in m/N; z uses Gamma_eff = Gamma_z + gamma2 g^2 (m_hat integrates s_z too)")
    widths = (24, 6, 6, 8, 9, 9, 9, 9, 9, 12)
    print("   " + fmt_row(("gains / axis", "lam", "K", "Gamma", "1/lam s", "m=3.875",
                           "m=2.375", "m=0.875", "@0.2 r/s", "pred. ampl."), widths))
    for label, sc in sets:
        for ax in AXES:
            lam, k, gam = gains(sc, ax, True)
            e = [ef(W_DIST, m, m, lam, k, gam) for m in (3.875, 2.375, 0.875)]
            e2 = ef(W_HELIX, 2.375, 2.375, lam, k, gam)
            amp = F_AMP * max(e)
            cells = [f"{v:.2e}" if v < 1e-3 else f"{v:.4f}" for v in (*e, e2)]
            print("   " + fmt_row((f"{label} {ax.upper()}", f"{lam:g}", f"{k:g}", f"{gam:.3g}",
                                   f"{1 / lam:.2g}", *cells, fm(amp)), widths))
    print("   pred. ampl. = 1 N x the largest |E/F|(0.1 rad/s) over the masses flown; "
          "'@0.2 r/s' is |E/F| at the helix")
    print("   frequency (m = 2.375 kg), which multiplies the x/y mass-error force "
          "m_tilde x 0.08 N/kg.")
    print()


def section_stiffness(sets):
    print("2. Where the disturbance stiffness comes from, at 0.1 rad/s "
          "(|F/E| ~= |Gamma lam/w + j (m K lam + Gamma)|, m = 2.375 kg)")
    widths = (24, 16, 18, 12, 12)
    print("   " + fmt_row(("gains / axis", "Gamma lam / w", "m K lam + Gamma", "|F/E| N/m",
                           "|E| for 1 N"), widths))
    for label, sc in sets:
        for ax in AXES:
            lam, k, gam = gains(sc, ax, True)
            a, b = stiffness_terms(W_DIST, 2.375, lam, k, gam)
            exact = 1.0 / ef(W_DIST, 2.375, 2.375, lam, k, gam)
            print("   " + fmt_row((f"{label} {ax.upper()}", f"{a:.3f}", f"{b:.3f}",
                                   f"{exact:.3f}", fm(1 / exact)), widths))
    print()


def section_which_gain(printed, tuned):
    print("3. Which gain is responsible: printed X gains with one gain replaced by the tuned one")
    print("   (predicted 0.1 rad/s amplitude for 1 N, m = m_hat = 2.375 kg and 0.875 kg)")
    lam0, k0, g0 = gains(printed, "x", True)
    lam1, k1, g1 = gains(tuned, "x", True)
    cases = (
        ("printed (lam, K, Gamma)", (lam0, k0, g0)),
        (f"lam -> {lam1:g}", (lam1, k0, g0)),
        (f"K -> {k1:g}", (lam0, k1, g0)),
        (f"Gamma -> {g1:g}", (lam0, k0, g1)),
        (f"lam -> {lam1:g}, Gamma -> {g1:g}", (lam1, k0, g1)),
        (f"tuned ({lam1:g}, {k1:g}, {g1:g})", (lam1, k1, g1)),
    )
    widths = (30, 22, 12, 12)
    print("   " + fmt_row(("X gains", "(lam, K, Gamma)", "m=2.375", "m=0.875"), widths))
    for label, (lam, k, gam) in cases:
        print("   " + fmt_row((label, f"({lam:g}, {k:g}, {gam:g})",
                               f"{ef(W_DIST, 2.375, 2.375, lam, k, gam):.4f} m",
                               f"{ef(W_DIST, 0.875, 0.875, lam, k, gam):.4f} m"), widths))
    print()


def _run(sc):
    return sim.run(sc)


def _errors(tr):
    return {a: np.asarray(tr[f"{a}_m"]) - np.asarray(tr[f"{a}_ref_m"]) for a in AXES}


def section_paper_scenario(sets):
    print("4. The paper scenario (120 s): measured per steady-state window vs prediction with "
          "the window's")
    print("   true mass m and mean estimate m_hat (F term at 0.1 rad/s + |m_tilde| x 0.08 N/kg "
          "term at 0.2 rad/s)")
    widths = (24, 12, 8, 8, 11, 11, 9, 11)
    results = {}
    for label, sc in sets:
        tr = _run(sc)
        res = metrics.compute(tr.data, [e.t_s for e in sc.events])
        results[label] = (tr, res)
        t = np.asarray(tr["t_s"])
        err = _errors(tr)
        mh = np.asarray(tr["mass_est_kg"])
        mx = res["steady_state"]["max_abs_error_m"]
        print(f"   {label}: max steady-state error X {mx['x']:.4f}  Y {mx['y']:.4f}  "
              f"Z {mx['z']:.4f} m,  attitude "
              f"{res['steady_state']['max_attitude_error_deg']:.3f} deg")
        print("   " + fmt_row(("  axis, window", "m / m_hat", "lam", "Gamma", "predicted",
                               "measured", "at t s", "meas/pred"), widths))
        for ax in AXES:
            lam, k, gam = gains(sc, ax, True)
            for t0, t1, m in SEGMENTS:
                w = (t >= t0) & (t < t1)
                m_hat = float(np.mean(mh[w]))
                pred = F_AMP * ef(W_DIST, m, m_hat, lam, k, gam)
                if ax != "z":
                    pred += abs(m - m_hat) * 2.0 * W_HELIX**2 * ef(W_HELIX, m, m_hat, lam, k, gam)
                j = int(np.argmax(np.abs(err[ax][w])))
                meas = float(np.abs(err[ax][w][j]))
                print("   " + fmt_row((f"  {ax.upper()} {t0:.0f}-{t1:.0f} s",
                                       f"{m:.2f}/{m_hat:.2f}", f"{lam:g}", f"{gam:.3g}",
                                       fm(pred), fm(meas), f"{t[w][j]:.1f}",
                                       f"{meas / pred:.2f}"), widths))
        print()
    return results


def _fit_amp(t, e, w):
    """Amplitude of the w-component of e(t) (least squares with a constant and the other line)."""
    other = W_HELIX if w == W_DIST else W_DIST
    a = np.column_stack([np.ones_like(t), np.sin(w * t), np.cos(w * t), np.sin(other * t),
                         np.cos(other * t)])
    c, *_ = np.linalg.lstsq(a, e, rcond=None)
    return float(math.hypot(c[1], c[2]))


def section_validation(sets, duration_s, masses):
    print("5. Validation of the formula: constant mass, no payload events, gamma2 = 0 and "
          "m_hat = m (the model's")
    print(f"   assumptions), {duration_s:g} s; the 0.1 rad/s amplitude fitted over the last "
          f"{2 * 2 * math.pi / W_DIST:.0f} s vs |E/F|(0.1 rad/s) x 1 N")
    widths = (24, 8, 12, 12, 11)
    print("   " + fmt_row(("gains / axis", "m kg", "predicted", "simulated", "sim/pred"),
                          widths))
    for label, base in sets:
        for m in masses:
            sc = scenario.load(base.source, overrides={
                "duration_s": duration_s,
                "payload": {"initial_kg": m - 0.875, "events": []},
                "asmc": {"gamma2": 0.0, "initial_mass_kg": m},
            })
            tr = _run(sc)
            t = np.asarray(tr["t_s"])
            win = t >= duration_s - 2 * 2 * math.pi / W_DIST
            err = _errors(tr)
            for ax in AXES:
                lam, k, gam = gains(sc, ax, False)
                pred = F_AMP * ef(W_DIST, m, m, lam, k, gam)
                meas = _fit_amp(t[win], err[ax][win], W_DIST)
                print("   " + fmt_row((f"{label} {ax.upper()}", f"{m:g}", fm(pred), fm(meas),
                                       f"{meas / pred:.3f}"), widths))
    print()


def predict_split(sc, m_before, m_hat_before, dh_before, dm, fz_after):
    """Quasi-static m_hat after a payload step: the lumped D = Delta_hat_z + m_tilde g returns to
    F_z; the change is split r : (1 - r) between m_hat and Delta_hat_z, Delta_hat_z clipped to
    +-delta_max_n (what it cannot take goes to m_hat)."""
    g = sc.asmc.gravity_m_s2
    r = split_ratio(sc)
    b = sc.asmc.delta_max_n
    d_jump = dh_before + g * (m_before + dm - m_hat_before)  # D just after the step
    change = fz_after - d_jump
    dh_after = min(max(dh_before + (1.0 - r) * change, -b), b)
    m_tilde_after = (fz_after - dh_after) / g
    return m_before + dm - m_tilde_after, dh_after


def section_mass_split(sets, results):
    print("6. The mass estimate after each payload step. In z, m_hat and Delta_hat_z integrate the "
          "same s_z:")
    print("   D = Delta_hat_z + (m - m_hat) g obeys D' = (Gamma_z + gamma2 g^2) s_z and returns to "
          "F_z after a step;")
    print("   the change is split r = gamma2 g^2 / (Gamma_z + gamma2 g^2) to m_hat, 1 - r to "
          "Delta_hat_z (clipped at")
    print("   +-delta_max_n, the rest then going to m_hat). Predicted vs simulated m_hat 5 s after "
          "each event:")
    widths = (20, 7, 7, 8, 9, 9, 12, 12, 10, 10)
    print("   " + fmt_row(("gains, event", "r", "dm kg", "F_z N", "Dz pred", "Dz meas",
                           "m_hat pred", "m_hat meas", "err pred", "err meas"), widths))
    for label, sc in sets:
        r = split_ratio(sc)
        tr, _res = results[label]
        t = np.asarray(tr["t_s"])
        mh = np.asarray(tr["mass_est_kg"])
        dz = np.asarray(tr["delta_hat_z_n"])
        m_true = np.asarray(tr["mass_kg"])
        for ev in sc.events:
            i0 = int(np.searchsorted(t, ev.t_s)) - 1
            i5 = int(np.searchsorted(t, ev.t_s + 5.0))
            fz5 = F_AMP * math.sin(W_DIST * t[i5])
            pred, dh_pred = predict_split(sc, float(m_true[i0]), float(mh[i0]), float(dz[i0]),
                                          ev.delta_kg, fz5)
            m_after = float(m_true[i5])
            meas = float(mh[i5])
            print("   " + fmt_row((f"{label} t={ev.t_s:.0f} s", f"{r:.3f}", f"{ev.delta_kg:+g}",
                                   f"{fz5:+.2f}", f"{dh_pred:+.2f}", f"{dz[i5]:+.2f}",
                                   f"{pred:.3f}", f"{meas:.3f}",
                                   f"{100 * (pred - m_after) / m_after:+.1f} %",
                                   f"{100 * (meas - m_after) / m_after:+.1f} %"), widths))
        g = sc.asmc.gravity_m_s2
        late = t >= 85.0
        print(f"   {label}: while Delta_hat_z is not clipped, F_z = 1 N sin(0.1 t) is split too: "
              f"m_hat moves by r x dF_z / g")
        print(f"   (r / g = {r / g:.3f} kg per N; F_z spans 2 N); m_hat after 85 s: "
              f"{mh[late].min():.3f}-{mh[late].max():.3f} kg for a true 0.875 kg "
              f"(5 % band: 0.044 kg)")
    print("   (quasi-static: the simulated value also moves with Ubar_z != g during the transient, "
          "with the steps")
    print("   frozen while U_1 is limited, and with F_z(t) during the 5 s.)")
    print()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one mass, shorter validation runs")
    ap.add_argument("--no-sim", action="store_true", help="predictions only (no simulation)")
    args = ap.parse_args(argv)

    printed = scenario.load("paper_printed_gains")
    tuned = scenario.load("paper")
    sets = (("printed", printed), ("tuned", tuned))
    for label, sc in sets:
        a = sc.asmc
        print(f"{label:8s} ({Path(sc.source).name}): lambda {a.lambda_}, K {a.k}, "
              f"Gamma_1 {a.gamma1}, gamma2 {a.gamma2:g}, |Delta_hat| <= {a.delta_max_n:g} N")
    print()
    section_predictions(sets)
    section_stiffness(sets)
    section_which_gain(printed, tuned)
    if args.no_sim:
        return 0
    results = section_paper_scenario(sets)
    if args.quick:
        section_validation(sets, 200.0, (2.375,))
    else:
        section_validation(sets, 300.0, (3.875, 2.375, 0.875))
    section_mass_split(sets, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
