"""The comparison's symmetric terms (quad_sitl.compare) and its committed tuned gains."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from quad_common.params import ParamError
from quad_sitl import compare, scenario

COMPARE_DIR = Path(scenario.config_dir()) / "scenarios" / "compare"
FILES = sorted(COMPARE_DIR.rglob("*.yaml"))


def test_symmetric_gives_every_law_the_scenarios_limits_mass_and_data():
    sc = compare.symmetric(scenario.load("realistic"))
    compare.check_symmetric(sc)
    a, d = sc.asmc, sc.adrc
    for key in ("se3_position", "pid_position"):
        p = sc.params_for(key)
        assert p.mass_kg == a.initial_mass_kg
        assert (p.max_tilt_rad, p.min_thrust_n, p.max_thrust_n) == \
            (a.max_tilt_rad, a.min_thrust_n, a.max_thrust_n) == (0.6, 0.5, 70.0)
    for key in ("se3_attitude", "pid_attitude", "indi"):
        p = sc.params_for(key)
        assert p.torque_max_nm == d.torque_max_nm == (2.0, 2.0, 0.3)
        assert p.inertia_kg_m2 == d.inertia_kg_m2
    assert sc.params_for("indi").use_applied_torque is d.use_applied_torque is True
    assert sc.feedforward_payload  # scenario-wide: every position law takes it
    assert all(law.feedforward_mass_change is not None
               for law in compare.controllers.POSITION.values())


@pytest.mark.parametrize("section,field,value", [
    ("se3_position", "max_thrust_n", 500.0), ("pid_position", "mass_kg", 3.0),
    ("indi", "torque_max_nm", [9.0, 9.0, 9.0]), ("pid_attitude", "inertia_kg_m2",
                                                 [0.01, 0.01, 0.02]),
])
def test_check_symmetric_refuses_a_law_with_other_terms(section, field, value):
    sc = scenario.load("paper", {section: {field: value}})
    with pytest.raises(ParamError, match=f"{section}.{field}"):
        compare.check_symmetric(sc)
    compare.check_symmetric(compare.symmetric(sc))  # restored from asmc / adrc


def test_objective_is_infinite_when_diverged():
    m = {"max_ss_m": np.array([0.01, 0.01]), "att_ss_deg": np.array([0.2, 0.2]),
         "events": [{"excursion_m": np.array([0.05, 0.05])}],
         "diverged": np.array([False, True])}
    j = compare.objective(m)
    assert j[0] == pytest.approx(0.01 + 0.1 * 0.05 + 0.001 * 0.2) and j[1] == np.inf


@pytest.mark.parametrize("path", FILES, ids=[str(p.relative_to(COMPARE_DIR)) for p in FILES])
def test_committed_tuned_gains_set_only_their_pairings_gains(path):
    data = yaml.safe_load(path.read_text())
    text = path.read_text()
    assert "bench/tune_controllers.py" in text  # the command that found them
    pairing = data["controller"]
    allowed = {"base", "name", "description", "controller", *compare.sections(pairing)}
    assert set(data) <= allowed
    tuned = {(sec, name) for sec in compare.sections(pairing) for name, *_ in compare.SPACE[sec]}
    for sec in compare.sections(pairing):
        assert {(sec, k) for k in data.get(sec, {})} <= tuned  # main gains only
    sc = compare.load(path)
    assert str(sc.controller) == pairing


def test_payload_feedforward_takes_a_batch_of_masses():
    """sim.run(batch=N) with feedforward_payload (the realistic vehicle's sweep) feeds each
    member its own change; a member without a change keeps its state to the bit."""
    from quad_control.core import controllers, loops

    for name, law in controllers.POSITION.items():
        p = law.params_cls()
        st = loops.outer_initial(law, p)
        from quad_sitl.sim import _batched_state
        st = loops.OuterState(_batched_state(st.law, 2))
        st = loops.outer_feedforward(law, p, st, np.array([3.0, 3.0]))
        st2 = loops.outer_feedforward(law, p, st, np.array([3.0, 2.0]))
        m0, m1 = law.mass_estimate_kg(st.law, p), law.mass_estimate_kg(st2.law, p)
        assert m1[0] == m0[0], name
        assert m1[1] == pytest.approx(m0[1] - 1.0), name


def test_comparison_flies_asmc_adrc_both_ways_and_the_realistic_retunes(tmp_path, monkeypatch):
    """bench/compare_controllers.py: the project's ASMC/ADRC gains and, once swept, the sweep's
    (protocol item 6); a pairing without a sweep flies as "not swept"; a realistic re-tune
    (compare/realistic/) flies on the realistic vehicle only (item 7)."""
    from bench import compare_controllers as cc

    monkeypatch.setattr(cc, "COMPARE_DIR", tmp_path)
    (tmp_path / "realistic").mkdir()
    (tmp_path / "asmc_adrc.yaml").write_text(
        "controller: asmc/adrc\nasmc: {gamma2: 1.0}\nadrc: {omega_c_rad_s: [9.0, 9.0, 5.0]}\n")
    (tmp_path / "realistic" / "pid_pid.yaml").write_text(
        "base: realistic\ncontroller: pid/pid\npid_position: {kp_pos: [1.0, 1.0, 1.0]}\n")
    got = {label: (pairing, secs, only) for label, pairing, secs, only in cc.entries()}
    assert got["asmc/adrc (project gains)"] == ("asmc/adrc", None, None)
    assert got["asmc/adrc (sweep)"] == ("asmc/adrc", {"asmc": {"gamma2": 1.0}, "adrc": {
        "omega_c_rad_s": [9.0, 9.0, 5.0]}}, None)
    assert got["se3/se3 (not swept)"] == ("se3/se3", {}, None)
    assert got["pid/pid (sweep on realistic)"] == (
        "pid/pid", {"pid_position": {"kp_pos": [1.0, 1.0, 1.0]}}, ("realistic",))
    assert "asmc/adrc (not swept)" not in got and "se3/se3 (sweep on realistic)" not in got
