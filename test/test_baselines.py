"""Ground truth for the baseline controllers (quad_control.core.se3, pid, indi), ROS-free.

* every law: a batch of N equals N single runs to the bit, and floats agree with it to rounding;
* SE(3) attitude (Lee et al. 2010): from rotation errors up to 170 deg at rest, Psi < 2 all the
  way, Lee's Lyapunov function never increases, and Psi decays at the rate of the linearised loop;
* PID: a constant force (torque) disturbance is removed with zero steady-state error, the hover
  thrust estimate converges to the force that holds the vehicle, and the eigenvalues of the
  implemented loop, linearised about hover, are the roots of the polynomial its gains define;
* INDI: a torque step is cancelled as the filter's step response predicts (the residual
  torque is d (1 - S_H)), in the filter's settling time;
* closed loop on the RK4 plant for each pairing (hover and a helix segment with the paper's
  disturbances, the paper's vehicle with 3 kg): no divergence, errors within stated bounds;
* bad parameters are refused with one line naming the key and its range.
"""

import dataclasses
import math

import numpy as np
import pytest

from quad_common.frames import euler_from_quaternion, rotation_matrix
from quad_common.params import ParamError, from_mapping
from quad_common.reference import Reference
from quad_control.core import controllers, indi, loops, pid, se3
from quad_control.core.asmc import AsmcParams
from quad_control.core.trajectory import Helix, Hover
from quad_sim_node.core import plant
from quad_sim_node.core.disturbances import Disturbances, Term, paper_disturbances
from quad_sim_node.core.world import vehicle_params

J = (9.506e-3, 9.506e-3, 1.658e-2)  # the paper's inertia (the laws' nominal one)
G = 9.81


def _leaves(obj):
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            yield from _leaves(getattr(obj, f.name))
    elif isinstance(obj, (tuple, list)):
        for v in obj:
            yield from _leaves(v)
    else:
        yield obj


# --------------------------------------------------------------------------- symmetric terms

@pytest.mark.parametrize("cls", [se3.Se3PositionParams, pid.PidPositionParams])
def test_position_laws_share_the_asmcs_mass_and_limits(cls):
    a, p = AsmcParams(), cls()
    assert p.mass_kg == a.initial_mass_kg
    assert (p.max_tilt_rad, p.min_thrust_n, p.max_thrust_n) == \
        (a.max_tilt_rad, a.min_thrust_n, a.max_thrust_n)
    if cls is pid.PidPositionParams:  # the hover-thrust estimate within the ASMC's mass bounds
        assert (p.hte_min_n, p.hte_max_n) == pytest.approx((a.mass_min_kg * a.gravity_m_s2,
                                                            a.mass_max_kg * a.gravity_m_s2))


@pytest.mark.parametrize("cls", [se3.Se3AttitudeParams, pid.PidAttitudeParams, indi.IndiParams])
def test_attitude_laws_share_the_adrcs_inertia_and_torque_limit(cls):
    from quad_control.core.adrc import AdrcParams

    assert cls().inertia_kg_m2 == AdrcParams().inertia_kg_m2
    assert cls().torque_max_nm == AdrcParams().torque_max_nm


