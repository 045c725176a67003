"""The time grid: rates give integer-ns periods once, and rates whose periods do not nest are
refused with one line naming them."""

import pytest

from quad_common.params import ParamError, from_mapping
from quad_common.timegrid import Rates, period_ns, snap_period_ns
from quad_sitl import scenario


def test_paper_rates_nest_exactly():
    r = Rates(1000, 500, 100)
    assert (r.physics_ns, r.inner_ns, r.outer_ns) == (1_000_000, 2_000_000, 10_000_000)
    assert (r.inner_div, r.outer_div, r.inner_per_outer) == (2, 10, 5)
    assert r.outer_ns == r.inner_per_outer * r.inner_ns
    assert r.is_outer(30_000_000_000) and not r.is_outer(30_002_000_000)
    assert r.steps(120.0) == 120_000


@pytest.mark.parametrize("rates", [(1200, 600, 300), (3000, 1500, 300), (1024, 512, 128)])
def test_rates_whose_periods_are_not_whole_ns_are_refused(rates):
    # 1200 Hz: h = 833333.33 ns, 4 h != the 300 Hz period, and t % T_outer == 0 only at t = 0
    with pytest.raises(ParamError, match=r"rates: physics_hz \(\d+\) has a period of .* not a "
                                         r"whole number of nanoseconds"):
        Rates(*rates)


def test_rates_that_do_not_divide_are_refused():
    with pytest.raises(ParamError, match="must be a multiple of inner_hz"):
        Rates(1000, 300, 100)


def test_scenario_with_non_nesting_rates_is_refused_in_one_line():
    with pytest.raises(ParamError) as e:
        scenario.load("paper", {"rates": {"physics_hz": 1200, "inner_hz": 600, "outer_hz": 300}})
    assert "\n" not in str(e.value) and "1200" in str(e.value)
    with pytest.raises(ParamError):
        from_mapping(Rates, {"physics_hz": 1200, "inner_hz": 600, "outer_hz": 300}, "rates")


def test_period_ns():
    assert period_ns(100.0) == 10_000_000
    assert period_ns(500) == 2_000_000
    assert period_ns(3.0e8 / 3.0e8 * 8.0) == 125_000_000
    with pytest.raises(ParamError, match="rate_hz: 300 Hz has a period of 3333333.333 ns"):
        period_ns(300.0, "rate_hz")
    with pytest.raises(ParamError, match="must be > 0"):
        period_ns(0.0)


def test_snap_period_on_the_inner_grid():
    assert snap_period_ns(20.0, 2_000_000) == 50_000_000
    assert snap_period_ns(30.0, 2_000_000) == 32_000_000  # 33.3 ms down to the 2 ms grid
    assert snap_period_ns(1e5, 2_000_000) == 2_000_000  # at least one grid step
