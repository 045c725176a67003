r"""The failsafe state machine of the controllers: plain dataclasses and functions, no ROS.

States (docs/interfaces.md, "Failsafe")::

    nominal --(an input stale or missing)--> hold --(hold_s in hold)--> descend
       ^                                       |                           |
       +------(recover_samples consecutive fresh, valid inputs)-----------+

* **nominal**: the controller runs on its inputs.
* **hold**: attitude level (roll = pitch = 0, yaw held), thrust the hover thrust from the mass
  estimate, :math:`T = \hat m g`.
* **descend**: attitude level, thrust
  :math:`T = \hat m\,(g + k_{v}(-v_{desc} - v_z))` clipped to
  :math:`[0.5, 1.5]\,\hat m g` when the vertical velocity :math:`v_z` (world, m/s) is known
  (fresh odometry), else the open-loop :math:`T = r_{desc}\,\hat m g`.

The failsafe is armed by the first nominal step (a node waiting for its first inputs at start-up
is not failing). Time ``t_s`` is the node's time: simulation time in lockstep, the wall clock in
realtime; the caller decides what "stale" means in its mode and passes ``healthy``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from quad_common.params import spec

NOMINAL, HOLD, DESCEND = "nominal", "hold", "descend"
STATES = (NOMINAL, HOLD, DESCEND)


@dataclass(frozen=True)
class FailsafeParams:
    """Staleness limits and the failsafe manoeuvre (ROS parameters of the controller nodes)."""

    odom_timeout_s: float = spec(0.05, 0.001, 60.0, "s",
                                 "odometry older than this is stale (realtime: wall clock)")
    setpoint_timeout_s: float = spec(0.05, 0.001, 60.0, "s",
                                     "setpoints / reference older than this (node time) are "
                                     "stale")
    lockstep_wait_s: float = spec(3.0, 0.01, 60.0, "s",
                                  "lockstep: wall time a step waits for a missing input before "
                                  "it is declared silent (sim time does not advance meanwhile)")
    hold_s: float = spec(1.0, 0.0, 3600.0, "s", "hold level at hover thrust this long, then "
                         "descend")
    descent_rate_m_s: float = spec(0.5, 0.0, 10.0, "m/s", "descent speed (velocity known)")
    descent_gain_1_s: float = spec(2.0, 0.0, 100.0, "1/s", "k_v, vertical-speed feedback gain")
    descent_thrust_ratio: float = spec(0.95, 0.5, 1.0, "",
                                       "open-loop descent thrust / hover thrust (no velocity)")
    recover_samples: int = spec(5, 1, 100000, "",
                                "consecutive fresh, valid inputs needed to leave the failsafe")


@dataclass(frozen=True)
class FailsafeState:
    mode: str = NOMINAL
    armed: bool = False  #: a nominal step has happened (start-up waits are not failures)
    since_s: float = 0.0  #: node time the current mode began
    fresh: int = 0  #: consecutive healthy samples while in hold/descend
    cause: str = ""  #: why the failsafe engaged (kept after recovery, for diagnostics)
    engaged: int = 0  #: how many times it engaged

    @property
    def active(self) -> bool:
        return self.mode != NOMINAL


def update(state: FailsafeState, t_s: float, healthy: bool, cause: str,
           params: FailsafeParams) -> FailsafeState:
    """One step of the state machine at node time ``t_s``.

    ``healthy``: this step's inputs are fresh and valid; ``cause``: what is stale or missing
    when not (e.g. "setpoints silent for 0.3 s").
    """
    rep = dataclasses.replace
    if state.mode == NOMINAL:
        if healthy:
            return state if state.armed else rep(state, armed=True)
        if not state.armed:
            return state
        return rep(state, mode=HOLD, since_s=t_s, fresh=0, cause=cause,
                   engaged=state.engaged + 1)
    fresh = state.fresh + 1 if healthy else 0
    if fresh >= params.recover_samples:
        return rep(state, mode=NOMINAL, since_s=t_s, fresh=0)
    if state.mode == HOLD and t_s - state.since_s >= params.hold_s:
        return rep(state, mode=DESCEND, since_s=t_s, fresh=fresh)
    return rep(state, fresh=fresh)


def command(state: FailsafeState, mass_kg: float, yaw_rad: float, vz_m_s: float | None,
            params: FailsafeParams, gravity_m_s2: float = 9.81):
    """(roll_rad, pitch_rad, yaw_rad, thrust_n) of the failsafe in ``state`` (hold or descend).

    ``mass_kg``: the mass estimate m_hat; ``vz_m_s``: world vertical velocity, None if unknown.
    """
    if not (math.isfinite(mass_kg) and mass_kg > 0.0):
        raise ValueError(f"failsafe needs a finite mass > 0, got {mass_kg!r}")
    yaw = yaw_rad if math.isfinite(yaw_rad) else 0.0
    hover = mass_kg * gravity_m_s2
    if state.mode == DESCEND:
        if vz_m_s is not None and math.isfinite(vz_m_s):
            t = mass_kg * (gravity_m_s2 + params.descent_gain_1_s
                           * (-params.descent_rate_m_s - vz_m_s))
            thrust = min(max(t, 0.5 * hover), 1.5 * hover)
        else:
            thrust = params.descent_thrust_ratio * hover
    else:
        thrust = hover
    return 0.0, 0.0, yaw, thrust


def stale(now_ns: int, last_ns: int | None, timeout_s: float) -> bool:
    """True if nothing was received (``last_ns`` None) or it is older than ``timeout_s``."""
    return last_ns is None or (now_ns - last_ns) > timeout_s * 1e9


def values(state: FailsafeState, t_s: float) -> dict:
    """Diagnostics key/values for ``state``."""
    return {"failsafe": state.mode, "failsafe_engaged_count": state.engaged,
            "failsafe_cause": state.cause or "-",
            "failsafe_for_s": (t_s - state.since_s) if state.active else 0.0}
