"""The in-process closed loop: batch = single, and the paper scenario's figures (the layering:
test_layering.py)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quad_sitl import metrics, scenario, sim

ROOT = Path(__file__).resolve().parents[1]
def _results(tr, sc):
    return metrics.compute(tr.data, [e.t_s for e in sc.events])


def test_batched_and_single_runs_agree_exactly():
    sc = scenario.load("paper", overrides={"payload": {"events": [{"t_s": 3.0, "delta_kg": -1.0}]}})
    lam = np.array([1.0, 2.0, 3.0])
    g2 = np.array([0.5, 1.0, 2.0])
    import dataclasses

    ap = dataclasses.replace(sc.asmc, lambda_=(lam, lam, 2.3), gamma2=g2)
    batch = sim.run(sc, position_params=ap, batch=3, duration_s=4.0)
    for i in range(3):
        api = dataclasses.replace(sc.asmc, lambda_=(lam[i:i + 1],) * 2 + (2.3,),
                                  gamma2=g2[i:i + 1])
        one = sim.run(sc, position_params=api, batch=1, duration_s=4.0)
        np.testing.assert_array_equal(batch["t_s"], one["t_s"])
        for col in sim.TRACE_COLUMNS[1:]:
            np.testing.assert_array_equal(batch[col][:, i], one[col][:, 0], err_msg=col)
    # and the float path (what the nodes run) equals the numpy path to rounding
    api = dataclasses.replace(sc.asmc, lambda_=(2.0, 2.0, 2.3), gamma2=1.0)
    flt = sim.run(sc, position_params=api, duration_s=4.0)
    for col in sim.TRACE_COLUMNS[1:]:
        np.testing.assert_allclose(flt[col], batch[col][:, 1], rtol=1e-9, atol=1e-9,
                                   err_msg=col)


@pytest.fixture(scope="module")
def paper_run():
    sc = scenario.load("paper")
    tr = sim.run(sc)
    return sc, tr, _results(tr, sc)


def test_tuned_paper_scenario_meets_the_acceptance_figures(paper_run):
    sc, tr, r = paper_run
    ss = r["steady_state"]
    for a in "xyz":
        assert ss["max_abs_error_m"][a] <= 0.01, (a, ss["max_abs_error_m"])
    assert ss["max_attitude_error_deg"] <= 0.25
    assert ss["window"]["samples"] > 0.7 * 100 * (120 - 15 - 15)
    # the flight really happened: it followed the helix to the end, with the true mass schedule
    assert tr["z_m"][-1] == pytest.approx(2 + 0.05 * tr["t_s"][-1], abs=0.01)
    assert tr["mass_kg"][-1] == pytest.approx(0.875)


def test_printed_gains_miss_the_paper_table_in_x_and_y():
    """A measured fact, kept as a test so that a change to the equations shows up here."""
    sc = scenario.load("paper_printed_gains")
    r = _results(sim.run(sc), sc)
    ss = r["steady_state"]["max_abs_error_m"]
    assert ss["x"] > 0.08 and ss["y"] > 0.08


def test_cli_sim_writes_json_trace_and_plot(tmp_path):
    js, csv, png = tmp_path / "r.json", tmp_path / "t.csv", tmp_path / "p.png"
    r = subprocess.run([sys.executable, "-m", "quad_sitl", "sim", "paper", "--duration", "20",
                        "--quiet", "--json", str(js), "--trace", str(csv), "--plot", str(png)],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "paper (max steady-state)" in r.stdout
    d = json.loads(js.read_text())
    for key in ("real_time_factor",):
        assert d[key] > 0
    for a in "xyz":
        assert d["steady_state"]["max_abs_error_m"][a] >= 0
        assert d["steady_state"]["rms_error_m"][a] >= 0
    assert "max_attitude_error_deg" in d["steady_state"]
    assert isinstance(d["mass_events"], list)
    header = csv.read_text().splitlines()[0]
    assert header == ",".join(sim.TRACE_COLUMNS)
    assert len(csv.read_text().splitlines()) == 1 + 20 * 100
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sweep_ranks_a_grid_over_a_scenario_with_payload_events():
    from quad_sitl import sweep

    sc = scenario.load("paper", overrides={
        "payload": {"events": [{"t_s": 3.0, "delta_kg": -1.0}]},
        "metrics": {"steady_start_s": 1.0, "exclude_after_event_s": 1.0}})
    keys, combos, res, _ = sweep.run_grid(sc, [("asmc.lambda_[0,1]", (0.2, 2.0)),
                                               ("asmc.gamma2", (0.5, 1.0))], duration_s=6.0)
    rows = sweep.ranked_rows(keys, combos, res)
    assert len(rows) == 4 and rows[0][0] <= rows[-1][0]
    assert rows[0][-1][0] == 2.0  # the stiffer surface wins
    assert len(res["mass_events"]) == 1
    assert "rank" in sweep.format_ranked(keys, rows)
