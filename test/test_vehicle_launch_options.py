"""The launcher's vehicle options without a graph (fast): ``--vehicle-param`` reaches the vehicle's
parameter file, ``--compose`` refuses a vehicle it cannot host (exit 2), a user scenario
inherits a shipped one by name from anywhere (``base: paper``), and the launcher waits for the
contract's required part only."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from quad_common.params import ParamError
from quad_common.ros import interface as q
from quad_sitl import cli
from quad_sitl import scenario as scenario_mod
from quad_sitl.launch.run import Runner, RunOptions
from quad_sitl.launch.specs import params_yaml

FOREIGN = str(Path(__file__).with_name("foreign_vehicle.py"))


def test_vehicle_params_reach_the_vehicle_node(tmp_path):
    params = cli.vehicle_params(["mass_kg=3.0", "wind_n=[0.1, 0, -0.2]", "name=px4"])
    assert params == {"mass_kg": 3.0, "wind_n": [0.1, 0.0, -0.2], "name": "px4"}
    r = Runner("paper", RunOptions(vehicle=FOREIGN, workdir=str(tmp_path),
                                   node_params={"quad_sim_node": params}))
    doc = yaml.safe_load(params_yaml(r.graph.specs, r.namespace))
    vp = doc["/quad/quad_sim_node"]["ros__parameters"]
    assert vp["mass_kg"] == 3.0 and vp["wind_n"] == [0.1, 0.0, -0.2] and vp["name"] == "px4"
    assert vp["expected_odom_subscribers"] == 2 and vp["expected_clock_subscribers"] == 5
    # a bridge: the ASMC reads odom (no odom_outer remap), and the launcher waits for no
    # odom_outer, /diagnostics or ground truth
    asmc = next(s for s in r.graph.specs if s.name == "asmc_position_node")
    assert asmc.remaps == {}
    for name in (q.ODOM_OUTER, q.DIAGNOSTICS, q.GROUND_TRUTH, q.PAYLOAD_EVENT):
        assert q.resolve("/quad", name) in r.vehicle_optional
    assert q.resolve("/quad", q.ODOM) not in r.vehicle_optional


@pytest.mark.parametrize("bad,what", [("x", "KEY=VALUE"), ("mode=realtime", "set by the launcher"),
                                      ("a=[1, true]", "one type"), ("a=", "not a parameter")])
def test_bad_vehicle_params_are_one_line(bad, what):
    with pytest.raises(ParamError, match=what):
        cli.vehicle_params([bad])
    assert cli.main(["run", "--vehicle", FOREIGN, "--vehicle-param", bad]) == 2


def test_our_sim_is_unchanged(tmp_path):
    r = Runner("paper", RunOptions(workdir=str(tmp_path)))
    asmc = next(s for s in r.graph.specs if s.name == "asmc_position_node")
    assert asmc.remaps == {"odom": "odom_outer"} and r.vehicle_optional == ()


@pytest.mark.parametrize("vehicle", ["template", "mujoco", FOREIGN])
def test_compose_refuses_a_vehicle_it_cannot_host(vehicle, capsys):
    assert cli.main(["run", "--compose", "--vehicle", vehicle, "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--compose hosts only the built-in vehicle 'sim'" in err[0]


def test_compose_refuses_vehicle_params(capsys):
    assert cli.main(["run", "--compose", "--vehicle-param", "mass_kg=3", "--duration", "1"]) == 2
    assert "--vehicle-param" in capsys.readouterr().err


def test_a_user_scenario_inherits_a_shipped_one_by_name(tmp_path, monkeypatch):
    user = tmp_path / "elsewhere" / "mine.yaml"
    user.parent.mkdir()
    user.write_text("base: paper\nname: mine\nduration_s: 20.0\n")
    monkeypatch.chdir(tmp_path)  # neither next to the shipped files nor in the repository
    mine = scenario_mod.load(str(user))
    paper = scenario_mod.load("paper")
    assert mine.name == "mine" and mine.duration_s == 20.0
    assert mine.raw["asmc"] == paper.raw["asmc"] and mine.raw["payload"] == paper.raw["payload"]
    # a file of the same name next to the user's wins (a local base), as documented
    (user.parent / "paper.yaml").write_text("base: check\nname: local\n")
    assert scenario_mod.load(str(user)).raw["payload"] == scenario_mod.load("check").raw[
        "payload"]


def test_scenario_flags_make_rows_required(tmp_path):
    """realistic sets adrc.use_applied_torque and feedforward_payload: the ADRC's and the ASMC's
    lockstep steps then wait for wrench_applied and payload/inertia, so the launcher waits for
    them from any vehicle (and check-vehicle requires them with that scenario)."""
    r = Runner("realistic", RunOptions(vehicle=FOREIGN, workdir=str(tmp_path)))
    assert set(r.contract_flags) == {"use_applied_torque", "feedforward_payload"}
    for name in (q.WRENCH_APPLIED, q.PAYLOAD_INERTIA):
        assert q.resolve("/quad", name) not in r.vehicle_optional
    r = Runner("realistic", RunOptions(vehicle=FOREIGN, mode="realtime",
                                       workdir=str(tmp_path / "rt")))
    assert q.resolve("/quad", q.PAYLOAD_INERTIA) in r.vehicle_optional
