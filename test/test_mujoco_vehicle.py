"""The MuJoCo vehicle's physics against our RK4 plant (in-process, fast), the vehicle registry,
and the conformance kit's analysis on a known trajectory (no ROS)."""

import math

import numpy as np
import pytest

from quad_common.frames import quaternion_from_euler, world_to_body
from quad_common.params import ParamError
from quad_sim_node.core import plant
from quad_sim_node.core.disturbances import Disturbances, Term
from quad_sim_node.core.mujoco_plant import MujocoPlant, principal_inertia
from quad_sitl import scenario
from quad_sitl import vehicle_check as vc
from quad_sitl.launch import vehicles

mujoco = pytest.importorskip("mujoco")


def _fly_both(dt_s, duration_s=3.0):
    """The same open-loop wrench sequence through both plants; worst |difference| per state."""
    sc = scenario.load("paper")
    veh = sc.vehicle
    # the paper's force disturbance; a zero-mean torque disturbance small enough that the
    # open-loop vehicle does not tumble in 3 s (the paper's 0.3 N m would)
    dist = Disturbances(force_terms=(Term(amplitude=(1.0, 1.0, 1.0), omega_rad_s=0.1),),
                        torque_terms=(Term(amplitude=(0.01, -0.01, 0.02), omega_rad_s=4.0),))
    x0 = (0.0,) * 9 + (0.3, -0.2, 0.8)  # spinning: exercises ω × Iω and the rotor moment
    s_rk = plant.initial_state(veh, 3.0, x0=x0)
    s_mj = s_rk
    mj = MujocoPlant(veh, s_mj, dt_s)
    n = int(round(duration_s / dt_s))
    worst = np.zeros(12)
    for k in range(n):
        t = k * dt_s
        thrust = s_rk.mass_kg(veh) * veh.gravity_m_s2 * (1.0 + 0.05 * math.sin(2.0 * t))
        tau = (0.01 * math.sin(6.0 * t), 0.01 * math.cos(5.0 * t), 0.02 * math.sin(3.0 * t))
        if k == n // 2:  # a payload release half way: mass and inertia change in both
            s_rk = plant.change_payload(s_rk, veh, -1.5)
            s_mj = mj.change_payload(s_mj, veh, -1.5)
        s_rk, _ = plant.step(s_rk, thrust, tau, dt_s, veh, dist)
        s_mj, _ = mj.step(s_mj, thrust, tau, dt_s, veh, dist)
        worst = np.maximum(worst, np.abs(np.subtract(s_rk.x, s_mj.x)))
    return worst, s_rk


def test_mujoco_agrees_with_our_rk4_plant():
    """3 s open loop at 1 kHz, the vehicle climbing, turning (pitch to ~0.76 rad) and spinning,
    13 m of travel: measured worst differences 0.9 mm (position), 0.17 mrad (attitude),
    0.42 mrad/s (rates). Tolerances: 2 mm, 0.5 mrad, 1 mrad/s. Why they differ at all: MuJoCo
    holds xfrc_applied fixed in the world frame over a step (we rotate it with the mid-step
    attitude), and holds the rotor moment and the disturbances at one value per step where our
    RK4 re-evaluates them at each stage; the difference is first order in the step
    (test_difference_is_discretisation)."""
    worst, s_end = _fly_both(1e-3)
    print("worst |rk4 - mujoco| per state:", ", ".join(f"{v:.2e}" for v in worst))
    assert max(abs(v) for v in s_end.x[0:3]) > 5.0  # it really went somewhere
    assert worst[0:3].max() < 2e-3
    assert worst[3:6].max() < 2e-3
    assert worst[6:9].max() < 5e-4
    assert worst[9:12].max() < 1e-3


def test_difference_is_discretisation():
    """Halving the step halves the difference: the engines agree on the model, not by chance."""
    w1, _ = _fly_both(1e-3, 1.5)
    w2, _ = _fly_both(5e-4, 1.5)
    ratio = w1[0:9].max() / w2[0:9].max()
    print(f"difference ratio at dt 1 ms / 0.5 ms: {ratio:.2f}")
    assert 1.6 < ratio < 2.5


def test_payload_offset_inertia_goes_into_mujoco():
    """A payload off the centre: the full inertia tensor reaches MuJoCo (principal axes), and
    its weight's moment tips both plants the same way."""
    sc = scenario.load("paper")
    veh = sc.vehicle
    st = plant.initial_state(veh, 1.0, (0.02, -0.01, 0.03))
    diag, q = principal_inertia(st.inertia)
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.array(q))
    r = r.reshape(3, 3)
    full = r @ np.diag(diag) @ r.T
    a, e, k, b, c, f = st.inertia
    assert np.allclose(full, [[a, b, c], [b, e, f], [c, f, k]], atol=1e-12)
    mj = MujocoPlant(veh, st, 1e-3)
    s_rk = s_mj = st
    hover = st.mass_kg(veh) * veh.gravity_m_s2
    for _ in range(300):
        s_rk, _ = plant.step(s_rk, hover, (0.0, 0.0, 0.0), 1e-3, veh, sc.disturbances)
        s_mj, _ = mj.step(s_mj, hover, (0.0, 0.0, 0.0), 1e-3, veh, sc.disturbances)
    assert abs(s_rk.x[9]) > 0.1  # the offset weight really turns it
    # measured: 1.8e-5 worst (rates up to 7 rad/s after 0.3 s)
    assert np.allclose(s_rk.x, s_mj.x, atol=1e-4)


