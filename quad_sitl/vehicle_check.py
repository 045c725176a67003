"""``quad-sitl check-vehicle``: the conformance kit of the vehicle-bridge contract.

Joins a running vehicle's ROS domain and namespace (docs/interfaces.md, "Vehicle bridge"), acts as
its controller for a short wrench programme and prints a PASS/FAIL line per item of the contract:

* graph: every item of the contract table (quad_common.ros.contract.VEHICLE, the same table
  the launcher waits for): a required one present with its type and a QoS that matches the
  controllers' end in the mode (``odom`` reliable in lockstep; ``wrench_cmd`` read best effort
  in realtime, as the ADRC writes it), an optional one SKIPped when absent, checked when
  present, a forbidden one (``/clock`` in realtime) absent;
* odometry: ``header.frame_id`` ``world`` and ``child_frame_id`` ``base_link``, every number
  finite, a unit quaternion, stamps strictly increasing (an identical re-send of a lockstep tick
  is allowed), the stamp period equal to the configured inner rate (``--rate-hz``, default the
  scenario's), and in realtime the stamp latency within the budget;
* response (the vehicle moves the right way, REP 103: z up, FLU body): with no thrust it falls at
  g; with the hover thrust m·g it holds; a thrust step accelerates it up by ΔT/m; a roll, pitch
  and yaw torque step each turns it the right way about the right axis at τ/I.

In lockstep the vehicle waits for the wrench of each tick: the checker answers every ``odom``
with the wrench of the programme, stamped like it (as the ADRC does). In realtime it does the
same, which is a wrench at the odometry rate, published best effort as the ADRC does. Lockstep
or realtime is detected (``--mode``, default auto): a vehicle that publishes ``/clock`` stamps
in simulation time.

The programme (seconds from the first odometry): 0-0.2 no thrust; 0.2-0.5 hover; 0.5-0.7 thrust
+20 %; 0.7-0.8 hover; then per axis roll, pitch, yaw 0.1 s of +τ0 and 0.1 s of −τ0 (the pair
leaves the vehicle at rest in rate, and their difference cancels any slowly varying disturbance
torque); 1.4-1.5 hover. Accelerations are least-squares slopes of the world velocity (from the
body twist and the pose) and of the body rates over each window, its first 20 ms left out.
Mass and inertia come from ``payload/mass`` and ``payload/inertia`` when the vehicle publishes
them, else from the scenario's vehicle and initial payload.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from dataclasses import dataclass, field

from quad_common.frames import rotate
from quad_sim_node.core import plant
from quad_sitl import attitude_check
from quad_sitl import scenario as scenario_mod
from quad_sitl.launch import graph as graph_mod
from quad_sitl.launch import vehicles
from quad_sitl.launch.graph import domain_from_env
from quad_sitl.launch.specs import node_specs

G_TOL = 0.10  #: free fall and hover: |a - expected| <= 10 % of g (a 1 N wind on 3.9 kg is 2.6 %)
RATIO_RANGE = (0.8, 1.25)  #: thrust step: measured / expected acceleration
ANG_RATIO_RANGE = (0.7, 1.4)  #: torque steps: measured / expected angular acceleration
CROSS_MAX = 0.3  #: torque steps: the other two axes' |alpha| below this fraction of the main one
RATE_TOL = 0.05  #: odometry stamp period within 5 % of the configured one
LATENCY_BUDGET_S = 0.020  #: realtime: median (receipt - stamp) of odometry
TAU0_NM = 0.05  #: torque step size

#: (name, start_s, end_s, thrust as a multiple of m g, torque (N m))
PROGRAMME = (
    ("free_fall", 0.0, 0.2, 0.0, (0.0, 0.0, 0.0)),
    ("hover", 0.2, 0.5, 1.0, (0.0, 0.0, 0.0)),
    ("thrust_step", 0.5, 0.7, 1.2, (0.0, 0.0, 0.0)),
    ("hover2", 0.7, 0.8, 1.0, (0.0, 0.0, 0.0)),
    ("roll+", 0.8, 0.9, 1.0, (TAU0_NM, 0.0, 0.0)),
    ("roll-", 0.9, 1.0, 1.0, (-TAU0_NM, 0.0, 0.0)),
    ("pitch+", 1.0, 1.1, 1.0, (0.0, TAU0_NM, 0.0)),
    ("pitch-", 1.1, 1.2, 1.0, (0.0, -TAU0_NM, 0.0)),
    ("yaw+", 1.2, 1.3, 1.0, (0.0, 0.0, TAU0_NM)),
    ("yaw-", 1.3, 1.4, 1.0, (0.0, 0.0, -TAU0_NM)),
    ("hover3", 1.4, 1.5, 1.0, (0.0, 0.0, 0.0)),
)
SKIP_S = 0.02


@dataclass
class Item:
    name: str
    ok: bool
    detail: str
    optional: bool = False  #: a SKIP (not published, optional) rather than a PASS


@dataclass
class Report:
    vehicle: str
    items: list = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(i.ok for i in self.items)

    def item(self, name) -> Item:
        for i in self.items:
            if i.name == name:
                return i
        raise KeyError(name)

    def failed(self) -> list:
        return [i.name for i in self.items if not i.ok]

    def add(self, name, ok, detail, optional=False):
        self.items.append(Item(name, bool(ok), detail, optional))

    def format(self) -> str:
        w = max(len(i.name) for i in self.items) if self.items else 10
        lines = [f"check-vehicle: {self.vehicle}"]
        for i in self.items:
            tag = "SKIP" if i.optional and i.ok else ("PASS" if i.ok else "FAIL")
            lines.append(f"  {tag}  {i.name:<{w}}  {i.detail}")
        n_fail = sum(not i.ok for i in self.items)
        lines.append(f"check-vehicle: {'PASS' if not n_fail else 'FAIL'} "
                     f"({len(self.items) - n_fail} of {len(self.items)} items pass"
                     + (f"; failed: {', '.join(self.failed())})" if n_fail else ")"))
        return "\n".join(lines)


# ------------------------------------------------------------------------- analysis (no ROS)
def _slope(ts, ys):
    n = len(ts)
    if n < 3:
        return math.nan
    mt = sum(ts) / n
    my = sum(ys) / n
    den = sum((t - mt) ** 2 for t in ts)
    return sum((t - mt) * (y - my) for t, y in zip(ts, ys)) / den if den > 0 else math.nan


@dataclass
class Sample:
    t_ns: int
    wall_ns: int
    frame_id: str
    child_frame_id: str
    pos: tuple
    quat: tuple  #: (w, x, y, z)
    v_body: tuple
    w_body: tuple


def window(samples, t0_ns, name):
    """The samples of programme window ``name`` (its first SKIP_S left out), times in s."""
    for n, a, b, _, _ in PROGRAMME:
        if n == name:
            lo, hi = t0_ns + int((a + SKIP_S) * 1e9), t0_ns + int(b * 1e9)
            return [s for s in samples if lo < s.t_ns <= hi]
    raise KeyError(name)


def accel_w(samples, t0_ns, name):
    """World-frame linear acceleration (m/s^2) over window ``name``."""
    return accel_of(window(samples, t0_ns, name), t0_ns)


def accel_of(ws, t0_ns):
    """World-frame linear acceleration (m/s^2): the velocity's slope over the samples ``ws``."""
    ts = [(s.t_ns - t0_ns) * 1e-9 for s in ws]
    vw = [rotate(s.quat, s.v_body) for s in ws]
    return tuple(_slope(ts, [v[i] for v in vw]) for i in range(3))


