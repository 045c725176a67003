"""A gain check: the paper scenario with your gains, flown through the four-process graph."""


def test_my_gains_hold_the_hover(launch_graph):
    g = launch_graph("paper", duration_s=6.0,
                     overrides={"asmc": {"k": [5.0, 5.0, 16.0]}})   # any scenario key
    g.wait_for_topics(["odom_outer", "attitude_setpoint"], count=10, timeout=60)
    res = g.run_to_end()                      # flies to 6 s, stops every process
    g.assert_exit_codes()                     # every process exited with 0
    assert res.exit_code == 0, res.reason
    assert abs(res.data["z_m"][-1] - res.data["z_ref_m"][-1]) < 0.05
