"""``quad-sitl replay-check BAG``: the recorded inputs through the controllers, in lockstep, and
their outputs compared with the recorded ones.

Default (in-process, fast): the recorded messages are decoded from their bytes with the nodes'
readers (quad_common.ros.convert) and every tick goes through the loops' protocol of
quad_control.core.loops -- the functions asmc_position_node and adrc_attitude_node call --
with the scenario's controllers (quad_control.core.controllers):

* outer loop, at every odometry stamped on an outer tick whose reference (same stamp) is in the
  bag; with ``feedforward_payload`` the recorded ``payload/inertia`` mass stamped t is fed
  forward first; the setpoint is the quaternion of (phi_d, theta_d, psi_d) and T_d, the
  telemetry that of the state the step used;
* inner loop, at every odometry: the setpoint of the latest outer tick <= t (the replayed one:
  the two loops are chained as in the graph), the state started from the first attitude, and,
  for an estimator fed the applied torque (``adrc.use_applied_torque``), the recorded
  ``wrench_applied`` stamped t - 1/inner_hz. The bag must then hold that topic (a clear error
  names it otherwise).

So a rule changed in the loops changes the nodes and this check alike: replay-check tests the
nodes' logic, not a copy of it.

``--nodes``: the real asmc_position_node and adrc_attitude_node processes, started with the
gains of the scenario; the recorded odometry (the recorded bytes) and references are published to
them in lockstep -- the next odometry only after the wrench_cmd of the previous one, references
0.2 s ahead as trajectory_node does, ``wrench_applied`` and ``payload/inertia`` before the
odometry they belong to as the simulator does -- and what they publish is compared the same way.

Both compare, per output topic in the bag (attitude_setpoint, thrust_setpoint, wrench_cmd,
inertia_estimate, asmc/sliding_surface, asmc/disturbance_estimate, tracking_error,
adrc/disturbance_estimate, adrc/euler_rate_setpoint), every recorded message with the replayed
one of the same stamp: equal when every field is within ``--tolerance`` (absolute, SI units;
default 1e-9; with the recorded gains the replay is bit-exact, the largest difference is 0).
When not, a readable diff names the topic, the first step that differs (index and stamp), the
recorded and replayed values of every field at that step, and the largest difference.
Exit 0 when all are equal, 1 when not, 2 on bad input.

The gains and rates are the scenario stored in the bag by ``run --record``; ``--scenario`` takes
another, and ``--set KEY=VALUE`` changes one gain (a changed gain must make the check fail).
"""

from __future__ import annotations

import dataclasses
import math
import os
import struct
import sys
import threading
import time
from dataclasses import dataclass, field

from quad_common.frames import quaternion_from_euler
from quad_common.params import ParamError
from quad_common.ros import interface
from quad_common.ros.convert import (
    all_finite,
    odometry_state,
    peek_stamp_ns,
    quaternion_euler_wxyz,
    read_odometry,
    read_reference,
    read_wrench,
    stamp_to_ns,
)
from quad_control.core import controllers, loops
from quad_sitl.bag import BagError
from quad_sitl.bagtools.source import BagSource
from quad_sitl.overrides import apply_overrides

q = interface
#: Output topic -> (fields compared, how to read them from a message).
OUTPUTS = {
    q.ATTITUDE_SETPOINT: (("q.w", "q.x", "q.y", "q.z"), lambda m: (
        m.quaternion.w, m.quaternion.x, m.quaternion.y, m.quaternion.z)),
    q.THRUST_SETPOINT: (("thrust",), lambda m: (m.vector.z,)),
    q.WRENCH_CMD: (("force.z", "torque.x", "torque.y", "torque.z"), lambda m: (
        m.wrench.force.z, m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z)),
    q.INERTIA_ESTIMATE: (("m_hat",), lambda m: (m.inertia.m,)),
    q.SLIDING_SURFACE: (("s.x", "s.y", "s.z"), lambda m: (m.vector.x, m.vector.y, m.vector.z)),
    q.FORCE_DISTURBANCE_ESTIMATE: (("x", "y", "z"), lambda m: (m.vector.x, m.vector.y,
                                                                m.vector.z)),
    q.TRACKING_ERROR: (("e.x", "e.y", "e.z"), lambda m: (m.vector.x, m.vector.y, m.vector.z)),
    q.ESO_DISTURBANCE: (("roll", "pitch", "yaw"), lambda m: (m.vector.x, m.vector.y,
                                                              m.vector.z)),
    q.RATE_SETPOINT: (("roll", "pitch", "yaw"), lambda m: (m.vector.x, m.vector.y, m.vector.z)),
}
INPUTS = (q.ODOM, q.REFERENCE)