def alpha_b(samples, t0_ns, name):
    """Body angular acceleration (rad/s^2) over window ``name``."""
    ws = window(samples, t0_ns, name)
    ts = [(s.t_ns - t0_ns) * 1e-9 for s in ws]
    return tuple(_slope(ts, [s.w_body[i] for s in ws]) for i in range(3))


def analyse(rep: Report, samples, *, rate_hz, mass_kg, inertia, g, realtime, mass_source,
            world_frame="world", body_frame="base_link", accepts="wrench"):
    """The odometry and response items from the received samples (appended to ``rep``);
    ``accepts``: the vehicle's command interface (``attitude``: the response items of
    quad_sitl.attitude_check)."""
    if not samples:
        rep.add("odom received", False, "no odometry received")
        return
    rep.add("odom received", True, f"{len(samples)} messages")
    bad = {(s.frame_id, s.child_frame_id) for s in samples} - {(world_frame, body_frame)}
    rep.add("frames", not bad, f"frame_id '{world_frame}', child_frame_id '{body_frame}'"
            if not bad else "expected frame_id 'world', child_frame_id 'base_link'; got "
            + ", ".join(f"'{a}'/'{b}'" for a, b in sorted(bad)))
    nonfinite = [s.t_ns for s in samples
                 if not all(math.isfinite(v) for v in s.pos + s.quat + s.v_body + s.w_body)]
    rep.add("finite values", not nonfinite, "every pose and twist value finite" if not nonfinite
            else f"{len(nonfinite)} messages with NaN/inf, first at stamp "
            f"{nonfinite[0] * 1e-9:.3f} s")
    worst_q = max(abs(math.sqrt(sum(c * c for c in s.quat)) - 1.0) for s in samples
                  if all(math.isfinite(c) for c in s.quat)) if not nonfinite else math.nan
    rep.add("unit quaternion", worst_q <= 1e-6, f"max | |q| - 1 | = {worst_q:.1e} (<= 1e-6)")
    # stamps: strictly increasing, except an identical re-send of the same tick
    back = 0
    uniq = [samples[0]]
    for s in samples[1:]:
        last = uniq[-1]
        if s.t_ns > last.t_ns:
            uniq.append(s)
        elif not (s.t_ns == last.t_ns and s.pos == last.pos and s.quat == last.quat):
            back += 1
    rep.add("stamps increasing", back == 0,
            "strictly increasing (re-sends of a tick identical)" if back == 0
            else f"{back} stamps not after the previous one")
    dts = sorted(b.t_ns - a.t_ns for a, b in zip(uniq, uniq[1:]))
    if dts:
        med = dts[len(dts) // 2] * 1e-9
        want = 1.0 / rate_hz
        rep.add("odom rate", abs(med - want) <= RATE_TOL * want,
                f"median stamp period {med * 1e3:.3f} ms, configured {want * 1e3:.3f} ms "
                f"({rate_hz:g} Hz, ±{RATE_TOL:.0%})")
    if realtime:
        lat = sorted((s.wall_ns - s.t_ns) * 1e-9 for s in uniq)
        med = lat[len(lat) // 2]
        rep.add("stamp latency", abs(med) <= LATENCY_BUDGET_S,
                f"median receipt - stamp {med * 1e3:.1f} ms (budget "
                f"{LATENCY_BUDGET_S * 1e3:g} ms)")
    t0 = uniq[0].t_ns
    if accepts == "attitude":
        return attitude_check.analyse(rep, uniq, t0, mass_kg=mass_kg, g=g, accel_w=accel_of,
                                      G_TOL=G_TOL, RATIO_RANGE=RATIO_RANGE,
                                      mass_source=mass_source)
    end = t0 + int(PROGRAMME[-1][2] * 1e9)
    if uniq[-1].t_ns < end:
        rep.add("wrench response", False, f"odometry stopped at "
                f"{(uniq[-1].t_ns - t0) * 1e-9:.3f} s of the {PROGRAMME[-1][2]:g} s programme "
                "(does the vehicle take wrench_cmd?)")
        return
    # every window needs odometry over most of it: a vehicle that stalls (realtime: a gap in
    # its stamps) cannot be judged on its response, and says so
    thin = []
    for name, a, b, _, _ in PROGRAMME:
        n = len(window(uniq, t0, name))
        want = (b - a - SKIP_S) * rate_hz
        if n < 0.5 * want:
            thin.append(f"{name} {n}/{want:.0f}")
    gap = max((b.t_ns - a.t_ns for a, b in zip(uniq, uniq[1:])), default=0) * 1e-9
    rep.add("odom continuity", not thin,
            f"largest stamp gap {gap * 1e3:.1f} ms" + ("" if not thin else
            "; too few messages in the programme's windows (received/expected): "
            + ", ".join(thin)))
    if thin:
        return
    a_ff = accel_w(uniq, t0, "free_fall")
    rep.add("gravity (no thrust: falls at g, z up)",
            abs(a_ff[2] + g) <= G_TOL * g and math.hypot(a_ff[0], a_ff[1]) <= G_TOL * g,
            f"a = ({a_ff[0]:+.2f}, {a_ff[1]:+.2f}, {a_ff[2]:+.2f}) m/s², expected (0, 0, "
            f"{-g:.2f})")
    attitude_check.hover_and_thrust_step(
        rep, accel_w(uniq, t0, "hover"), accel_w(uniq, t0, "thrust_step"), mass_kg=mass_kg,
        g=g, mass_source=mass_source, G_TOL=G_TOL, RATIO_RANGE=RATIO_RANGE,
        hover_what="thrust m g", step_what="+z body force")
    for axis, name, letter in ((0, "roll", "p"), (1, "pitch", "q"), (2, "yaw", "r")):
        ap = alpha_b(uniq, t0, f"{name}+")
        am = alpha_b(uniq, t0, f"{name}-")
        alpha = tuple(0.5 * (x - y) for x, y in zip(ap, am))
        want = TAU0_NM / inertia[axis]
        ratio = alpha[axis] / want
        cross = max(abs(alpha[i]) for i in range(3) if i != axis)
        ok = (ANG_RATIO_RANGE[0] <= ratio <= ANG_RATIO_RANGE[1]
              and cross <= CROSS_MAX * abs(alpha[axis]))
        rep.add(f"torque step {name} (+tau_{'xyz'[axis]}: +{letter})", ok,
                f"alpha = ({alpha[0]:+.2f}, {alpha[1]:+.2f}, {alpha[2]:+.2f}) rad/s², expected "
                f"{want:+.2f} about {'xyz'[axis]} (τ/I), ratio {ratio:.3f} in "
                f"[{ANG_RATIO_RANGE[0]:g}, {ANG_RATIO_RANGE[1]:g}], cross-axis "
                f"{cross:.2f} <= {CROSS_MAX:g}·|alpha|")


# ------------------------------------------------------------------------------- ROS side
def _stamp_ns(st):
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


class _Checker:
    """The checker node: answers each odometry message with the programme's wrench, on the
    topics and with the QoS the controllers use in ``mode`` (quad_common.ros.contract): in
    realtime the ADRC publishes ``wrench_cmd`` best effort, so a vehicle that reads it reliable
    gets nothing here either."""

    def __init__(self, node, namespace, g, mode="lockstep"):
        from geometry_msgs.msg import InertiaStamped, WrenchStamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64

        from quad_common.ros import interface as q

        self.node, self.ns, self.g, self.mode = node, namespace, g, mode
        self.topic = {n: q.resolve(namespace, n) for n in
                      (q.ODOM, q.WRENCH_CMD, q.PAYLOAD_MASS, q.PAYLOAD_INERTIA)}
        self.samples: list[Sample] = []
        self.clock: list[int] = []
        self.mass = None
        self.inertia = None
        self.t0 = None
        self.mass_at_start = None
        self.done = threading.Event()
        self._Wrench = WrenchStamped
        # as the ADRC publishes it (lockstep reliable, realtime best effort keep last 1)
        self.pub = node.create_publisher(WrenchStamped, self.topic[q.WRENCH_CMD],
                                         q.control_qos(mode))
        # as the controllers read it: lockstep reliable (a best-effort writer does not match),
        # realtime best effort (deeper than their keep last 1, so that the checker loses none)
        node.create_subscription(Odometry, self.topic[q.ODOM], self.on_odom,
                                 q.CONTROL_QOS if mode == "lockstep" and not
                                 q.realtime_reliable() else q.REALTIME_LISTENER_QOS)
        node.create_subscription(Clock, q.CLOCK, self.on_clock, q.CLOCK_QOS)
        node.create_subscription(Float64, self.topic[q.PAYLOAD_MASS], self.on_mass,
                                 q.TELEMETRY_QOS)
        node.create_subscription(InertiaStamped, self.topic[q.PAYLOAD_INERTIA], self.on_inertia,
                                 q.TELEMETRY_QOS)
        self.fallback_mass = None

    def on_clock(self, msg):
        self.clock.append(_stamp_ns(msg.clock))

    def on_mass(self, msg):
        self.mass = float(msg.data)

    def on_inertia(self, msg):
        i = msg.inertia
        self.inertia = (float(i.ixx), float(i.iyy), float(i.izz))

    def hover_mass(self):
        if self.mass_at_start is None:
            self.mass_at_start = (self.mass, "payload/mass") if self.mass is not None \
                else (self.fallback_mass, "the scenario")
        return self.mass_at_start

    def _record(self, msg) -> int:
        """Keep one odometry message as a Sample; its stamp (ns)."""
        t = _stamp_ns(msg.header.stamp)
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        tw = msg.twist.twist
        self.samples.append(Sample(t, time.time_ns(), msg.header.frame_id, msg.child_frame_id,
                                   (p.x, p.y, p.z), (o.w, o.x, o.y, o.z),
                                   (tw.linear.x, tw.linear.y, tw.linear.z),
                                   (tw.angular.x, tw.angular.y, tw.angular.z)))
        if self.t0 is None:
            self.t0 = t
        return t

    def on_odom(self, msg):
        t = self._record(msg)
        rel = (t - self.t0) * 1e-9
        thrust, tau = 0.0, (0.0, 0.0, 0.0)
        for _, a, b, k, tq in PROGRAMME:
            if a <= rel + 1e-12 < b:
                m, _src = self.hover_mass() if k > 0 else (0.0, "")
                thrust, tau = k * (m or 0.0) * self.g, tq
                break
        else:
            if rel >= PROGRAMME[-1][2]:
                m, _src = self.hover_mass()
                thrust = (m or 0.0) * self.g
                if rel >= PROGRAMME[-1][2] + 0.05:
                    self.done.set()
        w = self._Wrench()
        w.header.stamp = msg.header.stamp
        w.header.frame_id = "base_link"
        w.wrench.force.z = float(thrust)
        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = (float(v) for v in tau)
        self.pub.publish(w)


class _AttitudeChecker(_Checker):
    """The checker of an attitude-level vehicle: answers each odometry message with the
    setpoints of quad_sitl.attitude_check.PROGRAMME, as the ASMC publishes them."""

    def __init__(self, node, namespace, g, mode="lockstep"):
        from geometry_msgs.msg import QuaternionStamped, Vector3Stamped

        from quad_common.ros import interface as q

        super().__init__(node, namespace, g, mode)
        self._Q, self._V = QuaternionStamped, Vector3Stamped
        self.pub_att = node.create_publisher(
            QuaternionStamped, q.resolve(namespace, q.ATTITUDE_SETPOINT), q.control_qos(mode))
        self.pub_thr = node.create_publisher(
            Vector3Stamped, q.resolve(namespace, q.THRUST_SETPOINT), q.control_qos(mode))

    def on_odom(self, msg):
        t = self._record(msg)
        m, _src = self.hover_mass()
        quat, thrust, done = attitude_check.setpoint((t - self.t0) * 1e-9, m or 0.0, self.g)
        if done:
            self.done.set()
        a = self._Q()
        a.header.stamp = msg.header.stamp
        a.header.frame_id = "world"
        a.quaternion.w, a.quaternion.x, a.quaternion.y, a.quaternion.z = quat
        v = self._V()
        v.header.stamp = msg.header.stamp
        v.header.frame_id = "base_link"
        v.vector.z = float(thrust)
        self.pub_att.publish(a)
        self.pub_thr.publish(v)


def detect_interface(node, ns) -> str:
    """``attitude`` if the vehicle subscribes ``attitude_setpoint`` and not ``wrench_cmd``,
    else ``wrench`` (the capability it declares by its subscriptions)."""
    from quad_common.ros import contract as c
    from quad_common.ros import interface as q

    def has(name):
        return bool(c.vehicle_endpoints(node, c.item(name), ns))

    return "attitude" if has(q.ATTITUDE_SETPOINT) and not has(q.WRENCH_CMD) else "wrench"


def _graph_items(rep: Report, node, ns, mode="lockstep", flags=()):
    """One ``<topic> type`` item per item of the contract (quad_common.ros.contract.VEHICLE),
    and a ``<topic> QoS`` item for each that is present: compatible with the controllers' end
    in ``mode``. A missing optional item is a SKIP, a missing required one a FAIL."""
    from quad_common.ros import contract as c
    from quad_common.ros import interface as q

    for it in c.VEHICLE:
        topic = q.resolve(ns, it.name)
        eps = c.vehicle_endpoints(node, it, ns)
        need = it.need(mode, flags)
        verb = "published" if it.direction == c.PUBLISHES else "subscribed"
        if not eps:
            if need == c.REQUIRED:
                rep.add(f"{it.name} type", False, f"{topic}: not {verb} by the vehicle "
                        f"(required in {mode}; want {it.type})")
            else:
                rep.add(f"{it.name} type", True, f"not {verb} ({need} in {mode})",
                        optional=True)
            continue
        if need == c.FORBIDDEN:
            rep.add(f"{it.name} type", False, f"{topic}: {verb} by the vehicle, which {mode} "
                    "forbids (a realtime vehicle publishes no /clock)")
            continue
        types = sorted({e.topic_type for e in eps})
        rep.add(f"{it.name} type", types == [it.type],
                f"{topic}: {verb} as {', '.join(types)} (want {it.type})")
        peer = it.peer_qos(mode)
        got = sorted({c.describe_qos(e.qos_profile) for e in eps})
        ok = all(c.qos_compatible(e.qos_profile, peer) if it.direction == c.PUBLISHES
                 else c.qos_compatible(peer, e.qos_profile) for e in eps)
        side = "reader" if it.direction == c.PUBLISHES else "writer"
        rep.add(f"{it.name} QoS", ok,
                f"{', '.join(got)}: matches the controllers' {side} ({c.describe_qos(peer)}, "
                f"{mode})" if ok else f"{', '.join(got)}: does not match the controllers' "
                f"{side} ({c.describe_qos(peer)} in {mode})")


def detect_mode(node, ex, ns, timeout_s) -> str | None:
    """lockstep if the vehicle publishes /clock, realtime if not (once its odom is discovered
    and 0.5 s more for the rest of its endpoints); None if no odom publisher shows up."""
    from quad_common.ros import interface as q

    odom = q.resolve(ns, q.ODOM)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and node.count_publishers(odom) == 0:
        ex.spin_once(timeout_sec=0.05)
    if node.count_publishers(odom) == 0:
        return None
    settle = time.monotonic() + 0.5
    while time.monotonic() < settle:
        ex.spin_once(timeout_sec=0.05)
    return "lockstep" if node.count_publishers(q.CLOCK) else "realtime"


def check(namespace="/quad", *, domain_id=None, scenario=None, rate_hz=None,
          timeout_s=60.0, label=None, mode=None, accepts=None) -> Report:
    """Run the conformance check against the vehicle in ``namespace``; returns the Report.
    ``mode`` None: detected (lockstep if the vehicle publishes /clock); ``accepts`` None:
    detected (:func:`detect_interface`)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from quad_common.ros.runtime import make_executor

    sc = scenario_mod.load(scenario or "check")
    veh = sc.vehicle
    g = float(veh.gravity_m_s2)
    rate = float(rate_hz or sc.rates.inner_hz)
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    domain_id = domain_from_env(domain_id)
    rep = Report(label or f"namespace {ns or '/'}, ROS_DOMAIN_ID={domain_id or 0}")
    ctx = rclpy.context.Context()
    kw = {"domain_id": int(domain_id)} if domain_id is not None else {}
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO, **kw)
    node = rclpy.create_node("quad_vehicle_check", context=ctx)
    ex = make_executor(context=ctx)
    ex.add_node(node)
    try:
        t_begin = time.monotonic()
        from quad_common.ros import contract as c
        from quad_control.core import controllers

        found = detect_mode(node, ex, ns, timeout_s)
        mode = mode or found or "lockstep"
        lockstep = mode == "lockstep"
        accepts = accepts or detect_interface(node, ns)
        # the scenario's flags that make a contract row required (a controller waits for it)
        flags = c.scenario_flags(
            use_applied_torque=bool(controllers.attitude_law(sc.controller.attitude)
                                    .uses_applied_torque(sc.attitude_params)),
            feedforward_payload=bool(sc.feedforward_payload), accepts=accepts)
        topics = ("attitude_setpoint + thrust_setpoint" if accepts == "attitude"
                  else "wrench_cmd")
        rep.add("command interface", True, f"{accepts}: {topics}")
        chk = (_AttitudeChecker if accepts == "attitude" else _Checker)(node, ns, g, mode)
        st0 = plant.initial_state(veh, sc.payload.initial_kg, sc.payload.offset_b_m)
        chk.fallback_mass = float(st0.mass_kg(veh))
        deadline = t_begin + timeout_s
        graph_checked = False
        while time.monotonic() < deadline and not chk.done.is_set():
            ex.spin_once(timeout_sec=0.05)
            if not graph_checked and chk.samples:
                _graph_items(rep, node, ns, mode, flags)
                graph_checked = True
        if not graph_checked:
            _graph_items(rep, node, ns, mode, flags)
        inertia = chk.inertia or tuple(float(v) for v in st0.inertia[0:3])
        m, src = chk.mass_at_start or (chk.fallback_mass, "the scenario")
        analyse(rep, list(chk.samples), rate_hz=rate, mass_kg=m or 0.0, inertia=inertia,
                g=g, realtime=not lockstep, mass_source=src, accepts=accepts)
        if lockstep and chk.samples and chk.clock:
            clk = chk.clock
            mono = all(b >= a for a, b in zip(clk, clk[1:]))
            last = max(s.t_ns for s in chk.samples)
            rep.add("/clock advances with odom", mono and clk[-1] <= last,
                    f"{len(clk)} ticks, non-decreasing, latest {clk[-1] * 1e-9:.3f} s <= "
                    f"latest odom {last * 1e-9:.3f} s" if mono and clk[-1] <= last
                    else "/clock went back or ran ahead of odom")
        if chk.mass is not None:
            rep.add("payload/mass value", math.isfinite(chk.mass) and chk.mass > 0,
                    f"{chk.mass:g} kg")
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return rep


def main_check(namespace="/quad", *, domain_id=None, scenario=None, rate_hz=None,
               timeout_s=60.0, mode=None) -> int:
    """``quad-sitl check-vehicle``: :func:`check`, its report printed; the exit code."""
    rep = check(namespace, domain_id=domain_id, scenario=scenario, rate_hz=rate_hz,
                timeout_s=timeout_s, mode=mode)
    print(rep.format(), flush=True)
    return 0 if rep.passed else 1


# --------------------------------------------------------------------- the vehicle, alone
def vehicle_alone_graph(vehicle=None, scenario=None, *, namespace="/quad", domain_id=None,
                        mode="lockstep", duration_s=None, workdir=None, env=None, params=None):
    """A :class:`Graph` with only the vehicle process, its parameters set up for one external
    controller (a checker): one odometry and one /clock subscriber, no step timeout;
    ``params``: the vehicle's own parameters (``--vehicle-param``)."""
    path = str(scenario_mod.resolve(scenario or "check").resolve())
    sc = scenario_mod.load(path)
    spec = vehicles.resolve(vehicle) if vehicle is None or isinstance(vehicle, str) else vehicle
    specs = node_specs(sc, path, mode, duration_s or sc.duration_s,
                       expected_odom_subscribers=1,
                       expected_clock_subscribers=1 if mode == "lockstep" else 0,
                       step_timeout_s=3600.0, vehicle=spec)[:1]
    specs[0].params.update(params or {})
    return graph_mod.Graph(specs, namespace=namespace, domain_id=domain_id, workdir=workdir,
                           env=env)


def main_vehicle(vehicle=None, scenario="check", *, namespace="/quad", domain_id=None,
                 mode="lockstep", duration_s=None, workdir=None, params=None) -> int:
    """``quad-sitl vehicle``: start only the vehicle process; wait for Ctrl-C or its end."""
    g = vehicle_alone_graph(vehicle, scenario, namespace=namespace,
                            domain_id=domain_from_env(domain_id), mode=mode,
                            duration_s=duration_s, workdir=workdir, params=params)
    stop = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    g.start()
    p = g.procs[0]
    print(f"quad-sitl vehicle: {vehicle or 'sim'} (pid {p.pid}), {mode}, namespace "
          f"{g.namespace}, ROS_DOMAIN_ID={g.domain_id}, log {p.log_path}\n"
          f"  check it with: ROS_DOMAIN_ID={g.domain_id} quad-sitl check-vehicle --namespace "
          f"{g.namespace}", flush=True)
    code = 0
    try:
        while not stop.is_set():
            rc = p.popen.poll()
            if rc is not None:
                print(f"quad-sitl vehicle: the vehicle exited with code {rc}:\n{p.tail()}",
                      file=sys.stderr)
                code = 0 if rc == 0 else 1
                break
            stop.wait(0.2)
    finally:
        g.stop()
    return code
