"""``quad-sitl campaign --through-graph K`` (issue 17): a sampled trial flown again through the
node graph, in its own ROS domain, equals its in-process result.

The shipped realistic_baselines spec cut to one 2-second trial of ASMC-ADRC (its factors: payload,
centre of mass, inertia, rotor lag, wind and its gusts' seed, odometry delay and its noise's
seed, all written as scenario overrides); K = 1.
"""

import io
from pathlib import Path

import pandas as pd
import pytest
import yaml

from quad_sitl.campaign import graph, trials
from quad_sitl.campaign import spec as spec_mod

pytestmark = pytest.mark.graph

SPEC = Path(__file__).parent.parent / "config" / "campaigns" / "realistic_baselines.yaml"


def test_one_trial_through_the_graph_equals_its_in_process_result(tmp_path):
    data = yaml.safe_load(SPEC.read_text())
    data.update(seeds=1, matrix={"controllers": ["asmc/adrc"]})
    data["scenario"] = {"duration_s": 2.0, "payload": {"events": [{"t_s": 1.0, "delta_kg": -1.5}]},
                        "metrics": {"steady_start_s": 0.5, "exclude_after_event_s": 0.2}}
    sp = spec_mod.from_dict(data, source=str(SPEC))
    (cell,) = trials.cells(sp)
    df = pd.DataFrame(trials.fly(sp, [(cell, 0)]))  # what a worker flies (no cluster: faster)
    out = io.StringIO()
    assert graph.through_graph(sp, df, 1, tmp_path, out), out.getvalue()
    lines = out.getvalue().splitlines()
    assert len(lines) == 1 and "matrix|asmc/adrc|realistic|nominal seed 0: equal" in lines[0]
    wd = tmp_path / "through_graph" / "matrix_asmc-adrc_realistic_nominal_s000000"
    over = yaml.safe_load((wd / "scenario.yaml").read_text())  # the trial as a scenario file
    assert over["sensors"]["seed"] > 0 and over["disturbances"]["wind"]["seed"] > 0
