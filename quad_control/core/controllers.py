"""The controller seam: position and attitude controllers as plug-ins, registered by name.

A **position controller** turns the reference (quad_common.reference.Reference: position,
velocity, acceleration, yaw; world ENU) and the measured position and velocity (world, m and m/s)
into a collective thrust and a desired attitude for the attitude loop. An **attitude
controller** turns that desired attitude and the measured attitude (Euler angles, rad) and body
rates (FLU, rad/s) into body torques (N m). Each is a ROS-free core module with a frozen
``Params`` dataclass (fields declared with ``quad_common.params.spec``), an explicit state and a
pure step, on floats or on (N,) arrays alike (quad_common.ops); this module only adapts them to
one shape each, so that the tick protocol (quad_control.core.loops), the nodes, the in-process
runner and replay are written once for every controller.

Adding a controller = a core module + one entry in :data:`POSITION` or :data:`ATTITUDE`; the
nodes, the launcher and the scenario's ``controller:`` section pick it up by name.

Position law (:class:`PositionLaw`)::

    state = law.initial_state(params)
    out, state = law.step(state, ref, pos_w_m, vel_w_m_s, dt_s, params)
    # out.thrust_n (T_d, N), out.roll_rad / pitch_rad / yaw_rad (phi_d, theta_d, psi_d),
    # out.saturated; law.telemetry(out, state, params) -> (sliding surface, force-disturbance
    # estimate)

Attitude law (:class:`AttitudeLaw`)::

    ctl = law.make(params, dt_s)              # gains derived once for the loop period
    state = ctl.initial_state(eta_rad, omega_b_rad_s)
    out, state = ctl.step(state, eta_d_rad, eta_rad, omega_b_rad_s, applied_tau_nm)
    # out.tau_nm (N m, body), out.saturated; applied_tau_nm: the mean torque the vehicle
    # applied over the last period (None: the controller's own last command)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from quad_control.core import adrc, asmc, indi, pid, se3


@dataclass(frozen=True)
class PositionLaw:
    """A position controller behind the seam (module docstring)."""

    name: str
    params_cls: type
    initial_state: Callable  #: (params) -> state
    step: Callable  #: (state, ref, pos_w_m, vel_w_m_s, dt_s, params) -> (out, state)
    mass_estimate_kg: Callable  #: (state) -> the mass the law assumes (kg), for telemetry
    #: (state, delta_kg, params) -> state: a known payload change fed forward; None: not taken
    feedforward_mass_change: Callable | None = None
    #: (out, state_used) -> (sliding surface, force-disturbance estimate): the vectors of its
    #: telemetry topics (None: the law has no such quantities)
    telemetry: Callable | None = None
    #: (params) -> g (m/s^2), for the failsafe's hover thrust
    gravity_m_s2: Callable = lambda params: params.gravity_m_s2
    section: str = ""  #: the scenario section holding its Params (default: the name)
    doc: str = ""

    @property
    def key(self) -> str:
        return self.section or self.name


@dataclass(frozen=True)
class AttitudeLaw:
    """An attitude controller behind the seam (module docstring)."""

    name: str
    params_cls: type
    make: Callable  #: (params, dt_s) -> a stepper with initial_state(eta, omega) and step(...)
    #: (params) -> whether the law's estimator wants the applied torque (``wrench_applied``)
    uses_applied_torque: Callable = lambda params: False
    #: (out) -> (disturbance estimate (rad/s^2), Euler-rate setpoint (rad/s)): the vectors of
    #: its telemetry topics (None: the law has no such quantities)
    telemetry: Callable | None = None
    section: str = ""  #: the scenario section holding its Params (default: the name)
    doc: str = ""

    @property
    def key(self) -> str:
        return self.section or self.name


def _asmc_telemetry(out, used, p):
    return out.s, used.delta_hat_n


def _se3_telemetry(out, used, p):
    z = 0.0 * out.thrust_n
    return (z, z, z), out.integral_term_n


def _pid_telemetry(out, used, p):
    # the velocity integrator as the force it supplies, with the sign of the ASMC's Delta_1_hat
    # (the disturbance force it compensates): -a_I T_h / g
    z = 0.0 * out.thrust_n
    k = -used.hover_n / p.gravity_m_s2
    return (z, z, z), tuple(k * a for a in used.vel_int)


class _AdrcStepper:
    """asmc/adrc adapter: the ADRC reads the Euler angles only (its ESO estimates the rates)."""

    def __init__(self, params, dt_s):
        self.core = adrc.Adrc(params, dt_s)
        self.params = params

    def initial_state(self, eta_rad, omega_b_rad_s=None):
        return adrc.initial_state(eta_rad)

    def step(self, state, eta_d_rad, eta_rad, omega_b_rad_s=None, applied_tau_nm=None):
        return self.core.step(state, eta_d_rad, eta_rad, applied_tau_nm)


POSITION: dict[str, PositionLaw] = {
    "asmc": PositionLaw(
        "asmc", asmc.AsmcParams, asmc.initial_state, asmc.step,
        mass_estimate_kg=lambda st, p: st.mass_hat_kg,
        feedforward_mass_change=asmc.feedforward_mass_change, telemetry=_asmc_telemetry,
        doc="adaptive sliding-mode control with online mass estimate (the paper's outer loop)"),
    "se3": PositionLaw(
        "se3", se3.Se3PositionParams, se3.position_initial_state, se3.position_step,
        mass_estimate_kg=lambda st, p: st.mass_kg,
        feedforward_mass_change=se3.feedforward_mass_change, telemetry=_se3_telemetry,
        section="se3_position",
        doc="geometric tracking on SE(3) with integral term (Lee et al. 2010, Goodarzi et al. "
            "2015): desired force -> thrust and R_d"),
    "pid": PositionLaw(
        "pid", pid.PidPositionParams, pid.position_initial_state, pid.position_step,
        mass_estimate_kg=lambda st, p: st.hover_n / p.gravity_m_s2,
        feedforward_mass_change=pid.feedforward_mass_change, telemetry=_pid_telemetry,
        section="pid_position",
        doc="PX4-style position P -> velocity PID with hover-thrust estimate -> thrust vector"),
}

ATTITUDE: dict[str, AttitudeLaw] = {
    "adrc": AttitudeLaw(
        "adrc", adrc.AdrcParams, _AdrcStepper,
        uses_applied_torque=lambda p: bool(p.use_applied_torque),
        telemetry=lambda out: (out.disturbance_rad_s2, out.eta_d_dot_rad_s),
        doc="ESO + tracking differentiator + PD per Euler axis (the paper's inner loop)"),
    "se3": AttitudeLaw(
        "se3", se3.Se3AttitudeParams, se3.Se3Attitude, section="se3_attitude",
        doc="geometric attitude control on SO(3) with integral term (Lee et al. 2010)"),
    "pid": AttitudeLaw(
        "pid", pid.PidAttitudeParams, pid.PidAttitude, section="pid_attitude",
        doc="PX4-style quaternion attitude P -> body-rate PID with limits and anti-windup"),
    "indi": AttitudeLaw(
        "indi", indi.IndiParams, indi.Indi,
        uses_applied_torque=lambda p: bool(p.use_applied_torque),
        doc="incremental nonlinear dynamic inversion, filtered gyro derivative (Smeur et al. "
            "2016)"),
}


ZERO3 = (0.0, 0.0, 0.0)


def position_telemetry(law: PositionLaw, out, used, params):
    """(sliding surface, force-disturbance estimate) of a step from the state it used; zeros
    for a law without them."""
    return law.telemetry(out, used, params) if law.telemetry is not None else (ZERO3, ZERO3)


def attitude_telemetry(law: AttitudeLaw, out):
    """(disturbance estimate, Euler-rate setpoint) of a step; zeros for a law without them."""
    return law.telemetry(out) if law.telemetry is not None else (ZERO3, ZERO3)


def position_law(name: str) -> PositionLaw:
    """The registered position controller ``name``; ValueError naming the choices."""
    try:
        return POSITION[name]
    except KeyError:
        raise ValueError(f"position controller {name!r} is not one of {sorted(POSITION)}") \
            from None


def attitude_law(name: str) -> AttitudeLaw:
    """The registered attitude controller ``name``; ValueError naming the choices."""
    try:
        return ATTITUDE[name]
    except KeyError:
        raise ValueError(f"attitude controller {name!r} is not one of {sorted(ATTITUDE)}") \
            from None