def test_registered_behind_the_seam():
    assert {"asmc", "se3", "pid"} <= set(controllers.POSITION)
    assert {"adrc", "se3", "pid", "indi"} <= set(controllers.ATTITUDE)
    assert controllers.ATTITUDE["indi"].uses_applied_torque(indi.IndiParams(
        use_applied_torque=True))
    assert not controllers.ATTITUDE["indi"].uses_applied_torque(indi.IndiParams())
    ref = Reference((0.1, -0.2, 2.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for name in ("se3", "pid"):
        law = controllers.POSITION[name]
        p = law.params_cls()
        st = law.initial_state(p)
        out, _ = law.step(st, ref, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), 0.01, p)
        s_, delta = law.telemetry(out, st, p)
        err = loops.tracking_error(ref, (0.0, 0.0, 2.0))
        assert len(s_) == len(delta) == 3 and err == pytest.approx((-0.1, 0.2, 0.0))
        assert law.mass_estimate_kg(st, p) == pytest.approx(AsmcParams().initial_mass_kg)


# --------------------------------------------------------------------------- batch == singles

def _position_inputs(rng, n, k):
    big = 6.0 if k % 7 == 3 else 0.5  # now and then errors large enough to saturate
    ref = Reference(tuple(rng.normal(size=(3, n)) * big), tuple(rng.normal(size=(3, n))),
                    tuple(rng.normal(size=(3, n))), rng.normal(size=n))
    return ref, tuple(rng.normal(size=(3, n))), tuple(rng.normal(size=(3, n)))


def _pick(x, sl):
    if isinstance(x, tuple):
        return tuple(_pick(v, sl) for v in x)
    if isinstance(x, Reference):
        return Reference(*(_pick(getattr(x, f.name), sl) for f in dataclasses.fields(x)))
    return x[sl] if isinstance(x, np.ndarray) else x


def _to_float(x):
    if isinstance(x, tuple):
        return tuple(_to_float(v) for v in x)
    if isinstance(x, Reference):
        return Reference(*(_to_float(getattr(x, f.name)) for f in dataclasses.fields(x)))
    return float(x[0]) if isinstance(x, np.ndarray) else x


def _batched_params(cls, gains, sl, conv):
    """cls with the (N,) arrays of ``gains`` {field: array or tuple of arrays} cut by sl."""
    return cls(**{k: conv(_pick(v, sl)) for k, v in gains.items()})


#: a gain per vehicle, as the sweep batches them
BATCHED_POSITION = {
    "se3": {"kx": (np.array([8.0, 6.0, 10.0, 3.0]), 8.0, 32.0), "mass_kg": np.linspace(2, 5, 4)},
    "pid": {"kp_vel": (np.array([1.8, 2.5, 1.0, 3.0]), 1.8, 4.0),
            "vel_d_cutoff_hz": np.array([5.0, 2.0, 10.0, 5.0]),
            "max_tilt_rad": np.array([0.6, 0.3, 0.6, 1.0])},
}


@pytest.mark.parametrize("batched", [False, True])
@pytest.mark.parametrize("name", ["se3", "pid"])
def test_position_law_batch_equals_single_runs_to_the_bit(name, batched):
    law = controllers.POSITION[name]
    gains = BATCHED_POSITION[name] if batched else {}
    n, steps = 4, 60
    rng = np.random.default_rng(7)
    inputs = [_position_inputs(rng, n, k) for k in range(steps)]

    def run(sl, conv):
        params = _batched_params(law.params_cls, gains, sl, conv)
        st = law.initial_state(params)
        outs = []
        for ref, pos, vel in inputs:
            out, st = law.step(st, conv(_pick(ref, sl)), conv(_pick(pos, sl)),
                               conv(_pick(vel, sl)), 0.01, params)
            outs.append(list(_leaves(out)) + list(_leaves(st)))
        return outs

    batch = run(slice(None), lambda x: x)
    for i in range(n):
        single = run(slice(i, i + 1), lambda x: x)
        flt = run(slice(i, i + 1), _to_float)
        for b, s, f in zip(batch, single, flt):
            for vb, vs, vf in zip(b, s, f):
                vb_i = np.broadcast_to(np.asarray(vb), (n,))[i]
                assert vb_i == np.broadcast_to(np.asarray(vs), (1,))[0]
                assert abs(float(vb_i) - float(vf)) <= 1e-9 * (1.0 + abs(float(vf)))
    # the saturated branches were exercised
    params = law.params_cls()
    assert any(bool(np.any(law.step(law.initial_state(params), *_pick(inp, slice(None)), 0.01,
                                    params)[0].saturated)) for inp in inputs)


def _attitude_inputs(rng, n):
    return (tuple(rng.normal(size=(3, n)) * 0.6), tuple(rng.normal(size=(3, n)) * 0.6),
            tuple(rng.normal(size=(3, n)) * 2.0), tuple(rng.normal(size=(3, n)) * 0.3))


ATTITUDE_CASES = [
    ("se3", {}), ("se3", {"k_r": (np.array([324.0, 100.0, 500.0, 50.0]), 324.0, 100.0)}),
    ("pid", {"kd_rate": (0.2, 0.2, 0.1)}),
    ("pid", {"yaw_weight": np.array([0.4, 1.0, 0.0, 0.7]),
             "rate_d_cutoff_hz": np.array([30.0, 10.0, 50.0, 30.0])}),
    ("indi", {}), ("indi", {"use_applied_torque": True, "actuator_time_constant_s": 0.02}),
    ("indi", {"filter_omega_rad_s": np.array([50.0, 30.0, 80.0, 50.0]),
              "actuator_time_constant_s": np.array([0.0, 0.02, 0.05, 0.0])}),
]


@pytest.mark.parametrize("name,gains", ATTITUDE_CASES)
def test_attitude_law_batch_equals_single_runs_to_the_bit(name, gains):
    law = controllers.ATTITUDE[name]
    n, steps = 4, 80
    rng = np.random.default_rng(11)
    inputs = [_attitude_inputs(rng, n) for _ in range(steps)]
    eta0, om0 = tuple(rng.normal(size=(3, n)) * 0.3), tuple(rng.normal(size=(3, n)))

    def run(sl, conv):
        ctl = law.make(_batched_params(law.params_cls, gains, sl, conv), 0.002)
        st = ctl.initial_state(conv(_pick(eta0, sl)), conv(_pick(om0, sl)))
        outs = []
        for eta_d, eta, om, app in inputs:
            out, st = ctl.step(st, conv(_pick(eta_d, sl)), conv(_pick(eta, sl)),
                               conv(_pick(om, sl)), conv(_pick(app, sl)))
            outs.append(list(_leaves(out)) + list(_leaves(st)))
        return outs

    batch = run(slice(None), lambda x: x)
    for i in range(n):
        single = run(slice(i, i + 1), lambda x: x)
        flt = run(slice(i, i + 1), _to_float)
        for b, s, f in zip(batch, single, flt):
            for vb, vs, vf in zip(b, s, f):
                vb_i = np.broadcast_to(np.asarray(vb), (n,))[i]
                assert vb_i == np.broadcast_to(np.asarray(vs), (1,))[0]
                assert abs(float(vb_i) - float(vf)) <= 1e-9 * (1.0 + abs(float(vf)))


# --------------------------------------------------------------------------- rigid body on SO(3)

def _qmul(a, b):
    return np.array(pid.quat_mul(tuple(a), tuple(b)))


def _qexp(axis, angle):
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * a])


