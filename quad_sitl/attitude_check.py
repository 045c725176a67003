"""``check-vehicle`` for an attitude-level vehicle (one that accepts ``attitude_setpoint`` +
``thrust_setpoint``, docs/interfaces.md "Attitude-level vehicles"): the response items.

The checker answers each ``odom`` with the programme's setpoints stamped like it (as the ASMC
does at the outer ticks; a lockstep attitude-level vehicle waits at those only and drops the
rest). The programme (seconds from the first odometry; thrust as a multiple of m g, attitude as
ZYX Euler angles in degrees, ENU/FLU):

==========  ===========  ======  =================
window      time (s)     thrust  attitude (deg)
==========  ===========  ======  =================
hover       0.0 - 0.3    1.0     level
thrust      0.3 - 0.5    1.2     level
level       0.5 - 0.7    1.0     level
roll        0.7 - 1.3    1.0     roll +10
level_r     1.3 - 1.9    1.0     level
pitch       1.9 - 2.5    1.0     pitch +10
level_p     2.5 - 3.1    1.0     level
yaw         3.1 - 4.3    1.0     yaw +20
level_y     4.3 - 4.5    1.0     level
==========  ===========  ======  =================

Items: the hover holds (|a| <= 10 % of g), the thrust step accelerates up by 0.2 g (ratio in
[0.8, 1.25]); each attitude step turns the right way (after 60 ms the angle has moved at least
5 % of the step toward it), settles (the last 100 ms of its window within 10 % of the step of the
target) and leaves the other two angles within 30 % of the step.
"""

from __future__ import annotations

import math

from quad_common.frames import euler_from_quaternion, quaternion_from_euler

#: (name, start_s, end_s, thrust as a multiple of m g, (roll, pitch, yaw) in deg)
PROGRAMME = (
    ("hover", 0.0, 0.3, 1.0, (0.0, 0.0, 0.0)),
    ("thrust_step", 0.3, 0.5, 1.2, (0.0, 0.0, 0.0)),
    ("level", 0.5, 0.7, 1.0, (0.0, 0.0, 0.0)),
    ("roll", 0.7, 1.3, 1.0, (10.0, 0.0, 0.0)),
    ("level_r", 1.3, 1.9, 1.0, (0.0, 0.0, 0.0)),
    ("pitch", 1.9, 2.5, 1.0, (0.0, 10.0, 0.0)),
    ("level_p", 2.5, 3.1, 1.0, (0.0, 0.0, 0.0)),
    ("yaw", 3.1, 4.3, 1.0, (0.0, 0.0, 20.0)),
    ("level_y", 4.3, 4.5, 1.0, (0.0, 0.0, 0.0)),
)
SKIP_S = 0.02
TURN_AFTER_S = 0.06  #: the direction is judged this long after a step
TURN_MIN = 0.05  #: ... as at least this fraction of the step toward it
SETTLE_LAST_S = 0.1  #: settled: the last 100 ms of the window
SETTLE_BAND = 0.10  #: ... within 10 % of the step
CROSS_MAX = 0.3  #: the other angles within 30 % of the step


def setpoint(rel_s: float, mass_kg: float, g: float):
    """(quaternion (w, x, y, z), thrust (N), done) of the programme at ``rel_s``."""
    for _, a, b, k, eul in PROGRAMME:
        if a <= rel_s + 1e-12 < b:
            r, p, y = (math.radians(v) for v in eul)
            return quaternion_from_euler(r, p, y), k * mass_kg * g, False
    return quaternion_from_euler(0.0, 0.0, 0.0), mass_kg * g, \
        rel_s >= PROGRAMME[-1][2] + 0.05


def _window(samples, t0_ns, name, skip=SKIP_S):
    for n, a, b, _, _ in PROGRAMME:
        if n == name:
            lo, hi = t0_ns + int((a + skip) * 1e9), t0_ns + int(b * 1e9)
            return [s for s in samples if lo < s.t_ns <= hi], a, b
    raise KeyError(name)


def _euler(s):
    return euler_from_quaternion(*s.quat)