def test_vehicle_registry():
    assert vehicles.resolve(None).module == "quad_sim_node.node"
    assert vehicles.resolve("mujoco").module == "quad_sim_node.mujoco_node"
    spec = vehicles.resolve(__file__)  # a .py path runs with this Python
    assert spec.argv[-1] == __file__ and spec.name == vehicles.VEHICLE_NODE
    with pytest.raises(ParamError, match="--vehicle nope: not a known vehicle"):
        vehicles.resolve("nope")
    assert vehicles.optional_topics(vehicles.resolve("mujoco")) == ()
    assert "payload/mass" in vehicles.optional_topics(vehicles.resolve("template"))


def test_vehicle_entry_points(monkeypatch):
    """A distribution's ``quad_control.vehicles`` entry point: module:function runs main()."""
    from importlib.metadata import EntryPoint

    eps = {"px4": EntryPoint("px4", "my_bridge.node:main", vehicles.ENTRY_POINT_GROUP),
           "bare": EntryPoint("bare", "my_bridge.bare", vehicles.ENTRY_POINT_GROUP)}
    monkeypatch.setattr(vehicles, "_entry_points", lambda: eps)
    spec = vehicles.resolve("px4")
    assert spec.argv[1:] == ["-c", "import sys; from my_bridge.node import main as m; "
                                   "sys.exit(m())"]
    assert vehicles.resolve("bare").module == "my_bridge.bare"
    assert vehicles.resolve("bare").argv is None
    assert "px4" in vehicles.known()


def _samples(sc_name, flip_thrust=False, frame="world"):
    """Odometry of our plant answering the checker's programme, as the checker would see it."""
    sc = scenario.load(sc_name)
    veh = sc.vehicle
    st = plant.initial_state(veh, sc.payload.initial_kg)
    m, g = st.mass_kg(veh), veh.gravity_m_s2
    out = []
    for k in range(800):
        t_ns = k * 2_000_000
        x = st.x
        out.append(vc.Sample(t_ns, t_ns, frame, "base_link", tuple(x[0:3]),
                             quaternion_from_euler(*x[6:9]), world_to_body(x[6:9], x[3:6]),
                             tuple(x[9:12])))
        thrust, tau = m * g, (0.0, 0.0, 0.0)
        for _, a, b, kk, tq in vc.PROGRAMME:
            if a <= t_ns * 1e-9 + 1e-12 < b:
                thrust, tau = kk * m * g, tq
                break
        for _ in range(2):
            st, _ = plant.step(st, -thrust if flip_thrust else thrust, tau, 1e-3, veh,
                               sc.disturbances)
    return out, m, st.inertia[0:3], g


@pytest.mark.parametrize("case,failed", [
    ("ok", []),
    ("flip", ["hover (thrust m g: holds)", "thrust step (+z body force: accelerates up)"]),
    ("frame", ["frames"]),
])
def test_analysis_items(case, failed):
    s, m, inertia, g = _samples("check", flip_thrust=case == "flip",
                                frame="map" if case == "frame" else "world")
    rep = vc.Report("offline")
    vc.analyse(rep, s, rate_hz=500, mass_kg=m, inertia=inertia, g=g, realtime=False,
               mass_source="test")
    print(rep.format())
    assert rep.failed() == failed
    if case == "ok":
        assert "ratio 1.000" in rep.item("thrust step (+z body force: accelerates up)").detail


def test_analysis_rejects_wrong_rate_and_nan():
    s, m, inertia, g = _samples("check")
    rep = vc.Report("offline")
    vc.analyse(rep, s, rate_hz=250, mass_kg=m, inertia=inertia, g=g, realtime=False,
               mass_source="test")
    assert rep.failed() == ["odom rate"]
    bad = s[:100] + [vc.Sample(s[100].t_ns, s[100].t_ns, "world", "base_link",
                               (math.nan, 0.0, 0.0), s[100].quat, s[100].v_body,
                               s[100].w_body)] + s[101:]
    rep = vc.Report("offline")
    vc.analyse(rep, bad, rate_hz=500, mass_kg=m, inertia=inertia, g=g, realtime=False,
               mass_source="test")
    assert "finite values" in rep.failed()


def test_analysis_names_a_stalled_vehicle():
    """A 60 ms gap in the odometry (a stalled realtime vehicle) inside the yaw windows: the
    response cannot be judged, and `odom continuity` says where."""
    s, m, inertia, g = _samples("check")
    stalled = [x for x in s if not (1.22e9 < x.t_ns < 1.28e9)]
    rep = vc.Report("offline")
    vc.analyse(rep, stalled, rate_hz=500, mass_kg=m, inertia=inertia, g=g, realtime=False,
               mass_source="test")
    assert rep.failed() == ["odom continuity"]
    assert "yaw+" in rep.item("odom continuity").detail
