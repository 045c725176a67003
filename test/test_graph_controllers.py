"""Every controller pairing through the node graph equals its in-process run (issue 16, item 5).

A short paper scenario (4 s of the take-off's climb) flown by each pairing with its laws'
default gains, through the four processes in lockstep, against quad_sitl.sim.run of the same
file. The
controller nodes take the ``controller`` parameter and the law's params from the scenario
(quad_sitl.launch.graph.node_specs); the tolerance is test_graph.py's (1 mm, 0.01 deg).
"""

import numpy as np
import pytest

from quad_sitl import compare, scenario, sim
from quad_sitl.testing import run_scenario

pytestmark = pytest.mark.graph

PAIRINGS = ("se3/se3", "pid/pid", "asmc/indi")


def _scenario_file(tmp_path, pairing):
    base = scenario.resolve("paper").resolve()
    path = tmp_path / f"graph_{compare.slug(pairing)}.yaml"
    path.write_text(f"base: {base}\nname: graph_{compare.slug(pairing)}\nduration_s: 4.0\n"
                    f"controller: {pairing}\n")
    return path


@pytest.mark.parametrize("pairing", PAIRINGS)
def test_pairing_through_the_graph_equals_its_in_process_run(tmp_path, pairing):
    path = _scenario_file(tmp_path, pairing)
    sc = scenario.load(path)
    assert str(sc.controller) == pairing
    compare.check_symmetric(sc)  # the defaults share the paper's terms
    res = run_scenario(str(path), listen_all=True)
    assert res.exit_code == 0, res.reason
    assert set(res.exit_codes.values()) == {0}, res.exit_codes
    tr = sim.run(sc)
    d = res.data
    assert len(d["t_s"]) == len(tr["t_s"]) == 400  # every outer tick was carried
    for a in "xyz":
        np.testing.assert_allclose(d[f"{a}_m"], tr[f"{a}_m"], atol=1e-3)
    for a in ("roll", "pitch", "yaw"):
        np.testing.assert_allclose(np.degrees(d[f"{a}_rad"]), np.degrees(tr[f"{a}_rad"]),
                                   atol=0.01)
    np.testing.assert_allclose(d["mass_est_kg"], tr["mass_est_kg"], atol=1e-6)
    # the vehicle moved: the comparison is not of two vehicles at rest
    assert np.max(tr["z_m"]) > 0.05