def _rigid_body(q, w, tau, dist, dt, inertia, sub=2):
    """RK4 of q' = q (0, w) / 2, J w' = tau + dist - w x J w over dt (torque held); floats."""
    jx, jy, jz = inertia
    mx, my, mz = (tau[i] + dist[i] for i in range(3))

    def f(q, w):
        p_, q_, r_ = w
        a, b, c, d = q
        qd = (0.5 * (-b * p_ - c * q_ - d * r_), 0.5 * (a * p_ + c * r_ - d * q_),
              0.5 * (a * q_ - b * r_ + d * p_), 0.5 * (a * r_ + b * q_ - c * p_))
        wd = ((mx - (q_ * jz * r_ - r_ * jy * q_)) / jx, (my - (r_ * jx * p_ - p_ * jz * r_)) / jy,
              (mz - (p_ * jy * q_ - q_ * jx * p_)) / jz)
        return qd, wd

    def add(x, k, h):
        return tuple(xi + h * ki for xi, ki in zip(x, k))

    q, w = tuple(float(v) for v in q), tuple(float(v) for v in w)
    h = dt / sub
    for _ in range(sub):
        k1 = f(q, w)
        k2 = f(add(q, k1[0], h / 2), add(w, k1[1], h / 2))
        k3 = f(add(q, k2[0], h / 2), add(w, k2[1], h / 2))
        k4 = f(add(q, k3[0], h), add(w, k3[1], h))
        q = tuple(x + h / 6 * (a + 2 * b + 2 * c + d)
                  for x, a, b, c, d in zip(q, k1[0], k2[0], k3[0], k4[0]))
        w = tuple(x + h / 6 * (a + 2 * b + 2 * c + d)
                  for x, a, b, c, d in zip(w, k1[1], k2[1], k3[1], k4[1]))
        n = math.sqrt(sum(x * x for x in q))
        q = tuple(x / n for x in q)
    return q, w


def _fly_attitude(ctl, eta_d, q, w, t_end, dt=0.002, dist=(0.0, 0.0, 0.0), inertia=J):
    q, w = tuple(float(v) for v in q), tuple(float(v) for v in w)
    st = ctl.initial_state(euler_from_quaternion(*q), w)
    qd = pid.quat_from_euler(eta_d, math)
    rows = []
    for _ in range(int(round(t_end / dt))):
        eta = euler_from_quaternion(*q)
        out, st = ctl.step(st, eta_d, eta, w)
        c = abs(sum(a * b for a, b in zip(qd, q)))  # cos(angle / 2) between q and q_d
        rows.append((2.0 * (1.0 - min(c, 1.0) ** 2), *w, *out.tau_nm, *eta))
        q, w = _rigid_body(q, w, out.tau_nm, dist, dt, inertia)
    return np.array(rows), np.array(q), np.array(w)


# --------------------------------------------------------------------------- SE(3)

CASES_170 = [((1, 0, 0), 170), ((1, 1, 1), 170), ((0.3, -0.8, 0.5), 170), ((0, 0, 1), 170),
             ((0.2, 1, 0), 120), ((1, -1, 0.2), 90)]


@pytest.mark.parametrize("axis,deg", CASES_170)
def test_se3_attitude_error_decays_exponentially_from_large_errors(axis, deg):
    """Lee et al. 2010, Prop. 1 (Omega_d = 0, per unit inertia): with Psi(0) < 2 and zero initial
    rate, V = 1/2 Omega^T K_R^-1 Omega + Psi never increases (V' = -Omega^T K_R^-1 K_Omega Omega),
    so Psi < 2 throughout, and Psi -> 0 exponentially; near the end Psi ~ theta^2 / 2 decays at
    twice the slowest root of s^2 + k_Omega s + k_R. No torque limit (the theorem has none)."""
    p = se3.Se3AttitudeParams(k_i=(0.0, 0.0, 0.0), torque_max_nm=(1e3,) * 3)
    ctl = se3.Se3Attitude(p, 0.002)
    eta_d = (0.3, -0.2, 1.0)
    qd = np.array(pid.quat_from_euler(eta_d, math))
    q0 = _qmul(qd, _qexp(axis, math.radians(deg)))
    rows, _, _ = _fly_attitude(ctl, eta_d, q0, np.zeros(3), 3.0)
    psi = rows[:, 0]
    w = rows[:, 1:4]
    kr = np.array(p.k_r)
    v = 0.5 * np.sum(w * w / kr, axis=1) + psi
    assert psi[0] == pytest.approx(1.0 - math.cos(math.radians(deg)), rel=1e-9)
    assert psi.max() < 2.0
    # V' <= 0 of the continuous loop; the 500 Hz zero-order hold adds ~1e-9 at the first step
    assert np.all(np.diff(v) <= 1e-8 * v[0]), np.diff(v).max()
    assert psi[-1] < 1e-9
    # exponential rate near the equilibrium: twice the slowest linear root of the axes the
    # error has a component on (it stays on them: the body-frame error axis is invariant
    # for a single axis, and the slowest mode dominates otherwise)
    slowest = min(-max(np.roots([1.0, p.k_omega[i], p.k_r[i]]).real)
                  for i in range(3) if axis[i] != 0)
    m = (psi < 1e-5) & (psi > 1e-11)
    t = np.arange(psi.size) * 0.002
    rate = -np.polyfit(t[m], np.log(psi[m]), 1)[0]
    assert rate == pytest.approx(2.0 * slowest, rel=0.01), (rate, 2 * slowest)


