"""The loops' per-tick protocol is written once (quad_control.core.loops): the nodes, the
in-process runner and replay-check call it. Here: its rules against hand-worked cases, a rule
changed in the shared code is caught by replay-check of the committed reference bag (so the
check runs the nodes' logic, not a copy), and the nodes and runners really call the shared
functions (no second copy of a rule)."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

from quad_common.reference import Reference
from quad_control.core import controllers, loops

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "bags" / "reference" / "paper-35s"


def test_stamp_join():
    j = loops.StampJoin("a", "b")
    j.put("a", 10, "x")
    j.put("a", 20, "y")
    j.put("b", 20, 2.0)
    assert j.missing(10, ("a", "b")) == ["b"] and j.missing(20, ("a", "b")) == []
    j.prune("a", 20)
    assert j.get("a", 10) is None and j.get("a", 20) == "y" and j.has("b", 20)


def test_tick_rules():
    assert loops.setpoint_tick(30_008_000_000, 10_000_000) == 30_000_000_000
    assert loops.setpoint_tick(30_000_000_000, 10_000_000) == 30_000_000_000  # <= t, not < t
    assert loops.applied_tick(30_002_000_000, 2_000_000) == 30_000_000_000
    assert loops.outer_needs(True) == ("reference", "payload_mass")


def test_feedforward_steps_the_estimate_by_the_reported_change():
    law = controllers.position_law("asmc")
    p = law.params_cls()
    st = loops.outer_initial(law, p)
    m0 = st.law.mass_hat_kg
    st = loops.outer_feedforward(law, p, st, 3.875)  # the first report sets the reference
    assert st.law.mass_hat_kg == m0 and st.ff_mass_kg == 3.875
    st = loops.outer_feedforward(law, p, st, 2.375)  # a 1.5 kg release
    assert st.law.mass_hat_kg == pytest.approx(m0 - 1.5) and st.ff_mass_kg == 2.375


def test_outer_step_reports_the_state_it_used():
    law = controllers.position_law("asmc")
    p = law.params_cls()
    st = loops.outer_initial(law, p)
    ref = Reference((0.0, 0.0, 1.0), (0.0,) * 3, (0.0,) * 3)
    out, used, nxt = loops.outer_step(law, p, st, ref, (0.0, 0.0, 0.0), (0.0,) * 3, 0.01)
    assert used is st.law and nxt.law is not st.law
    assert loops.tracking_error(ref, (0.0, 0.0, 0.0)) == (0.0, 0.0, -1.0) == tuple(out.error_m)


def test_inner_loop_starts_from_the_first_attitude_and_waits_for_applied_torque():
    law = controllers.attitude_law("adrc")
    p = dataclasses.replace(law.params_cls(), use_applied_torque=True)
    inner = loops.InnerLoop(law, p, 0.002)
    assert not inner.needs_applied(None)
    out, st = inner.step(None, (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.0,) * 3, None)
    assert st.z1[0] == pytest.approx(0.1) and inner.needs_applied(st)


# -- replay-check runs the shared rules ----------------------------------------------------------
@pytest.fixture(scope="module")
def ref_source():
    pytest.importorskip("rclpy")
    from quad_sitl.bagtools import BagSource

    src = BagSource(REF)
    from quad_sitl.bagtools import replay

    src.load([src.topic(r) for r in (*replay.INPUTS, *replay.OUTPUTS)])
    return src


def _replay(src):
    from quad_sitl.bagtools import replay

    rep = replay.replay_cores(src, src.scenario())
    return {d.topic.rsplit("/quad/", 1)[1]: d for d in replay.compare(src, rep, 1e-9)}


def test_replay_of_the_reference_bag_passes(ref_source):
    assert all(d.ok for d in _replay(ref_source).values())


def test_a_changed_setpoint_rule_is_caught_by_replay_check(ref_source, monkeypatch):
    # the inner loop takes the setpoint of the outer tick *before* t: a one-line rule change
    monkeypatch.setattr(loops, "setpoint_tick", lambda t, outer: t - t % outer - outer)
    diffs = _replay(ref_source)
    assert not diffs["wrench_cmd"].ok and diffs["attitude_setpoint"].ok


def test_a_changed_telemetry_rule_is_caught_by_replay_check(ref_source, monkeypatch):
    real = loops.outer_step

    def reports_the_next_state(law, params, st, *args):  # telemetry of the state after the step
        out, _, nxt = real(law, params, st, *args)
        return out, nxt.law, nxt

    monkeypatch.setattr(loops, "outer_step", reports_the_next_state)
    diffs = _replay(ref_source)
    assert not diffs["inertia_estimate"].ok and diffs["attitude_setpoint"].ok


def test_a_changed_feedforward_rule_changes_the_runner(monkeypatch):
    # the feed-forward rule: a report of the mass is applied as a step of m_hat (the reference
    # bag flies without feed-forward, so check the rule on the in-process runner's path)
    from quad_sitl import scenario, sim

    sc = scenario.load("paper", {"feedforward_payload": True, "duration_s": 2.0,
                                 "payload": {"events": [{"t_s": 1.0, "delta_kg": -1.5}]}})
    a = sim.run(sc)
    monkeypatch.setattr(loops, "outer_feedforward", lambda law, p, st, m: st)
    b = sim.run(sc)
    assert (a["mass_est_kg"][-1] != b["mass_est_kg"][-1])


# -- no second copy of the rules -----------------------------------------------------------------
CALLERS = {
    "quad_control/nodes/asmc_position_node.py": {"outer_initial", "outer_feedforward",
                                                 "outer_step", "tracking_error", "StampJoin"},
    "quad_control/nodes/adrc_attitude_node.py": {"InnerLoop", "setpoint_tick", "applied_tick",
                                                 "StampJoin"},
    "quad_sitl/sim.py": {"outer_initial", "outer_feedforward", "outer_step", "InnerLoop"},
    "quad_sitl/bagtools/replay.py": {"outer_initial", "outer_feedforward", "outer_step",
                                     "tracking_error", "InnerLoop", "setpoint_tick",
                                     "applied_tick"},
}


@pytest.mark.parametrize("path", sorted(CALLERS))
def test_nodes_runner_and_replay_call_the_shared_loops(path):
    tree = ast.parse((ROOT / path).read_text())
    called = {n.attr for n in ast.walk(tree)
              if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)
              and n.value.id == "loops"}
    assert CALLERS[path] <= called, f"{path} does not call loops.{CALLERS[path] - called}"
    # and holds no copy of the rules: no stamp arithmetic for the setpoint or applied tick
    src = (ROOT / path).read_text()
    assert "t_ns - t_ns % self.sp_period_ns" not in src and "t - t % sp_period_ns" not in src
    assert "t_ns - self.period_ns" not in src and "t - h_ns" not in src