def vehicle_inputs(sc) -> tuple:
    """The vehicle streams besides odometry that the controllers of scenario ``sc`` wait for
    in lockstep: ``wrench_applied`` (an attitude estimator fed the applied torque, e.g. ADRC
    ``use_applied_torque``), ``payload/inertia`` (``feedforward_payload``)."""
    law = controllers.attitude_law(sc.controller.attitude)
    return (((q.WRENCH_APPLIED,) if law.uses_applied_torque(sc.attitude_params) else ())
            + ((q.PAYLOAD_INERTIA,) if sc.feedforward_payload else ()))


# -- in-process replay ---------------------------------------------------------------------------
@dataclass
class Replay:
    """Replayed outputs: topic (relative) -> {stamp_ns: tuple of field values}."""

    outputs: dict = field(default_factory=lambda: {k: {} for k in OUTPUTS})
    asmc_steps: int = 0
    adrc_steps: int = 0
    skipped: dict = field(default_factory=dict)  #: why inputs were not used -> count
    how: str = "in-process cores"


def _skip(rep, why):
    rep.skipped[why] = rep.skipped.get(why, 0) + 1


def replay_cores(src: BagSource, sc, position_params=None, attitude_params=None) -> Replay:
    """The controllers of ``sc`` driven by the bag's odometry and references (and the vehicle
    streams of :func:`vehicle_inputs`): each message decoded from its recorded bytes as the
    nodes decode it, each tick through quad_control.core.loops as the nodes step it."""
    rep = Replay()
    out = rep.outputs
    pos_law, ap, att_law, dp = sc.laws(position_params, attitude_params)
    rates = sc.rates
    outer_ns, inner_ns = rates.outer_ns, rates.inner_ns
    outer_dt_s = outer_ns * 1e-9  # as asmc_position_node: its period in integer ns
    inner = loops.InnerLoop(att_law, dp, 1.0 / float(rates.inner_hz))  # as adrc_attitude_node
    applied = {}  # stamp -> torque applied over [t, t + h] (an estimator fed the applied torque)
    if inner.uses_applied:
        for data in _by_stamp(src, q.WRENCH_APPLIED).values():
            t_ns, _, tq = read_wrench(data)
            applied[t_ns] = tuple(tq)
    masses = {}  # stamp -> the vehicle's total mass report (feedforward_payload)
    if sc.feedforward_payload:
        for _, m in src.decoded(src.topic(q.PAYLOAD_INERTIA)):
            masses.setdefault(stamp_to_ns(m.header.stamp), m.inertia.m)
    refs = {}
    for _, data in src.raw(src.topic(q.REFERENCE)):
        try:
            t_ns, ref = read_reference(data)
        except (ValueError, struct.error):
            _skip(rep, "reference rejected (as the node would)")
            continue
        refs[t_ns] = ref
    odom = _by_stamp(src, q.ODOM)
    o_state = loops.outer_initial(pos_law, ap)
    d_state = None
    sp = {}  # outer tick -> (eta_d, thrust), as the attitude node decodes them
    for t in sorted(odom):
        try:
            _, pos, quat, lin, ang = read_odometry(odom[t])
            meas = odometry_state(pos, quat, lin, ang)
        except (ValueError, struct.error):
            _skip(rep, "odometry rejected (as the node would)")
            continue
        if t % outer_ns == 0:
            ref = refs.get(t)
            if not all_finite(*meas[0], *meas[1]):
                _skip(rep, "odometry rejected (as the node would)")
            elif ref is None:
                _skip(rep, "outer tick without its reference in the bag")
            elif sc.feedforward_payload and t not in masses:
                _skip(rep, "outer tick without its payload/inertia in the bag")
            else:
                if sc.feedforward_payload:
                    o_state = loops.outer_feedforward(pos_law, ap, o_state, masses[t])
                o, used, o_state = loops.outer_step(pos_law, ap, o_state, ref, meas[0], meas[1],
                                                    outer_dt_s)
                rep.asmc_steps += 1
                w, x, y, z = quaternion_from_euler(o.roll_rad, o.pitch_rad, o.yaw_rad)
                s_vec, delta = controllers.position_telemetry(pos_law, o, used, ap)
                out[q.ATTITUDE_SETPOINT][t] = (float(w), float(x), float(y), float(z))
                out[q.THRUST_SETPOINT][t] = (float(o.thrust_n),)
                out[q.INERTIA_ESTIMATE][t] = (float(pos_law.mass_estimate_kg(used, ap)),)
                out[q.SLIDING_SURFACE][t] = tuple(float(v) for v in s_vec)
                out[q.FORCE_DISTURBANCE_ESTIMATE][t] = tuple(float(v) for v in delta)
                out[q.TRACKING_ERROR][t] = tuple(
                    float(v) for v in loops.tracking_error(ref, meas[0]))
                sp[t] = (quaternion_euler_wxyz(float(w), float(x), float(y), float(z)),
                         float(o.thrust_n))
        need = loops.setpoint_tick(t, outer_ns)
        if need not in sp:
            _skip(rep, "inner tick without the setpoint of its outer tick")
            continue
        eta_d, thrust = sp[need]
        tau_applied = None
        if inner.needs_applied(d_state):
            tau_applied = applied.get(loops.applied_tick(t, inner_ns))
            if tau_applied is None:
                _skip(rep, "inner tick without the wrench_applied before it in the bag")
                continue
        o, d_state = inner.step(d_state, eta_d, meas[2], meas[3], tau_applied)
        rep.adrc_steps += 1
        out[q.WRENCH_CMD][t] = (float(thrust), *(float(v) for v in o.tau_nm))
        if t % outer_ns == 0:
            d, r = controllers.attitude_telemetry(att_law, o)
            out[q.ESO_DISTURBANCE][t] = tuple(float(v) for v in d)
            out[q.RATE_SETPOINT][t] = tuple(float(v) for v in r)
    return rep


