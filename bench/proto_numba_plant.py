"""What a compiler would buy the plant (not a test, not shipped): the ideal-actuator RK4 step as
one numba kernel beside the shipped Python ``plant.step``, on the paper vehicle.

Prints numba's import time, the first call's compile time, whether the kernel gives the same
bits as ``plant.step`` (same operations in the same order, libm's sin/cos/tan both ways), the
kernel's own cost per call, and ``plant.step``'s cost with the kernel in place of its RK4 (the
actuators, the disturbances and the new state stay Python) against the shipped one. The
kernel's right-hand side is ``quad_sim_node.core.dynamics.rhs`` itself, compiled from its source
(:func:`compiled_rhs`); its RK4 is ``dynamics.rk4_step``'s arithmetic written out, which numba
needs (docs/performance.md, "The in-process core").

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


def compiled_rhs(numba):
    """``quad_sim_node.core.dynamics.rhs`` itself, compiled: its source with the line that picks
    the ops namespace taken out and ``xp`` the math module (numba compiles math's functions on
    floats, not a namespace passed around)."""
    import inspect

    from quad_sim_node.core import dynamics

    src = inspect.getsource(dynamics.rhs).splitlines()
    kept = [line for line in src if "xp = ops_for(" not in line]
    if len(kept) != len(src) - 1:
        raise SystemExit("proto_numba_plant: dynamics.rhs no longer picks xp in one line; "
                         "update compiled_rhs")
    ns = {"xp": math}
    exec("\n".join(kept), ns)  # noqa: S102 - our own source, for the measurement
    return numba.njit(ns["rhs"])


def axpy(x, a, k):
    """x + a k, per component (numba builds no tuple from a generator)."""
    return (x[0] + a * k[0], x[1] + a * k[1], x[2] + a * k[2], x[3] + a * k[3],
            x[4] + a * k[4], x[5] + a * k[5], x[6] + a * k[6], x[7] + a * k[7],
            x[8] + a * k[8], x[9] + a * k[9], x[10] + a * k[10], x[11] + a * k[11])


def rk4(x, dt, args0, argsm, args1):
    """dynamics.rk4_step's arithmetic, written out (numba builds no tuple from a list)."""
    h2 = 0.5 * dt
    k1 = rhs(x, *args0)
    k2 = rhs(axpy(x, h2, k1), *argsm)
    k3 = rhs(axpy(x, h2, k2), *argsm)
    k4 = rhs(axpy(x, dt, k3), *args1)
    h6 = dt / 6.0
    s = (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0], k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1],
         k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2], k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3],
         k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4], k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5],
         k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6], k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7],
         k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8], k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9],
         k1[10] + 2.0 * k2[10] + 2.0 * k3[10] + k4[10],
         k1[11] + 2.0 * k2[11] + 2.0 * k3[11] + k4[11])
    return axpy(x, h6, s)


rhs = None  # compiled_rhs(numba), set in main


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

    rhs, axpy = compiled_rhs(numba), numba.njit(axpy)  # the kernel calls the compiled ones
    kernel = numba.njit(rk4)
    sc = scenario.load("paper")
    veh, dt, dist = sc.vehicle, sc.rates.physics_s, sc.disturbances
    ps = vehicle_sim.initial_state(sc)
    ps = plant._advanced(ps, 0.0, (0.1, 0.2, 1.0, 0.3, -0.1, 0.05, 0.02, -0.03, 0.4, 0.1, -0.2,
                                   0.05), None)
    thrust, tau = 38.0, (0.01, -0.02, 0.003)
    m, t0 = ps.mass_kg(veh), ps.t_s

    def kernel_args():
        applied, w = plant.apply_actuators(thrust, tau, veh)
        h = veh.rotor_inertia_kg_m2 * vehicle.rotor_speed_net(w)

        def at(t):  # the shipped rhs's arguments (plant.step's), payload at the centre
            f, q = dist.at(t)
            return (applied.thrust_n, applied.tau_nm, f, q, m, ps.inertia, ps.inertia_inv, h,
                    None, veh.gravity_m_s2)
        return applied, (at(t0), at(t0 + 0.5 * dt), at(t0 + dt))

    def with_kernel():
        applied, a = kernel_args()
        return plant._advanced(ps, t0 + dt, kernel(ps.x, dt, *a), None), applied

    c0 = time.perf_counter()
    new, _ = with_kernel()
    compile_s = time.perf_counter() - c0
    ref, _ = plant.step(ps, thrust, tau, dt, veh, dist)
    same = new.x == ref.x
    _, a = kernel_args()
    k_us = best_us(lambda: kernel(ps.x, dt, *a))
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