@pytest.mark.parametrize("axis,deg", CASES_170[:3])
def test_se3_attitude_with_integral_and_torque_limit_converges_from_170_deg(axis, deg):
    p = se3.Se3AttitudeParams()
    ctl = se3.Se3Attitude(p, 0.002)
    q0 = _qexp(axis, math.radians(deg))
    rows, q, w = _fly_attitude(ctl, (0.0, 0.0, 0.0), q0, np.zeros(3), 4.0,
                               dist=(0.2, -0.2, 0.1))
    assert rows[:, 0].max() < 2.0
    assert rows[-1, 0] < 1e-10  # the constant torque disturbance removed by the integral
    assert np.abs(rows[:, 4:7]).max() <= 5.0


def test_se3_position_linearised_poles_are_where_the_gains_put_them():
    p = se3.Se3PositionParams()
    # continuous per-axis loop on a point mass with the attitude ideal
    for i in range(3):
        roots = np.roots([1.0, p.kv[i], p.kx[i] + p.ki[i], p.ki[i] * p.c1[i]])
        np.testing.assert_allclose(roots.real, [-(2.0 if i < 2 else 4.0)] * 3, atol=2e-3)
    # the implemented loop at 10 kHz (the continuous design as reference): triple roots split
    # under any perturbation (by ~(h |s|)^(1/3)), so compare the characteristic polynomial
    z = _position_loop_eigs("se3", p, 1e-4)
    got = np.real(np.poly(np.log(z.astype(complex)) / 1e-4))
    want = np.array([1.0])
    for i in range(3):
        want = np.polymul(want, [1.0, p.kv[i], p.kx[i] + p.ki[i], p.ki[i] * p.c1[i]])
    np.testing.assert_allclose(got, want, rtol=2e-3)


# --------------------------------------------------------------------------- linearisation

def _point_mass_step(x, out, m, dt, force=(0.0, 0.0, 0.0)):
    """Exact ZOH step of m x'' = T R(phi, theta, psi) e3 - m g e3 + F (floats, as an array)."""
    r = rotation_matrix((out.roll_rad, out.pitch_rad, out.yaw_rad))
    t = float(out.thrust_n)
    a = [t * r[j][2] / m + force[j] / m for j in range(3)]
    a[2] -= G
    x = [float(v) for v in x]
    return np.array([x[j] + dt * x[3 + j] + 0.5 * dt * dt * a[j] for j in range(3)]
                    + [x[3 + j] + dt * a[j] for j in range(3)])


def _position_state_vector(name, st):
    if name == "se3":
        return np.array(st.e_i, float)
    return np.array([*st.vel_int, *st.vel_prev, *st.vdot_f], float)


def _position_state_from(name, vec, nominal):
    if name == "se3":
        return dataclasses.replace(nominal, e_i=tuple(vec[:3]))
    return dataclasses.replace(nominal, vel_int=tuple(vec[0:3]), vel_prev=tuple(vec[3:6]),
                               vdot_f=tuple(vec[6:9]))