def _by_stamp(src: BagSource, rel: str) -> dict:
    """{stamp: CDR bytes} of a topic, the first message of each stamp (a re-sent tick repeats
    its stamp; the nodes answer it once)."""
    out = {}
    for _, data in src.raw(src.topic(rel)):
        out.setdefault(peek_stamp_ns(data), data)
    return out


# -- replay through the node processes -----------------------------------------------------------
def replay_nodes(src: BagSource, sc, asmc_p, adrc_p, domain_id=None, step_timeout_s=10.0,
                 progress=None) -> Replay:
    """The real controller processes fed in lockstep from the bag (see module doc)."""
    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock

    from quad_common.ros.convert import ns_to_stamp
    from quad_common.ros.runtime import make_executor, spin
    from quad_sitl.bag import get_message_class
    from quad_sitl.launch import graph as graph_mod

    sc2 = dataclasses.replace(sc, asmc=asmc_p, adrc=adrc_p)  # the gains as given
    specs = [s for s in graph_mod.node_specs(sc2, sc.source, "lockstep")
             if s.name in ("asmc_position_node", "adrc_attitude_node")]
    for s in specs:
        s.remaps = {}  # the bag's odom drives both (no odom_outer here, as with a bridge)
    ns = src.namespace

    def by_stamp(rel):
        return _by_stamp(src, rel)

    odom = by_stamp(q.ODOM)
    refs = sorted((peek_stamp_ns(d), d) for _, d in src.raw(src.topic(q.REFERENCE)))
    lead_ns = 200_000_000
    h_ns = sc.rates.inner_ns
    # vehicle stream -> {stamp: bytes}, published before the odometry they go with
    extra = {rel: by_stamp(rel) for rel in vehicle_inputs(sc2)}
    g = graph_mod.Graph(specs, namespace=ns, domain_id=domain_id)
    got = {k: [] for k in OUTPUTS}
    lock = threading.Lock()
    answered = threading.Condition(lock)
    last_wrench = [-1]

    def collector(rel):
        def cb(data):
            with lock:
                got[rel].append(bytes(data))
                if rel == q.WRENCH_CMD:
                    last_wrench[0] = max(last_wrench[0], peek_stamp_ns(data))
                    answered.notify_all()
        return cb

    rep = Replay(how="controller node processes")
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=g.domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = Node("quad_sitl_replay", namespace=ns, context=ctx)
    done = threading.Event()
    spinner = None
    try:
        pub_odom = node.create_publisher(get_message_class(src.types[src.topic(q.ODOM)]),
                                         q.ODOM, q.CONTROL_QOS)
        pub_ref = node.create_publisher(get_message_class(src.types[src.topic(q.REFERENCE)]),
                                        q.REFERENCE, q.CONTROL_QOS)
        pub_clock = node.create_publisher(Clock, q.CLOCK, q.CLOCK_QOS)
        pub_extra = {rel: node.create_publisher(get_message_class(src.types[src.topic(rel)]),
                                                rel, q.TELEMETRY_QOS) for rel in extra}
        for rel, type_str, qos in interface.TOPICS:
            if rel in OUTPUTS:
                node.create_subscription(get_message_class(type_str), rel, collector(rel), qos,
                                         raw=True)
        executor = make_executor(context=ctx)
        executor.add_node(node)
        spinner = threading.Thread(target=lambda: _quiet_spin(spin, executor, ctx, done),
                                   daemon=True)
        spinner.start()
        g.start()
        deadline = time.monotonic() + 60.0
        wrench = interface.resolve(ns, q.WRENCH_CMD)
        while not (node.count_subscribers(pub_odom.topic_name) >= 2
                   and node.count_subscribers(pub_ref.topic_name) >= 1
                   and node.count_publishers(wrench) >= 1
                   and all(node.count_subscribers(p.topic_name) >= 1 for p in pub_extra.values())
                   and all(node.count_publishers(interface.resolve(ns, r)) >= 1
                           for r in (q.ATTITUDE_SETPOINT, q.ESO_DISTURBANCE))):
            dead = g.dead()
            if dead:
                raise BagError(f"replay-check --nodes: {dead[0][0].spec.name} exited with code "
                               f"{dead[0][1]}: {dead[0][0].tail(3)}")
            if time.monotonic() > deadline:
                raise BagError("replay-check --nodes: the controller nodes did not come up")
            time.sleep(0.05)
        time.sleep(0.5)  # let the matched endpoints finish their handshakes
        r_i = 0
        clock = Clock()
        stamps = sorted(odom)
        for k, t in enumerate(stamps):
            while r_i < len(refs) and refs[r_i][0] <= t + lead_ns:
                pub_ref.publish(refs[r_i][1])
                r_i += 1
            if t % 50_000_000 == 0:
                ns_to_stamp(t, clock.clock)
                pub_clock.publish(clock)
            for rel, stamp in ((q.WRENCH_APPLIED, loops.applied_tick(t, h_ns)),
                               (q.PAYLOAD_INERTIA, t)):
                if rel in extra and stamp in extra[rel]:
                    pub_extra[rel].publish(extra[rel][stamp])
            sent = t0 = time.monotonic()
            with lock:
                pub_odom.publish(odom[t])
                while last_wrench[0] < t:
                    answered.wait(0.05)
                    now = time.monotonic()
                    if last_wrench[0] >= t:
                        break
                    dead = g.dead()
                    if dead:
                        raise BagError(f"replay-check --nodes: {dead[0][0].spec.name} exited "
                                       f"with code {dead[0][1]}")
                    if now - t0 > step_timeout_s:
                        _skip(rep, "odometry not answered (node waited for an input)")
                        break
                    if now - sent > 0.5:  # re-send, as the simulator does
                        sent = now
                        pub_odom.publish(odom[t])
            if progress is not None and k % 500 == 0:
                progress(k, len(stamps))
        time.sleep(0.3)
    finally:
        g.stop()
        done.set()
        if spinner is not None:
            spinner.join(timeout=2.0)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    types = {n: t for n, t, _ in interface.TOPICS}
    for rel, items in got.items():
        cls = get_message_class(types[rel])
        read = OUTPUTS[rel][1]
        for data in items:
            m = deserialize_message(data, cls)
            rep.outputs[rel].setdefault(stamp_to_ns(m.header.stamp),
                                        tuple(float(v) for v in read(m)))
    rep.asmc_steps = len(rep.outputs[q.ATTITUDE_SETPOINT])
    rep.adrc_steps = len(rep.outputs[q.WRENCH_CMD])
    return rep


