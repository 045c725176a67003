"""Every controller pairing, and the re-identifying mass estimator, through the node graph
equals its in-process run (issues 16 item 5 and 18).

A short paper scenario (4 s of the take-off's climb) flown by each pairing with its laws'
default gains, through the four processes in lockstep, against quad_sitl.sim.run of the same
file; and paper_reid (asmc.estimator reid, tilt floor, the ADRC tracking its TD's profile) with a
release at 2.5 s, which it re-identifies within 0.1 s. The controller nodes take the
``controller`` parameter and the laws' params from the scenario
(quad_sitl.launch.graph.node_specs). The comparison is test_graph.py's: relative to each
column's scale, 1e-9 (the graph takes the same steps as the in-process run).
"""

import numpy as np
import pytest

from quad_sitl import compare, scenario, sim
from quad_sitl.testing import run_scenario

pytestmark = pytest.mark.graph

PAIRINGS = ("se3/se3", "pid/pid", "asmc/indi")
#: test_graph.py's agreement: relative to each column's largest value
AGREEMENT_RTOL = 1e-9
AGREED_COLUMNS = ("x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad", "mass_est_kg",
                  "thrust_n", "tau_x_nm", "tau_y_nm", "tau_z_nm")


def _scenario_file(tmp_path, pairing):
    base = scenario.resolve("paper").resolve()
    path = tmp_path / f"graph_{compare.slug(pairing)}.yaml"
    path.write_text(f"base: {base}\nname: graph_{compare.slug(pairing)}\nduration_s: 4.0\n"
                    f"controller: {pairing}\n")
    return path


def _agrees(res, tr):
    assert res.exit_code == 0, res.reason
    assert set(res.exit_codes.values()) == {0}, res.exit_codes
    d = res.data
    assert len(d["t_s"]) == len(tr["t_s"]) == 400  # every outer tick was carried
    gaps = {c: float(np.max(np.abs(np.asarray(d[c]) - tr[c])))
            / max(float(np.max(np.abs(tr[c]))), 1e-3) for c in AGREED_COLUMNS}
    print("graph vs in-process, max relative gap:", {k: f"{v:.1e}" for k, v in gaps.items()})
    assert all(v <= AGREEMENT_RTOL for v in gaps.values()), gaps


@pytest.mark.parametrize("pairing", PAIRINGS)
def test_pairing_through_the_graph_equals_its_in_process_run(tmp_path, pairing):
    path = _scenario_file(tmp_path, pairing)
    sc = scenario.load(path)
    assert str(sc.controller) == pairing
    compare.check_symmetric(sc)  # the defaults share the paper's terms
    res = run_scenario(str(path), listen_all=True)
    tr = sim.run(sc)
    _agrees(res, tr)
    # the vehicle moved: the comparison is not of two vehicles at rest
    assert np.max(tr["z_m"]) > 0.05


def test_the_reid_estimator_through_the_graph_equals_its_in_process_run(tmp_path):
    path = tmp_path / "graph_reid.yaml"
    path.write_text(f"base: {scenario.resolve('paper_reid').resolve()}\nname: graph_reid\n"
                    "duration_s: 4.0\npayload: {initial_kg: 3.0, events: [{t_s: 2.5, "
                    "delta_kg: -1.5}]}\n")
    sc = scenario.load(path)
    assert sc.position_params.estimator == "reid" and not sc.feedforward_payload
    res = run_scenario(str(path), listen_all=True)
    tr = sim.run(sc)
    _agrees(res, tr)
    # the estimator re-identified the release (3.875 -> 2.375 kg) in the flight compared
    m = tr["mass_est_kg"]
    assert m[0] == pytest.approx(3.875) and abs(m[-1] - 2.375) < 0.05 * 2.375, (m[0], m[-1])