def _position_loop_eigs(name, p, dt):
    """Eigenvalues of the discrete closed loop (point mass + law), linearised about hover."""
    law = controllers.POSITION[name]
    ref = Reference((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)
    nominal = law.initial_state(p)
    if name == "pid":
        nominal = dataclasses.replace(nominal, started=1.0)

    def f(v):
        x, c = v[:6], v[6:]
        out, st = law.step(_position_state_from(name, c, nominal), ref, tuple(x[:3]),
                           tuple(x[3:]), dt, p)
        return np.concatenate([_point_mass_step(x, out, p.mass_kg, dt),
                               _position_state_vector(name, st)])

    x0 = np.concatenate([np.zeros(6), _position_state_vector(name, nominal)])
    np.testing.assert_allclose(f(x0), x0, atol=1e-12)  # hover is an equilibrium
    return np.linalg.eigvals(_jacobian(f, x0))


def _jacobian(f, x0, eps=1e-7):
    cols = []
    for i in range(x0.size):
        d = np.zeros_like(x0)
        d[i] = eps
        cols.append((f(x0 + d) - f(x0 - d)) / (2 * eps))
    return np.array(cols).T


def _match_poles(got, expect, rtol):
    got = list(got)
    for e in expect:
        j = int(np.argmin([abs(g - e) for g in got]))
        assert abs(got[j] - e) <= rtol * abs(e), (e, got[j])
        got.pop(j)
    return got


def _pid_axis_poly(kp_outer, kp, ki, kd, wc):
    """s^3 (s + wc) + (kp s + ki)(s + kp_outer)(s + wc) + kd wc s^3: the loop of a double
    integrator under P (outer) -> PI with a D term on the low-passed derivative (inner)."""
    p1 = np.polymul([1, 0, 0, 0], [1, wc])
    p2 = np.polymul(np.polymul([kp, ki], [1, kp_outer]), [1, wc])
    p3 = np.array([kd * wc, 0, 0, 0])
    return np.polyadd(np.polyadd(p1, p2), p3)


@pytest.mark.parametrize("kd", [(0.0, 0.0, 0.0), (0.2, 0.2, 0.1)])
def test_pid_position_linearised_poles_are_where_the_gains_put_them(kd):
    """Per axis about hover (HTE off, attitude ideal): the eigenvalues of the implemented loop
    (at 1 kHz, so that the continuous design is the reference) are the roots of
    s^3 (s + w_c) + (K_v s + K_i)(s + K_p)(s + w_c) + K_d w_c s^3, w_c = 2 pi vel_d_cutoff_hz;
    and the one more per axis near z = 0 is the velocity difference's one-sample memory."""
    p = pid.PidPositionParams(hover_estimate=False, kd_vel=kd)
    dt = 1e-3
    z = _position_loop_eigs("pid", p, dt)
    wc = 2 * math.pi * p.vel_d_cutoff_hz
    expect = np.concatenate([np.roots(_pid_axis_poly(p.kp_pos[i], p.kp_vel[i], p.ki_vel[i],
                                                     p.kd_vel[i], wc)) for i in range(3)])
    slow = z[np.abs(z) > 0.5]
    rest = _match_poles(np.log(slow.astype(complex)) / dt, expect, rtol=0.01)
    assert rest == []
    assert np.all(np.abs(z[np.abs(z) <= 0.5]) < 1e-6)
    # and at the real 100 Hz the slow poles (the ones that set the tracking) within 3 %
    z100 = _position_loop_eigs("pid", p, 0.01)
    s100 = np.log(z100[np.abs(z100) > 0.5].astype(complex)) / 0.01
    for e in expect[np.abs(expect) < 10.0]:
        assert min(abs(s100 - e)) <= 0.03 * abs(e)


@pytest.mark.parametrize("kd", [(0.0, 0.0, 0.0), (0.3, 0.3, 0.1)])
def test_pid_attitude_linearised_poles_are_where_the_gains_put_them(kd):
    """Attitude P -> rate PID on J omega' = tau about level (at 10 kHz vs the continuous
    design): per axis the roots of s^3 (s + w_c) + (K_P s + K_I)(s + K_att)(s + w_c)
    + K_D w_c s^3, yaw included (the yaw weight is compensated as in PX4)."""
    p = pid.PidAttitudeParams(kd_rate=kd)
    dt = 1e-4
    ctl = pid.PidAttitude(p, dt)
    jn = np.array(J)
    nominal = ctl.initial_state((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def f(v):
        eta, w, c = v[0:3], v[3:6], v[6:]
        st = dataclasses.replace(nominal, rate_int=tuple(c[0:3]), rate_prev=tuple(c[3:6]),
                                 wdot_f=tuple(c[6:9]))
        out, st = ctl.step(st, (0.0, 0.0, 0.0), tuple(eta), tuple(w))
        acc = np.array(out.tau_nm) / jn
        return np.concatenate([eta + dt * w + 0.5 * dt * dt * acc, w + dt * acc,
                               st.rate_int, st.rate_prev, st.wdot_f])

    z = np.linalg.eigvals(_jacobian(f, np.zeros(15), eps=1e-8))
    wc = 2 * math.pi * p.rate_d_cutoff_hz
    expect = np.concatenate([np.roots(_pid_axis_poly(p.k_att[i], p.kp_rate[i], p.ki_rate[i],
                                                     p.kd_rate[i], wc)) for i in range(3)])
    slow = z[np.abs(z) > 0.5]
    rest = _match_poles(np.log(slow.astype(complex)) / dt, expect, rtol=0.01)
    assert rest == []


# --------------------------------------------------------------------------- PID disturbance

@pytest.mark.parametrize("hte", [True, False])
def test_pid_removes_a_constant_force_with_zero_steady_state_error(hte):
    """Point mass 0.6 kg lighter than the law assumes, a constant force of (1, -0.8, 2) N: the
    position error goes to zero (velocity integrator) and, with the hover-thrust estimate,
    T_h converges to the thrust that holds it, m g - F_z, the integrator then to zero."""
    p = pid.PidPositionParams(hover_estimate=hte)
    m, force = p.mass_kg - 0.6, (1.0, -0.8, 2.0)
    ref = Reference((1.0, -2.0, 3.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.4)
    st = pid.position_initial_state(p)
    x = np.zeros(6)
    errs = []
    for _ in range(9000):
        out, st = pid.position_step(st, ref, tuple(x[:3]), tuple(x[3:]), 0.01, p)
        x = _point_mass_step(x, out, m, 0.01, force)
        errs.append(np.linalg.norm(x[:3] - ref.pos_m))
    assert errs[-1] < 1e-5, errs[-1]
    assert np.abs(x[3:]).max() < 1e-5
    if hte:
        assert st.hover_n == pytest.approx(m * G - force[2], rel=1e-4)
        assert abs(st.vel_int[2]) < 1e-4
    else:
        assert st.hover_n == p.mass_kg * G


def test_pid_rate_integrator_removes_a_constant_torque():
    ctl = pid.PidAttitude(pid.PidAttitudeParams(), 0.002)
    eta_d = (0.2, -0.1, 0.5)
    rows, q, w = _fly_attitude(ctl, eta_d, _qexp((1, 0, 0), 0.0), np.zeros(3), 10.0,
                               dist=(0.25, -0.3, 0.2))
    np.testing.assert_allclose(euler_from_quaternion(*q), eta_d, atol=1e-6)
    assert np.abs(w).max() < 1e-6


def test_pid_integrators_do_not_wind_up_while_saturated():
    """A vertical thrust held at its bound does not grow the vertical integrator; a horizontal
    error beyond the tilt limit winds it up only as far as tracking anti-windup allows."""
    p = pid.PidPositionParams(max_thrust_n=40.0, hover_estimate=False)
    st = pid.position_initial_state(p)
    ref = Reference((0.0, 0.0, 50.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for _ in range(500):
        out, st = pid.position_step(st, ref, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01, p)
    assert out.saturated and out.thrust_w_n[2] == 40.0
    assert st.vel_int[2] == 0.0
    st = pid.position_initial_state(p)
    ref = Reference((100.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for _ in range(3000):
        out, st = pid.position_step(st, ref, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01, p)
    # tilt-limited: tracking anti-windup settles a_I,x (without it: K_i e_v t = 144 m/s^2 by
    # 30 s and growing)
    i20 = None
    for k in range(3000):
        out, st = pid.position_step(st, ref, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01, p)
        if k == 999:
            i20 = st.vel_int[0]
    assert out.saturated
    assert abs(st.vel_int[0]) < 15.0 and abs(st.vel_int[0] - i20) < 1e-6


# --------------------------------------------------------------------------- INDI

def _filter_step_response(params, dt, n):
    coef = indi.biquad_lowpass(params.filter_omega_rad_s, params.filter_zeta, dt)
    s, y = (0.0, 0.0), []
    for _ in range(n):
        v, s = indi._biquad(coef, 1.0, s)
        y.append(v)
    return np.array(y)


@pytest.mark.parametrize("use_applied,lag_s", [(False, 0.0), (True, 0.0), (True, 0.03),
                                               (False, 0.03)])
def test_indi_rejects_a_torque_step_as_its_filter_predicts(use_applied, lag_s):
    """On the RK4 plant (paper's vehicle, 3 kg, hover thrust, 1 kHz physics, INDI at 500 Hz):
    a roll torque step d at t0 leaves the residual tau + d - J nu = d (1 - S_H[k - k0 - 1]), S_H
    the step response of the gyro filter H (the gyro difference first sees d one period after
    t0; exactly, d minus the filtered disturbance as the RK4 applied it); so the residual falls
    below 5 % of d in the filter's 5 % settling time. With a rotor
    lag (first order on the wrench) the same holds when the torque signal is the applied
    torque, or the modelled one with the lag's time constant."""
    veh = dataclasses.replace(vehicle_params({}), motor_time_constant_s=lag_s)
    p = indi.IndiParams(use_applied_torque=use_applied,
                        actuator_time_constant_s=0.0 if use_applied else lag_s)
    ctl = indi.Indi(p, 0.002)
    t0, d = 0.2, 0.3
    dist = Disturbances(torque_terms=(Term(bias=(d, 0.0, 0.0), start_s=t0),))
    ps = plant.initial_state(veh, 3.0, x0=(0.0, 0.0, 2.0) + (0.0,) * 9)
    st = ctl.initial_state(ps.x[6:9], ps.x[9:12])
    thrust = (veh.mass_kg + 3.0) * G
    res, tilt, applied, acc = [], [], None, [0.0, 0.0, 0.0]
    for k in range(1000):
        x = ps.x
        if k % 2 == 0:
            out, st = ctl.step(st, (0.0, 0.0, 0.0), x[6:9], x[9:12], applied)
            tau = out.tau_nm
            dk = d if k * 1e-3 >= t0 - 1e-9 else 0.0
            res.append(tau[0] + dk - J[0] * out.nu_rad_s2[0])
            tilt.append(abs(x[6]))
        ps, app = plant.step(ps, thrust, tau, 1e-3, veh, dist)
        acc = [a + b for a, b in zip(acc, app.tau_nm)]
        if k % 2 == 1:
            applied, acc = tuple(a / 2 for a in acc), [0.0, 0.0, 0.0]
    res = np.array(res)
    k0 = int(round(t0 / 0.002))
    # exactly: the residual is d - H{d_k}, d_k the mean disturbance over the period before
    # step k as the plant's RK4 applies it (the physics step ending at t0 samples the step at
    # its last stage, weight 1/6: d/12 over that law period)
    d_seen = np.zeros(res.size)
    d_seen[k0] = d / 12.0
    d_seen[k0 + 1:] = d
    coef = indi.biquad_lowpass(p.filter_omega_rad_s, p.filter_zeta, 0.002)
    s_f, d_f = (0.0, 0.0), []
    for v in d_seen:
        y, s_f = indi._biquad(coef, v, s_f)
        d_f.append(y)
    exact = np.where(np.arange(res.size) >= k0, d, 0.0) - np.array(d_f)
    assert np.abs(res - exact).max() < 1e-6 * d, np.abs(res - exact).max()
    # and the filter's own step response predicts the rejection time
    s_h = _filter_step_response(p, 0.002, res.size)
    pred = np.zeros(res.size)
    pred[k0] = d
    pred[k0 + 1:] = d * (1.0 - s_h[: res.size - k0 - 1])
    assert np.abs(res - pred).max() < 0.01 * d, np.abs(res - pred).max()
    t_pred = np.nonzero(np.abs(pred) > 0.05 * d)[0][-1]
    t_meas = np.nonzero(np.abs(res) > 0.05 * d)[0][-1]
    assert abs(t_meas - t_pred) <= 1, (t_meas, t_pred)
    # the 5 % rejection time: ~ 0.12 s for omega_f = 50 rad/s, zeta = 0.55
    assert 0.08 < (t_pred - k0) * 0.002 < 0.16
    # the attitude comes back: the leftover d (1 - H) is a transient
    assert tilt[-1] < 1e-3 and max(tilt) < 0.05
    print(f"applied={use_applied} lag={lag_s}: max |res - exact| "
          f"{np.abs(res - exact).max():.1e}, |res - d (1 - S_H)| {np.abs(res - pred).max():.2e}"
          f" N m, 5 % time {(t_meas - k0) * 2} ms (filter: {(t_pred - k0) * 2} ms), peak roll "
          f"{max(tilt):.4f} rad")


# --------------------------------------------------------------------------- closed loop

PAIRINGS = [("se3", "se3"), ("pid", "pid"), ("asmc", "indi"), ("se3", "adrc"), ("pid", "adrc"),
            ("asmc", "pid")]
#: (hover max, helix max) position errors allowed (m); measured values in docs/baselines.md
BOUNDS = {"se3": (0.01, 0.02), "pid": (0.12, 0.15), "asmc": (0.01, 0.02)}


def _scenario_params(law, section):
    """The project's tuned gains for the paper's laws (config/scenarios/paper.yaml); the
    baselines' defaults otherwise."""
    from quad_common import scenario_file

    data = scenario_file.load_yaml(scenario_file.config_dir() / "scenarios" / "paper.yaml")
    return from_mapping(law.params_cls, data.get(section) or {}, section)


def _fly(pos, att, traj, t0, t1, x0=None, events=()):
    """Plant (RK4, 1 kHz) + position law (100 Hz) + attitude law (500 Hz), paper's vehicle with
    3 kg and the paper's disturbances, payload changes ``events`` [(t_s, delta_kg)] (not fed
    forward); (t, position error, attitude, the law's mass estimate) every 10 ms."""
    veh = vehicle_params({})
    pl, al = controllers.position_law(pos), controllers.attitude_law(att)
    pp = _scenario_params(pl, "asmc") if pos == "asmc" else pl.params_cls()
    ap = _scenario_params(al, "adrc") if att == "adrc" else al.params_cls()
    dist = paper_disturbances()
    ps = plant.initial_state(veh, 3.0, x0=x0, t_s=t0)
    pst = pl.initial_state(pp)
    ctl = al.make(ap, 0.002)
    ast = ctl.initial_state(ps.x[6:9], ps.x[9:12])
    use_app = al.uses_applied_torque(ap)
    rows, tau, acc, applied = [], (0.0, 0.0, 0.0), [0.0, 0.0, 0.0], None
    ev_steps = {int(round((te - t0) * 1000)): dm for te, dm in events}
    for k in range(int(round((t1 - t0) * 1000))):
        t = t0 + k * 1e-3
        if k in ev_steps:
            ps = plant.change_payload(ps, veh, ev_steps[k])
        x = ps.x
        if k % 10 == 0:
            ref = traj.sample(t)
            out, pst = pl.step(pst, ref, x[0:3], x[3:6], 0.01, pp)
            rows.append((t, *(x[i] - ref.pos_m[i] for i in range(3)), *x[6:9],
                         pl.mass_estimate_kg(pst, pp)))
        if k % 2 == 0:
            o, ast = ctl.step(ast, (out.roll_rad, out.pitch_rad, out.yaw_rad), x[6:9],
                              x[9:12], applied if use_app else None)
            tau = o.tau_nm
        ps, app = plant.step(ps, out.thrust_n, tau, 1e-3, veh, dist)
        acc = [a + b for a, b in zip(acc, app.tau_nm)]
        if k % 2 == 1:
            applied, acc = tuple(a / 2 for a in acc), [0.0, 0.0, 0.0]
        assert all(math.isfinite(v) for v in ps.x), f"{pos}/{att} diverged at t = {t:.2f} s"
    return np.array(rows)


@pytest.mark.parametrize("pos,att", PAIRINGS, ids=[f"{a}-{b}" for a, b in PAIRINGS])
def test_pairing_tracks_hover_and_helix_on_the_rk4_plant(pos, att):
    hover = _fly(pos, att, Hover(), 0.0, 8.0)
    helix = Helix()
    r = helix.sample(15.0)
    x0 = (*r.pos_m, *r.vel_m_s) + (0.0,) * 6
    hx = _fly(pos, att, helix, 15.0, 30.0, x0=x0)
    e_hover = np.linalg.norm(hover[hover[:, 0] >= 6.0, 1:4], axis=1)
    e_helix = np.linalg.norm(hx[hx[:, 0] >= 20.0, 1:4], axis=1)
    print(f"{pos}/{att}: hover 6-8 s max {e_hover.max():.4f} m rms "
          f"{np.sqrt(np.mean(e_hover ** 2)):.4f} m; helix 20-30 s max {e_helix.max():.4f} m rms "
          f"{np.sqrt(np.mean(e_helix ** 2)):.4f} m; helix max tilt "
          f"{np.abs(hx[:, 4:6]).max():.3f} rad")
    b_hover, b_helix = BOUNDS[pos]
    assert e_hover.max() < b_hover
    assert e_helix.max() < b_helix
    assert np.abs(hx[:, 4:6]).max() < 0.3


@pytest.mark.parametrize("name", ["se3", "pid"])
def test_payload_feedforward_steps_the_mass_the_law_uses(name):
    """Offered to every position law (symmetric terms: all get it or none)."""
    law = controllers.POSITION[name]
    p = law.params_cls()
    st = law.feedforward_mass_change(law.initial_state(p), -1.5, p)
    assert law.mass_estimate_kg(st, p) == pytest.approx(p.mass_kg - 1.5)
    ref = Reference((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    out, _ = law.step(st, ref, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01, p)
    assert out.thrust_n == pytest.approx((p.mass_kg - 1.5) * G)


#: (peak error after the release, max error 8-10 s after it) allowed (m)
RELEASE_BOUNDS = {"se3": (0.1, 0.01), "pid": (0.8, 0.2), "asmc": (0.05, 0.01)}


@pytest.mark.parametrize("pos,att", PAIRINGS, ids=[f"{a}-{b}" for a, b in PAIRINGS])
def test_pairing_recovers_from_a_payload_release_on_the_helix(pos, att):
    """The paper's first event (-1.5 kg) 7 s into the helix segment, not fed forward: no
    divergence, the error comes back; the laws that estimate the mass (ASMC's m_hat, the PID's
    hover thrust) end near the new mass, 2.375 kg."""
    helix = Helix()
    r = helix.sample(15.0)
    x0 = (*r.pos_m, *r.vel_m_s) + (0.0,) * 6
    hx = _fly(pos, att, helix, 15.0, 32.0, x0=x0, events=((22.0, -1.5),))
    e = np.linalg.norm(hx[:, 1:4], axis=1)
    t = hx[:, 0]
    peak, late = e[t >= 22.0].max(), e[t >= 30.0].max()
    print(f"{pos}/{att}: before {e[(t >= 20.0) & (t < 22.0)].max():.4f} m, peak after "
          f"{peak:.4f} m, 8-10 s after {late:.4f} m, mass estimate {hx[-1, 7]:.3f} kg")
    b_peak, b_late = RELEASE_BOUNDS[pos]
    assert peak < b_peak and late < b_late
    if pos in ("asmc", "pid"):
        assert hx[-1, 7] == pytest.approx(0.875 + 1.5, rel=0.05)


# --------------------------------------------------------------------------- bad parameters

@pytest.mark.parametrize("cls,key,value", [
    (se3.Se3PositionParams, "kx", [-1.0, 1.0, 1.0]),
    (se3.Se3AttitudeParams, "k_r", [1.0, -5.0, 1.0]),
    (pid.PidPositionParams, "ki_vel", [0.1, 0.1, -0.1]),
    (pid.PidPositionParams, "kp_vel", [0.0, 1.0, 1.0]),
    (pid.PidAttitudeParams, "kp_rate", [-1.0, 1.0, 1.0]),
    (pid.PidAttitudeParams, "yaw_weight", 1.5),
    (indi.IndiParams, "k_eta", [-1.0, 1.0, 1.0]),
    (indi.IndiParams, "filter_zeta", 0.0),
])
def test_bad_params_are_refused_with_one_clear_line(cls, key, value):
    with pytest.raises(ParamError) as exc:
        from_mapping(cls, {key: value}, "controller")
    msg = str(exc.value)
    assert "\n" not in msg and f"controller.{key}" in msg and "out of range" in msg, msg


def test_indi_filter_above_nyquist_is_refused():
    with pytest.raises(ValueError, match="Nyquist"):
        indi.Indi(indi.IndiParams(filter_omega_rad_s=2000.0), 0.002)


def test_pid_mass_estimate_and_telemetry_use_the_gravity_of_its_params():
    """T_h starts at m g: the mass the PID reports is T_h / g with its own g, and the force its
    velocity integrator supplies is -a_I T_h / g (not a hard-coded 9.81)."""
    law = controllers.POSITION["pid"]
    ref = Reference((0.1, -0.2, 2.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for g in (9.81, 3.71):
        p = law.params_cls(gravity_m_s2=g)
        st = law.initial_state(p)
        assert law.mass_estimate_kg(st, p) == pytest.approx(p.mass_kg, rel=1e-12)
        out, st2 = law.step(st, ref, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), 0.01, p)
        _, delta = law.telemetry(out, st2, p)
        want = [-st2.hover_n / g * a for a in st2.vel_int]
        assert delta == pytest.approx(want, rel=1e-12) and any(want)
