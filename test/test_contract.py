"""The vehicle contract (quad_common/ros/contract.py) is the single source of truth: the document
shows the same table, the launcher waits for exactly its required part, the checks judge QoS the
way DDS matches it. No ROS graph here (fast)."""

from __future__ import annotations

import re
from pathlib import Path

from rclpy.qos import ReliabilityPolicy

from quad_common.ros import contract as c
from quad_common.ros import interface as q
from quad_sitl.launch import vehicles

DOC = Path(__file__).resolve().parents[1] / "docs" / "interfaces.md"


def _doc_rows():
    text = DOC.read_text()
    sec = text[text.index("## Vehicle bridge"):]
    sec = sec[:sec.index("\n## ", 5)]
    head = "| " + " | ".join(c.COLUMNS) + " | content |"
    assert head in sec, "the contract table's header is not in docs/interfaces.md"
    body = sec[sec.index(head):].splitlines()[2:]
    rows = []
    for line in body:
        if not line.startswith("|"):
            break
        cells = [x.strip() for x in line.strip().strip("|").split(" | ")]
        rows.append(tuple(cells[:len(c.COLUMNS)]))
    return rows


def test_document_and_table_agree():
    doc = _doc_rows()
    code = [tuple(r) for r in c.table_rows()]
    missing = [r for r in code if r not in doc]
    extra = [r for r in doc if r not in code]
    assert not missing and not extra, (
        "docs/interfaces.md (Vehicle bridge) and quad_common/ros/contract.py disagree:\n"
        f"in the code only: {missing}\nin the document only: {extra}")


def test_the_contract_uses_the_controllers_qos():
    """The QoS of each row is what the controllers' nodes use (interface.control_qos)."""
    for mode in c.MODES:
        assert c.item(q.ODOM).peer_qos(mode) == q.control_qos(mode)
        assert c.item(q.WRENCH_CMD).peer_qos(mode) == q.control_qos(mode)
    assert c.item(q.WRENCH_CMD).peer_qos("realtime").reliability == ReliabilityPolicy.BEST_EFFORT


def test_required_part():
    assert {i.name for i in c.required("lockstep")} == {q.ODOM, q.CLOCK, q.WRENCH_CMD}
    assert {i.name for i in c.required("realtime")} == {q.ODOM, q.WRENCH_CMD}
    # what a bridge need not publish, the launcher does not wait for: odom_outer and
    # /diagnostics among them (issue 13: "publishers not matched after 60 s: /quad/odom_outer")
    for mode in c.MODES:
        opt = vehicles.optional_topics(vehicles.resolve("template"), mode)
        assert q.ODOM_OUTER in opt and q.DIAGNOSTICS in opt and q.ODOM not in opt
    assert q.CLOCK not in vehicles.optional_topics(vehicles.resolve("template"), "lockstep")
    assert vehicles.optional_topics(vehicles.resolve("sim"), "lockstep") == ()


class _Ep:
    def __init__(self, type_, qos):
        self.topic_type, self.qos_profile, self.node_name = type_, qos, "quad_sim_node"


def test_problems_name_the_item():
    odom = c.item(q.ODOM)
    ok = _Ep("nav_msgs/msg/Odometry", q.CONTROL_QOS)
    assert c.problems(odom, "lockstep", [ok]) == []
    be = _Ep("nav_msgs/msg/Odometry", q.REALTIME_CONTROL_QOS)
    (p,) = c.problems(odom, "lockstep", [be])
    assert p.startswith("odom (publish, required in lockstep)") and "best effort" in p
    assert c.problems(odom, "realtime", [be]) == []
    (p,) = c.problems(odom, "lockstep", [_Ep("std_msgs/msg/String", q.CONTROL_QOS)])
    assert "type std_msgs/msg/String" in p
    (p,) = c.problems(odom, "lockstep", [])
    assert "not published" in p
    # the template's old defect: wrench_cmd read reliable in realtime never matches the ADRC
    wr = c.item(q.WRENCH_CMD)
    (p,) = c.problems(wr, "realtime", [_Ep("geometry_msgs/msg/WrenchStamped", q.CONTROL_QOS)])
    assert p.startswith("wrench_cmd (accept, required in realtime)") and "reliable" in p
    (p,) = c.problems(c.item(q.CLOCK), "realtime", [_Ep("rosgraph_msgs/msg/Clock",
                                                        q.CLOCK_QOS)])
    assert "forbidden" in p
    assert c.problems(c.item(q.ODOM_OUTER), "lockstep", []) == []


def test_contract_items_are_topics_of_the_interface():
    names = {n for n, _, _ in q.TOPICS}
    types = {n: t for n, t, _ in q.TOPICS}
    for it in c.VEHICLE:
        assert it.name in names and types[it.name] == it.type


def test_no_undocumented_vehicle_topic():
    """Every topic name the doc's Vehicle bridge table lists is a contract row."""
    doc = {r[0].strip("`") for r in _doc_rows()}
    assert doc == {i.name for i in c.VEHICLE}
    assert re.search(r"\*\*Start, run, end\.\*\*", DOC.read_text())
