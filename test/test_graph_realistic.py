"""The paper scenario on the realistic vehicle (config/scenarios/realistic.yaml) through the full
node graph: the acceptance figures, and agreement with the in-process run.

The run stops at 86 s: just past the 5 s transient window of the 80 s release, the hardest event
(the mass falls 3.9x). Noise, gusts and delay come from seeded generators drawn in the same order
in the graph and in-process, so the two runs are the same computation; what differs is float
rounding (odometry passes through a quaternion and the body frame, the fed-forward mass step
is a difference of reported masses), so positions agree to within a micrometre (asserted), not
bit for bit.
"""

import numpy as np
import pytest

from quad_sitl import metrics, scenario, sim
from quad_sitl.testing import run_scenario

pytestmark = pytest.mark.graph

DURATION_S = 86.0


@pytest.fixture(scope="module")
def realistic_graph():
    res = run_scenario("realistic", duration_s=DURATION_S)
    assert res.exit_code == 0, res.reason
    return res


@pytest.fixture(scope="module")
def realistic_inprocess():
    sc = scenario.load("realistic")
    tr = sim.run(sc, duration_s=DURATION_S)
    return metrics.compute_for(tr.data, [e.t_s for e in sc.events], sc.metrics), tr


def test_realistic_graph_meets_the_figures(realistic_graph):
    res = realistic_graph.results
    ss = res["steady_state"]
    for a in "xyz":
        assert np.isfinite(ss["max_abs_error_m"][a]) and ss["max_abs_error_m"][a] <= 0.05
    release = [ev for ev in res["mass_events"] if abs(ev["t_s"] - 80.0) < 1e-6]
    assert len(release) == 1
    assert release[0]["transient_max_abs_error_m"]["z"] <= 0.5
    assert len(realistic_graph.data["t_s"]) >= int(DURATION_S * 100) - 1  # every tick carried


def test_realistic_graph_agrees_with_the_in_process_run(realistic_graph, realistic_inprocess):
    r_in, tr = realistic_inprocess
    d = realistic_graph.data
    n = len(d["t_s"])
    np.testing.assert_array_equal(d["t_s"], tr["t_s"][:n])
    for a in "xyz":
        np.testing.assert_allclose(d[f"{a}_m"], tr[f"{a}_m"][:n], rtol=0, atol=1e-6)
    np.testing.assert_allclose(d["mass_est_kg"], tr["mass_est_kg"][:n], rtol=0, atol=1e-6)
    g, i = realistic_graph.results["steady_state"], r_in["steady_state"]
    for a in "xyz":
        assert g["max_abs_error_m"][a] == pytest.approx(i["max_abs_error_m"][a], abs=1e-6)