def _quiet_spin(spin, executor, ctx, done):
    try:
        spin(executor, ctx, stop=done.is_set)
    except Exception:  # noqa: BLE001 - context shut down at the end
        pass


# -- comparison ----------------------------------------------------------------------------------
@dataclass
class TopicDiff:
    topic: str
    fields: tuple
    compared: int = 0
    differing: int = 0
    unmatched: int = 0  #: recorded messages with no replayed output at their stamp
    first: tuple | None = None  #: (step, t_ns, recorded, replayed)
    worst: tuple | None = None  #: (|diff|, field, t_ns)

    @property
    def ok(self):
        return self.differing == 0 and self.unmatched == 0 and self.compared > 0


def _close(a, b, tol):
    if math.isnan(a) and math.isnan(b):
        return True
    return abs(a - b) <= tol


def compare(src: BagSource, rep: Replay, tol: float):
    """One :class:`TopicDiff` per output topic present in the bag."""
    diffs = []
    for rel, (names, read) in OUTPUTS.items():
        full = src.topic(rel)
        if full not in src.types:
            continue
        d = TopicDiff(full, names)
        mine = rep.outputs[rel]
        recorded = src.decoded(full)
        steps = {t: i for i, t in enumerate(sorted({stamp_to_ns(m.header.stamp)
                                                     for _, m in recorded}))}
        for _, m in recorded:
            t = stamp_to_ns(m.header.stamp)
            want = tuple(float(v) for v in read(m))
            have = mine.get(t)
            if have is None:
                d.unmatched += 1
                continue
            d.compared += 1
            bad = [(abs(a - b), names[i]) for i, (a, b) in enumerate(zip(want, have))
                   if not _close(a, b, tol)]
            if bad:
                d.differing += 1
                if d.first is None:
                    d.first = (steps[t], t, want, have)
                big = max(bad)
                if d.worst is None or big[0] > d.worst[0]:
                    d.worst = (big[0], big[1], t)
        diffs.append(d)
    return diffs


