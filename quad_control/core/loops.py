"""The per-tick protocol of the two control loops, written once (ROS-free).

The controller nodes (lockstep and realtime), the in-process runner (quad_sitl.sim) and
``replay-check`` (quad_sitl.bagtools.replay) all call these functions, so a change to a rule
here is a change to all of them, and replay-check tests the nodes' logic, not a copy of it.

**Outer loop** (position, at the outer rate; docs/interfaces.md "Lockstep"): the step at the
outer tick t joins, by stamp, the odometry stamped t, the reference stamped t and, with the
payload feed-forward, the vehicle's total-mass report stamped t (``payload/inertia``). The
feed-forward first steps the law's mass estimate by the change of the reported mass since the
previous tick (a known payload event), then the law steps. Its telemetry is of the state *used*
by the step (the estimate before it), stamped t.

**Inner loop** (attitude, at the inner rate): the step at the inner tick t uses the setpoint of
the latest outer tick <= t (stamped :func:`setpoint_tick`) and, when the law's estimator takes
the torque the vehicle applied, the ``wrench_applied`` stamped t - h (:func:`applied_tick`: the
mean over the period that ends at t); its state starts from the first measured attitude.

:class:`StampJoin` is the small helper both loops' nodes use to hold messages by stamp until
their tick: put, get, what is still missing, prune the older ones.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from quad_control.core.controllers import AttitudeLaw, PositionLaw


class StampJoin:
    """Messages of several streams by stamp (int ns), joined at a tick.

    ``put(stream, t_ns, value)``; ``get(stream, t_ns)`` (None if absent); ``missing(t_ns,
    streams)`` the streams with nothing stamped t; ``prune(stream, before_ns)`` drops what is
    stamped before ``before_ns`` (kept: ``before_ns`` and later).
    """

    __slots__ = ("by_stream",)

    def __init__(self, *streams: str):
        self.by_stream: dict[str, dict[int, Any]] = {s: {} for s in streams}

    def put(self, stream: str, t_ns: int, value) -> None:
        self.by_stream[stream][t_ns] = value

    def get(self, stream: str, t_ns: int):
        return self.by_stream[stream].get(t_ns)

    def has(self, stream: str, t_ns: int) -> bool:
        return t_ns in self.by_stream[stream]

    def missing(self, t_ns: int, streams) -> list[str]:
        return [s for s in streams if t_ns not in self.by_stream[s]]

    def prune(self, stream: str, before_ns: int) -> None:
        d = self.by_stream[stream]
        for k in [k for k in d if k < before_ns]:
            del d[k]


# -- outer loop -------------------------------------------------------------------------------
@dataclass(frozen=True)
class OuterState:
    """The position law's state and the mass it was last fed forward to (feed-forward on)."""

    law: Any
    ff_mass_kg: float | None = None


def outer_initial(law: PositionLaw, params) -> OuterState:
    return OuterState(law.initial_state(params))


def outer_feedforward(law: PositionLaw, params, st: OuterState, mass_kg: float) -> OuterState:
    """Step the law's mass estimate by the change of the vehicle's reported total mass since
    the previous report it was fed (the first report only sets the reference)."""
    s = st.law
    changed = st.ff_mass_kg is not None and mass_kg != st.ff_mass_kg
    if hasattr(changed, "any"):  # a batch: every member gets its change (0 for the others)
        changed = bool(changed.any())
    if changed:
        if law.feedforward_mass_change is None:
            raise ValueError(f"position controller {law.name!r} takes no payload feed-forward")
        s = law.feedforward_mass_change(s, mass_kg - st.ff_mass_kg, params)
    return OuterState(s, mass_kg)


def outer_step(law: PositionLaw, params, st: OuterState, ref, pos_w_m, vel_w_m_s,
               dt_s: float):
    """One outer step: ``(out, used, next_state)``; ``used`` is the law state the step started
    from (what the telemetry of tick t reports)."""
    out, nxt = law.step(st.law, ref, pos_w_m, vel_w_m_s, dt_s, params)
    return out, st.law, replace(st, law=nxt)


def tracking_error(ref, pos_w_m):
    """e = xi - xi_d (m, world), what ``tracking_error`` carries for every position law."""
    return tuple(pos_w_m[i] - ref.pos_m[i] for i in range(3))


def outer_needs(feedforward: bool) -> tuple[str, ...]:
    """The streams (besides odometry) an outer tick waits for."""
    return ("reference", "payload_mass") if feedforward else ("reference",)


# -- inner loop -------------------------------------------------------------------------------
def setpoint_tick(t_ns: int, outer_ns: int) -> int:
    """The stamp of the setpoint an inner tick t uses: the latest outer tick <= t."""
    return t_ns - t_ns % outer_ns


def applied_tick(t_ns: int, inner_ns: int) -> int:
    """The stamp of the ``wrench_applied`` an inner tick t uses: t - h, the period ending at t."""
    return t_ns - inner_ns


class InnerLoop:
    """The attitude law for one loop period, with the protocol's rules (module docstring)."""

    def __init__(self, law: AttitudeLaw, params, dt_s: float):
        self.law = law
        self.params = params
        self.ctl = law.make(params, dt_s)
        self.uses_applied = bool(law.uses_applied_torque(params))

    def needs_applied(self, state) -> bool:
        """Whether the step waits for the applied torque (not before the first step)."""
        return self.uses_applied and state is not None

    def step(self, state, eta_d_rad, eta_rad, omega_b_rad_s=None, applied_tau_nm=None):
        """``(out, next_state)``; ``state`` None: started from the measured attitude."""
        if state is None:
            state = self.ctl.initial_state(eta_rad, omega_b_rad_s)
        return self.ctl.step(state, eta_d_rad, eta_rad, omega_b_rad_s,
                             applied_tau_nm if self.uses_applied else None)
