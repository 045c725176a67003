"""What a compiler would buy the plant (not a test, not shipped): the ideal-actuator RK4 step as
one numba kernel beside the shipped Python ``plant.step``, on the paper vehicle.

Prints numba's import time, the first call's compile time, whether the kernel gives the same
bits as ``plant.step`` (same operations in the same order, libm's sin/cos/tan both ways), the
kernel's own cost per call, and ``plant.step``'s cost with the kernel in place of its RK4 (the
actuators, the disturbances and the new state stay Python) against the shipped one. The kernel
below repeats ``quad_sim_node.core.dynamics.rhs`` by hand for the measurement: shipping a
compiled core needs one source for both (docs/performance.md, "A compiled core").

numba is not a dependency of the project. Install it into a directory of your choice and name
it (numba 0.68.1 with llvmlite: 208 MB, ~8 s from a local index)::

    .venv/bin/pip install --target /tmp/numba numba
    PYTHONPATH=. .venv/bin/python bench/proto_numba_plant.py --numba-path /tmp/numba
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


# The paper's model (quad_sim_node.core.dynamics.rhs, payload at the centre) and RK4
# (dynamics.rk4_step), in scalars: the same operations in the same order.
def rhs(x, T, tau, f, tq, m, ia, ie, ik, ib, ic, if_, ja, je, jk, jb, jc, jf, h, g):
    vx, vy, vz, phi, theta, psi, p, q, r = x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11]
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    a = T / m
    ax = a * (cf * st * cp + sf * sp) + f[0] / m
    ay = a * (cf * st * sp - sf * cp) + f[1] / m
    az = a * (cf * ct) + f[2] / m - g
    tt = st / ct
    phid = p + (sf * q + cf * r) * tt
    thed = cf * q - sf * r
    psid = (sf * q + cf * r) / ct
    ix = ia * p + ib * q + ic * r
    iy = ib * p + ie * q + if_ * r
    iz = ic * p + if_ * q + ik * r
    mx = tau[0] + tq[0] - (q * iz - r * iy) - q * h
    my = tau[1] + tq[1] - (r * ix - p * iz) + p * h
    mz = tau[2] + tq[2] - (p * iy - q * ix)
    return (vx, vy, vz, ax, ay, az, phid, thed, psid,
            ja * mx + jb * my + jc * mz, jb * mx + je * my + jf * mz, jc * mx + jf * my + jk * mz)


def axpy(x, a, k):
    """x + a k, per component (numba builds no tuple from a generator)."""
    return (x[0] + a * k[0], x[1] + a * k[1], x[2] + a * k[2], x[3] + a * k[3],
            x[4] + a * k[4], x[5] + a * k[5], x[6] + a * k[6], x[7] + a * k[7],
            x[8] + a * k[8], x[9] + a * k[9], x[10] + a * k[10], x[11] + a * k[11])


def rk4(x, dt, T, tau, f0, fm, f1, q0, qm, q1, m, i6, j6, h, g):
    h2 = 0.5 * dt
    ia, ie, ik, ib, ic, if_ = i6
    ja, je, jk, jb, jc, jf = j6
    k1 = rhs(x, T, tau, f0, q0, m, ia, ie, ik, ib, ic, if_, ja, je, jk, jb, jc, jf, h, g)
    k2 = rhs(axpy(x, h2, k1), T, tau, fm, qm, m, ia, ie, ik, ib, ic, if_, ja, je, jk, jb, jc, jf,
             h, g)
    k3 = rhs(axpy(x, h2, k2), T, tau, fm, qm, m, ia, ie, ik, ib, ic, if_, ja, je, jk, jb, jc, jf,
             h, g)
    k4 = rhs(axpy(x, dt, k3), T, tau, f1, q1, m, ia, ie, ik, ib, ic, if_, ja, je, jk, jb, jc, jf,
             h, g)
    h6 = dt / 6.0
    s = (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0], k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1],
         k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2], k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3],
         k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4], k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5],
         k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6], k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7],
         k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8], k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9],
         k1[10] + 2.0 * k2[10] + 2.0 * k3[10] + k4[10],
         k1[11] + 2.0 * k2[11] + 2.0 * k3[11] + k4[11])
    return axpy(x, h6, s)


def best_us(fn, n=20000, repeat=5):
    """CPU microseconds per call of ``fn``, the best of ``repeat`` x ``n`` calls."""
    b = math.inf
    for _ in range(repeat):
        c = time.process_time()
        for _ in range(n):
            fn()
        b = min(b, (time.process_time() - c) / n)
    return b * 1e6


def main(argv=None):
    global rhs, axpy
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--numba-path", help="a directory holding numba (pip install --target)")
    args = ap.parse_args(argv)
    if args.numba_path:
        sys.path.insert(0, args.numba_path)
    t_imp = time.perf_counter()
    try:
        import numba
    except ImportError as exc:
        print(f"proto_numba_plant: numba cannot be imported ({exc}); install it with "
              "`pip install --target DIR numba` and pass --numba-path DIR", file=sys.stderr)
        return 2
    t_imp = time.perf_counter() - t_imp

    from quad_sim_node.core import plant, vehicle, vehicle_sim
    from quad_sitl import scenario

    rhs, axpy = numba.njit(rhs), numba.njit(axpy)  # the kernel calls the compiled ones
    kernel = numba.njit(rk4)
    sc = scenario.load("paper")
    veh, dt, dist = sc.vehicle, sc.rates.physics_s, sc.disturbances
    ps = vehicle_sim.initial_state(sc)
    ps = plant._advanced(ps, 0.0, (0.1, 0.2, 1.0, 0.3, -0.1, 0.05, 0.02, -0.03, 0.4, 0.1, -0.2,
                                   0.05), None)
    thrust, tau = 38.0, (0.01, -0.02, 0.003)
    m, t0 = ps.mass_kg(veh), ps.t_s

    def with_kernel():
        applied, w = plant.apply_actuators(thrust, tau, veh)
        h = veh.rotor_inertia_kg_m2 * vehicle.rotor_speed_net(w)
        d = (dist.force_w_n(t0), dist.force_w_n(t0 + 0.5 * dt), dist.force_w_n(t0 + dt),
             dist.torque_b_nm(t0), dist.torque_b_nm(t0 + 0.5 * dt), dist.torque_b_nm(t0 + dt))
        x = kernel(ps.x, dt, applied.thrust_n, applied.tau_nm, *d, m, ps.inertia,
                   ps.inertia_inv, h, veh.gravity_m_s2)
        return plant._advanced(ps, t0 + dt, x, None), applied

    c0 = time.perf_counter()
    new, _ = with_kernel()
    compile_s = time.perf_counter() - c0
    ref, _ = plant.step(ps, thrust, tau, dt, veh, dist)
    same = new.x == ref.x
    applied, w = plant.apply_actuators(thrust, tau, veh)
    h = veh.rotor_inertia_kg_m2 * vehicle.rotor_speed_net(w)
    d = (dist.force_w_n(t0), dist.force_w_n(t0 + 0.5 * dt), dist.force_w_n(t0 + dt),
         dist.torque_b_nm(t0), dist.torque_b_nm(t0 + 0.5 * dt), dist.torque_b_nm(t0 + dt))
    k_us = best_us(lambda: kernel(ps.x, dt, thrust, tau, *d, m, ps.inertia, ps.inertia_inv, h,
                                  veh.gravity_m_s2))
    jit_us = best_us(with_kernel)
    py_us = best_us(lambda: plant.step(ps, thrust, tau, dt, veh, dist))
    print(f"numba {numba.__version__}: import {t_imp:.2f} s, first call (compile) "
          f"{compile_s:.2f} s")
    print(f"same bits as plant.step: {'yes' if same else 'NO'}")
    print(f"kernel alone (RK4, 4 rhs, tuples in and out): {k_us:6.2f} us a step")
    print(f"plant.step with the kernel:                   {jit_us:6.2f} us a step")
    print(f"plant.step as shipped (Python):               {py_us:6.2f} us a step "
          f"({py_us / jit_us:.2f}x)")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