def _fmt(v):
    return f"{v:.12g}"


def format_diffs(diffs, tol) -> list[str]:
    lines = []
    w = max(len(d.topic) for d in diffs) if diffs else 10
    for d in diffs:
        if d.ok:
            lines.append(f"  {d.topic:<{w}s}  {d.compared:6d} compared  equal")
            continue
        if d.compared == 0:
            lines.append(f"  {d.topic:<{w}s}  nothing to compare ({d.unmatched} recorded "
                         "messages, no replayed output at their stamps)")
            continue
        status = f"{d.differing} of {d.compared} DIFFER"
        if d.unmatched:
            status += f", {d.unmatched} recorded without a replayed counterpart"
        lines.append(f"  {d.topic:<{w}s}  {d.compared:6d} compared  {status}")
        if d.first is not None:
            step, t, want, have = d.first
            lines.append(f"      first difference at step {step} (stamp t = {t * 1e-9:.3f} s):")
            lines.append(f"      {'field':<10s}{'recorded':>22s}{'replayed':>22s}{'|diff|':>12s}")
            for name, a, b in zip(d.fields, want, have):
                mark = "" if _close(a, b, tol) else "   <-"
                lines.append(f"      {name:<10s}{_fmt(a):>22s}{_fmt(b):>22s}"
                             f"{abs(a - b):>12.3g}{mark}")
            big, fname, tw = d.worst
            lines.append(f"      largest |diff| {big:.3g} ({fname} at t = {tw * 1e-9:.3f} s)")
    return lines


