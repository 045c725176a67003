"""A user's own node started beside ours, in the same private domain: its output and topic."""

import sys
from pathlib import Path

from quad_sitl.pytest_plugin import Process

HERE = Path(__file__).resolve().parent


def test_my_node_republishes_the_altitude(launch_graph):
    mine = Process("altitude_node", cmd=[sys.executable, str(HERE / "altitude_node.py")])
    # topics=: subscribed before anything starts; ready once it has a publisher (ReadyToTest)
    g = launch_graph("paper", duration_s=4.0, processes=[mine],
                     topics={"altitude": "std_msgs/msg/Float64"})
    g.proc_output.wait_for("altitude_node", r"altitude_node: up", timeout=30)
    got = g.wait_for_topics(["altitude"], count=50, timeout=60)
    assert all(abs(m.data) < 10.0 for m in got["/quad/altitude"])
    g.run_to_end()
    g.assert_exit_codes()                     # ours and yours: 0 (yours ends on SIGINT)
    # not in lockstep with the graph (it does not hold up the ticks): it hears what it can
    assert len(g.history("altitude")) >= 50