def hover_and_thrust_step(rep, a_h, a_s, *, mass_kg, g, mass_source, G_TOL, RATIO_RANGE,
                          hover_what, step_what):
    """The two items every vehicle check has, whatever it commands: at the hover thrust the
    vehicle holds (world acceleration ``a_h``), and a +20 % thrust step accelerates it up by
    ΔT/m (``a_s``). Shared by check-vehicle's wrench and attitude programmes."""
    rep.add(f"hover ({hover_what}: holds)", math.sqrt(sum(a * a for a in a_h)) <= G_TOL * g,
            f"a = ({a_h[0]:+.2f}, {a_h[1]:+.2f}, {a_h[2]:+.2f}) m/s² at T = {mass_kg * g:.2f} N "
            f"(m = {mass_kg:g} kg from {mass_source})")
    want = 0.2 * g
    got = a_s[2] - a_h[2]
    ratio = got / want
    rep.add(f"thrust step ({step_what}: accelerates up)",
            RATIO_RANGE[0] <= ratio <= RATIO_RANGE[1],
            f"Δa_z = {got:+.3f} m/s², expected {want:+.3f} (ΔT/m), ratio {ratio:.3f} in "
            f"[{RATIO_RANGE[0]:g}, {RATIO_RANGE[1]:g}]")


def analyse(rep, uniq, t0, *, mass_kg, g, accel_w, G_TOL, RATIO_RANGE, mass_source):
    """The response items of an attitude-level vehicle (appended to ``rep``); ``uniq``: the
    odometry samples with unique increasing stamps, ``t0`` the first stamp; ``accel_w``: the
    world acceleration over a list of samples (vehicle_check's slope fit)."""
    end = t0 + int(PROGRAMME[-1][2] * 1e9)
    if not uniq or uniq[-1].t_ns < end:
        last = (uniq[-1].t_ns - t0) * 1e-9 if uniq else 0.0
        rep.add("attitude response", False, f"odometry stopped at {last:.3f} s of the "
                f"{PROGRAMME[-1][2]:g} s programme (does the vehicle take attitude_setpoint and "
                "thrust_setpoint?)")
        return
    hover_and_thrust_step(rep, accel_w(_window(uniq, t0, "hover")[0], t0),
                          accel_w(_window(uniq, t0, "thrust_step")[0], t0), mass_kg=mass_kg,
                          g=g, mass_source=mass_source, G_TOL=G_TOL, RATIO_RANGE=RATIO_RANGE,
                          hover_what="thrust m g, level",
                          step_what="thrust_setpoint +20 %")
    for axis, name in ((0, "roll"), (1, "pitch"), (2, "yaw")):
        ws, a, b = _window(uniq, t0, name, skip=0.0)
        step = math.radians(PROGRAMME[[p[0] for p in PROGRAMME].index(name)][4][axis])
        e0 = _euler(ws[0])
        t_turn = t0 + int((a + TURN_AFTER_S) * 1e9)
        at = min(ws, key=lambda s: abs(s.t_ns - t_turn))
        moved = (_euler(at)[axis] - e0[axis]) / step
        rep.add(f"attitude step {name} (+{math.degrees(step):g} deg: turns the right way)",
                moved >= TURN_MIN,
                f"after {TURN_AFTER_S * 1e3:g} ms {moved:+.0%} of the step (>= {TURN_MIN:.0%})")
        last = [s for s in ws if s.t_ns > t0 + int((b - SETTLE_LAST_S) * 1e9)]
        err = max(abs(_euler(s)[axis] - step) for s in last) / abs(step)
        cross = max(abs(_euler(s)[i]) for s in ws for i in range(3) if i != axis) / abs(step)
        rep.add(f"attitude step {name} settles", err <= SETTLE_BAND and cross <= CROSS_MAX,
                f"last {SETTLE_LAST_S * 1e3:g} ms within {err:.1%} of the step (<= "
                f"{SETTLE_BAND:.0%}); other angles <= {cross:.0%} of it (<= {CROSS_MAX:.0%})")
