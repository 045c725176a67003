"""One time grid for the whole stack: rates and their periods in integer nanoseconds.

Every stamp in the graph is an integer number of nanoseconds (``builtin_interfaces/Time``), and
lockstep compares stamps for equality ("the setpoint of the outer tick t"). So a rate is only
accepted when its period is a whole number of nanoseconds and the three loops nest exactly:

.. math::

    h = 10^9 / f_{physics}\\ \\mathrm{ns},\\quad
    T_{inner} = n_{in} h,\\quad T_{outer} = n_{out} h,\\quad n_{out} = m\\, n_{in}

with integers :math:`n_{in}, n_{out}, m`. 1200/600/300 Hz is refused: h = 833333.33 ns, and
the outer tick test ``t % T_outer == 0`` would hold at t = 0 only. The periods are computed here,
once; the simulator, the nodes, the in-process runner, replay and the launcher read them.
"""

from __future__ import annotations

from dataclasses import dataclass

from quad_common.params import ParamError, spec

NS_PER_S = 1_000_000_000


def period_ns(rate_hz: float, what: str = "rate") -> int:
    """The period of ``rate_hz`` in integer ns; ParamError unless it is a whole number of ns."""
    if not rate_hz > 0.0:
        raise ParamError(f"{what}: {rate_hz!r} Hz must be > 0")
    exact = NS_PER_S / float(rate_hz)
    ns = round(exact)
    if ns < 1 or abs(exact - ns) > 1e-6:
        raise ParamError(f"{what}: {rate_hz:g} Hz has a period of {exact:.3f} ns, not a whole "
                         "number of nanoseconds (accepted: rates that divide 1e9 Hz, e.g. 1000, "
                         "500, 400, 250, 200, 100 Hz)")
    return ns


def snap_period_ns(rate_hz: float, grid_ns: int) -> int:
    """The period nearest below 1/``rate_hz`` that is a whole multiple of ``grid_ns`` (at least
    one grid step): e.g. the /clock period on the inner-loop grid."""
    return max(grid_ns, round(NS_PER_S / float(rate_hz)) // grid_ns * grid_ns)


@dataclass(frozen=True)
class Rates:
    """The three loop rates of a scenario; the periods nest exactly (module docstring)."""

    physics_hz: int = spec(1000, 10, 100000, "Hz", "plant integration rate (RK4 step)")
    inner_hz: int = spec(500, 1, 100000, "Hz", "attitude loop (ADRC) rate")
    outer_hz: int = spec(100, 1, 100000, "Hz", "position loop (ASMC) rate")

    def __post_init__(self):
        if self.physics_hz % self.inner_hz or self.inner_hz % self.outer_hz:
            raise ParamError(
                f"rates: physics_hz ({self.physics_hz}) must be a multiple of inner_hz "
                f"({self.inner_hz}), and inner_hz a multiple of outer_hz ({self.outer_hz})")
        if NS_PER_S % self.physics_hz:
            raise ParamError(
                f"rates: physics_hz ({self.physics_hz}) has a period of "
                f"{NS_PER_S / self.physics_hz:.3f} ns, not a whole number of nanoseconds, so the "
                "loops' periods do not nest exactly (accepted: a physics rate that divides 1e9, "
                "e.g. 1000, 2000, 4000, 500 Hz)")

    @property
    def physics_ns(self) -> int:
        """h, the physics step (ns)."""
        return NS_PER_S // self.physics_hz

    @property
    def physics_s(self) -> float:
        """h (s), as the integrator takes it."""
        return 1.0 / self.physics_hz

    @property
    def inner_div(self) -> int:
        """Physics steps per inner-loop period."""
        return self.physics_hz // self.inner_hz

    @property
    def outer_div(self) -> int:
        """Physics steps per outer-loop period."""
        return self.physics_hz // self.outer_hz

    @property
    def inner_ns(self) -> int:
        """The inner-loop (odometry) period (ns)."""
        return self.physics_ns * self.inner_div

    @property
    def outer_ns(self) -> int:
        """The outer-loop (reference, setpoint) period (ns)."""
        return self.physics_ns * self.outer_div

    @property
    def inner_per_outer(self) -> int:
        """Inner ticks per outer tick."""
        return self.inner_hz // self.outer_hz

    def is_outer(self, t_ns: int) -> bool:
        """Whether stamp ``t_ns`` is an outer tick."""
        return t_ns % self.outer_ns == 0

    def steps(self, duration_s: float) -> int:
        """Physics steps in ``duration_s``."""
        return int(round(duration_s * self.physics_hz))