def main_replay_check(bag, *, scenario=None, overrides=(), tolerance=1e-9, nodes=False,
                      namespace=None, domain_id=None) -> int:
    """``quad-sitl replay-check``: ``overrides`` are ``--set`` items (quad_sitl.overrides),
    ``nodes`` runs the node processes (in ``domain_id``, default $ROS_DOMAIN_ID); prints the
    result, returns the exit code."""
    src = BagSource(bag, namespace=namespace)
    if src.truncated:
        print(f"quad-sitl replay-check: warning: bag {src.path} is truncated "
              f"({'; '.join(src.problems)}): checking its complete messages", file=sys.stderr)
    types = src.interface_topics()
    src.require(INPUTS, "replay-check")
    if not any(src.topic(r) in types for r in OUTPUTS):
        raise BagError(f"bag {src.path} has no controller output topic to compare")
    sc = src.scenario(scenario)
    if sc is None:
        raise BagError(f"bag {src.path} does not say which gains it was flown with "
                       "(no quad_sitl.scenario_config): pass --scenario")
    if src.custom.get("quad_sitl.mode", "lockstep") != "lockstep":
        raise BagError(f"bag {src.path} is a realtime recording: replay-check needs lockstep")
    asmc_p, adrc_p = apply_overrides(sc.asmc, sc.adrc, overrides)
    tol = float(tolerance)
    if not (tol >= 0.0):
        raise ParamError(f"--tolerance {tolerance!r}: must be >= 0")
    extra = vehicle_inputs(dataclasses.replace(sc, asmc=asmc_p, adrc=adrc_p))
    src.require(extra, f"replay-check with the {sc.name} gains")
    src.load([src.topic(r) for r in (*INPUTS, *extra, *OUTPUTS)])
    t0 = time.perf_counter()
    if nodes:
        domain = domain_id
        if domain is None and os.environ.get("ROS_DOMAIN_ID"):
            domain = int(os.environ["ROS_DOMAIN_ID"])
        rep = replay_nodes(src, sc, asmc_p, adrc_p, domain_id=domain)
    else:
        rep = replay_cores(src, dataclasses.replace(sc, asmc=asmc_p, adrc=adrc_p))
    wall = time.perf_counter() - t0
    diffs = compare(src, rep, tol)
    changed = f", with {', '.join(overrides)}" if overrides else ""
    print(f"replay-check {src.path}: {sc.name} gains{changed}; {rep.asmc_steps} ASMC and "
          f"{rep.adrc_steps} ADRC steps through the {rep.how} in {wall:.1f} s; "
          f"tolerance {tol:g} (absolute)")
    for why, n in sorted(rep.skipped.items()):
        print(f"  note: {n} x {why}")
    for line in format_diffs(diffs, tol):
        print(line)
    ok = all(d.ok for d in diffs)
    bad = [d.topic for d in diffs if not d.ok]
    print("replay-check: PASS: every recorded output is reproduced" if ok else
          f"replay-check: FAIL: {', '.join(bad)} differ from the recording")
    return 0 if ok else 1
