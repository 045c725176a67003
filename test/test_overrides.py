"""quad_sitl.overrides: the ``--set`` / ``--grid`` grammar, one parser for replay and sweep."""

from __future__ import annotations

import numpy as np
import pytest

from quad_common.params import ParamError
from quad_sitl import cli, overrides, scenario


@pytest.fixture(scope="module")
def sc():
    return scenario.load("paper")


def test_set_items_change_the_named_fields(sc):
    a, d = overrides.apply_overrides(sc.asmc, sc.adrc, [
        "asmc.gamma2=0.5", "adrc.omega_c_rad_s=20,20,15", "asmc.k[2]=12", "asmc.lambda_[0,1]=3"])
    assert a.gamma2 == 0.5 and d.omega_c_rad_s == (20.0, 20.0, 15.0)
    assert a.k == (sc.asmc.k[0], sc.asmc.k[1], 12.0)
    assert a.lambda_ == (3.0, 3.0, sc.asmc.lambda_[2])
    assert overrides.apply_overrides(sc.asmc, sc.adrc, []) == (sc.asmc, sc.adrc)


def test_grid_items_and_columns(sc):
    assert overrides.parse_grid_item("asmc.k[0,1]=2,4,6") == ("asmc.k[0,1]", (2.0, 4.0, 6.0))
    params = {"asmc": sc.asmc, "adrc": sc.adrc}
    col = np.array([2.0, 4.0])
    overrides.apply_column(params, "asmc.k[0,1]", col)
    k = params["asmc"].k
    assert k[0] is col and k[1] is col and k[2] == sc.asmc.k[2]


@pytest.mark.parametrize("item, says", [
    ("asmc.gamma2", "expected KEY=VALUE"),
    ("asmc.gamma2=abc", "values must be numbers"),
    ("gamma2=1", "expected asmc.FIELD or adrc.FIELD"),
    ("pid.kp=1", "expected asmc.FIELD or adrc.FIELD"),
    ("asmc.k[x]=1", "expected asmc.FIELD or adrc.FIELD"),
    ("asmc.nosuch=1", "asmc.nosuch: unknown key (allowed: "),
    ("asmc.gamma2=1,2", "asmc.gamma2 takes one number"),
    ("asmc.gamma2[0]=1", "asmc.gamma2 has no components"),
    ("asmc.k[3]=1", "asmc.k has components 0 to 2"),
    ("asmc.k[ ]=1", "asmc.k has components 0 to 2"),
    ("asmc.k[0,1]=1,2,3", "give 1 or 2 values for components [0, 1] of 3"),
    ("asmc.gamma2=-1", "asmc.gamma2: -1.0 is out of range"),
])
def test_bad_set_item_is_one_clear_line(sc, item, says):
    with pytest.raises(ParamError) as exc:
        overrides.apply_overrides(sc.asmc, sc.adrc, [item])
    msg = str(exc.value)
    assert says in msg and "\n" not in msg, msg
    assert msg.startswith("--set ") or "out of range" in msg, msg


@pytest.mark.parametrize("item, says", [
    ("asmc.k", "expected KEY=V1,V2,..."),
    ("asmc.k=", "no values"),
    ("asmc.k=1,x", "values must be numbers"),
])
def test_bad_grid_item_is_one_clear_line(item, says):
    with pytest.raises(ParamError) as exc:
        overrides.parse_grid_item(item)
    assert says in str(exc.value) and "\n" not in str(exc.value)
    assert str(exc.value).startswith("--grid ")


@pytest.mark.parametrize("key, says", [
    ("adrc.nosuch", "adrc.nosuch: unknown key"),
    ("asmc.k[5]", "asmc.k has components 0 to 2"),
    ("k", "expected asmc.FIELD or adrc.FIELD"),
    ("asmc.gamma2", "asmc.gamma2: -5.0 is out of range"),
])
def test_bad_grid_key_or_value_is_one_clear_line(sc, key, says):
    params = {"asmc": sc.asmc, "adrc": sc.adrc}
    with pytest.raises(ParamError) as exc:
        overrides.apply_column(params, key, np.array([1.0, -5.0]))
    assert says in str(exc.value) and "\n" not in str(exc.value)


def test_the_cli_reports_a_bad_grid_in_one_line_with_exit_code_2(capsys):
    assert cli.main(["sweep", "paper", "--grid", "asmc.nosuch=1,2", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["quad-sitl: error: --grid asmc.nosuch: unknown key (allowed: "
                   + err[0].split("(allowed: ", 1)[1]], err
