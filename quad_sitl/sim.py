"""In-process closed loop (no ROS): plant + ADRC + ASMC at their own rates, zero-order hold between.

Per physics tick k (t = k / physics_hz), in this order — the node graph's lockstep protocol
reproduces exactly the same order (docs/interfaces.md):

1. payload events due at t are applied to the plant;
2. on an outer tick, the position controller (the ASMC by default) computes (T_d, phi_d, theta_d)
   from the state at t and the reference at t, after the payload feed-forward if enabled;
3. on an inner tick, the attitude controller (the ADRC by default) computes tau from the attitude
   at t and the latest setpoint;
4. the plant integrates one RK4 step from t to t + 1/physics_hz with (T_d, tau) held.

With ``attitude_loop="vehicle"`` step 3 is the vehicle's own onboard attitude + rate loop
instead (:mod:`quad_sim_node.core.onboard_attitude`, PX4-style; what the ``attitude`` vehicle
node flies): at every inner tick it turns the latest outer setpoint (attitude as a quaternion,
collective thrust) and the measured attitude and body rates into the torque, and the position
controller's setpoint reaches it at the outer rate, as ``attitude_setpoint`` /
``thrust_setpoint`` do in the graph. The scenario's attitude controller is then not flown.

Steps 2 and 3 are the loops' protocol of quad_control.core.loops, the same functions the nodes
call; the controllers are the scenario's (``controller:``, quad_control.core.controllers).

The controllers see the odometry through the scenario's sensor model (noise, bias, delay;
:mod:`quad_sim_node.core.sensors`), drawn once per inner tick as the simulator node publishes it;
the trace records the true state. With ``adrc.use_applied_torque`` the ESO is fed the mean
torque the actuators applied over the last inner period (what the node publishes as
``wrench_applied``), else the torque it commanded. The vehicle (physics, payload events, sensor
model, applied torque) is the simulator node's own:
:class:`quad_sim_node.core.vehicle_sim.VehicleSim`.

One row is traced per outer tick. With ``batch`` > 0 every signal is an (N,) numpy array (gains or
payload schedules given as arrays); with the default it runs on Python floats, which is fastest
for one vehicle.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from quad_common.frames import quaternion_from_euler
from quad_control.core import controllers, loops
from quad_sim_node.core import onboard_attitude
from quad_sim_node.core.vehicle_sim import VehicleSim
from quad_sitl.scenario import Scenario

TRACE_COLUMNS = (
    "t_s", "x_m", "y_m", "z_m", "x_ref_m", "y_ref_m", "z_ref_m", "roll_rad", "pitch_rad",
    "yaw_rad", "roll_ref_rad", "pitch_ref_rad", "yaw_ref_rad", "mass_kg", "mass_est_kg",
    "thrust_n", "tau_x_nm", "tau_y_nm", "tau_z_nm",
)
EXTRA_COLUMNS = (
    "vx_m_s", "vy_m_s", "vz_m_s", "s_x", "s_y", "s_z", "delta_hat_x_n", "delta_hat_y_n",
    "delta_hat_z_n", "eso_d_roll", "eso_d_pitch", "eso_d_yaw",
)


@dataclass
class Trace:
    """Signals at the outer-loop rate; ``data[col]`` is (T,) or (T, N) for a batch."""

    scenario: Scenario
    data: dict
    wall_s: float
    events: list = field(default_factory=list)
    sim_s: float = 0.0  #: simulated duration (s)

    def __getitem__(self, col):
        return self.data[col]

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")

    def write_csv(self, path, columns=TRACE_COLUMNS):
        cols = [np.asarray(self.data[c]) for c in columns]
        if cols[0].ndim != 1:
            raise ValueError("write_csv: a batch trace has one column per member; write one run")
        np.savetxt(path, np.column_stack(cols), delimiter=",", header=",".join(columns),
                   comments="", fmt="%.9g")


def _batched(value, n):
    """Broadcast a float (or tuple of floats) to (N,) arrays."""
    if isinstance(value, tuple):
        return tuple(_batched(v, n) for v in value)
    return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()


def _batched_state(state, n):
    """A controller state (a dataclass of floats and 3-tuples) with every number as (N,)."""
    return dataclasses.replace(state, **{
        f.name: _batched(getattr(state, f.name), n) for f in dataclasses.fields(state)})


def run(scenario: Scenario, *, position_params=None, attitude_params=None, batch: int = 0,
        duration_s: float | None = None, progress=None, x0=None, physics=None,
        attitude_loop: str = "controller", onboard_params=None) -> Trace:
    """Fly ``scenario``; optional Params override those of the scenario's controllers (arrays
    for a batch). ``x0``: the initial 12-component state (default at rest at the origin; (N,)
    arrays for a batch); ``physics``: the vehicle's physics backend (default the RK4 plant).
    ``attitude_loop``: ``controller`` (the scenario's attitude controller) or ``vehicle`` (the
    vehicle's onboard loop, ``onboard_params`` or
    :func:`quad_sim_node.core.onboard_attitude.for_vehicle`; one vehicle, no batch)."""
    sc = scenario
    veh = sc.vehicle
    pos_law, ap, att_law, dp = sc.laws(position_params, attitude_params)
    rates = sc.rates
    h = rates.physics_s
    h_ns = rates.physics_ns  # times as integer ns, like the stamps of the graph
    div_in, div_out = rates.inner_div, rates.outer_div
    n_steps = rates.steps(duration_s or sc.duration_s)
    if attitude_loop not in ("controller", "vehicle"):
        raise ValueError(f"attitude_loop {attitude_loop!r}: use 'controller' or 'vehicle'")
    onboard = None
    if attitude_loop == "vehicle":
        if batch:
            raise ValueError("attitude_loop='vehicle' flies one vehicle (batch=0)")
        onboard = onboard_attitude.OnboardLoop(
            onboard_params or onboard_attitude.for_vehicle(veh), 1.0 / rates.inner_hz)

    pay0 = sc.payload.initial_kg
    if batch:
        x0 = _batched(tuple(x0) if x0 is not None else (0.0,) * 12, batch)
        pay0 = _batched(pay0, batch)
    vehicle = VehicleSim.for_world(sc, payload_kg=pay0, x0=x0,
                                   **({"physics": physics} if physics is not None else {}))
    outer = loops.outer_initial(pos_law, ap)
    if batch:
        outer = dataclasses.replace(outer, law=_batched_state(outer.law, batch))
    outer_dt_s = rates.outer_ns * 1e-9  # as the node: its period in integer ns
    inner = loops.InnerLoop(att_law, dp, 1.0 / rates.inner_hz)
    d_state = None  # from the first odometry, as the node does
    traj = sc.trajectory
    rows = []
    events = []
    sp = None
    tau = (0.0, 0.0, 0.0)
    thrust = 0.0
    eso_d = (0.0, 0.0, 0.0)
    applied_tau = None  # mean applied torque over the last inner period (None before the first)
    t_wall = time.perf_counter()
    report_every = max(1, n_steps // 100)
    for k in range(n_steps):
        t = (k * h_ns) * 1e-9
        for ev in vehicle.take_changes():  # the payload events due at t (already applied)
            events.append((t, ev.delta_kg))
        ps = vehicle.state
        x = ps.x
        if k % div_in == 0:
            xm = vehicle.measure()  # the odometry of this tick
        if k % div_out == 0:
            ref = traj.sample(t)
            if sc.feedforward_payload:  # the vehicle's report of its total mass at t
                outer = loops.outer_feedforward(pos_law, ap, outer, veh.mass_kg + ps.payload_kg)
            sp, used, outer = loops.outer_step(pos_law, ap, outer, ref, xm[0:3], xm[3:6],
                                               outer_dt_s)
            s_tel, delta_tel = controllers.position_telemetry(pos_law, sp, used, ap)
        if k % div_in == 0 and onboard is not None:  # the vehicle's own loop
            o = onboard.step(quaternion_from_euler(sp.roll_rad, sp.pitch_rad, sp.yaw_rad),
                             sp.thrust_n, quaternion_from_euler(*xm[6:9]), xm[9:12])
            tau, thrust = o.tau_nm, o.thrust_n
        elif k % div_in == 0:
            thrust = sp.thrust_n
            out, d_state = inner.step(d_state, (sp.roll_rad, sp.pitch_rad, sp.yaw_rad), xm[6:9],
                                      xm[9:12], applied_tau)
            tau = out.tau_nm
            eso_d = controllers.attitude_telemetry(att_law, out)[0]
        if k % div_out == 0:
            rows.append((
                t, x[0], x[1], x[2], *ref.pos_m, x[6], x[7], x[8], sp.roll_rad, sp.pitch_rad,
                sp.yaw_rad, veh.mass_kg + ps.payload_kg, pos_law.mass_estimate_kg(used, ap),
                sp.thrust_n, *tau, x[3], x[4], x[5], *s_tel, *delta_tel, *eso_d,
            ))
            if progress is not None and k % report_every == 0:
                progress(t, time.perf_counter() - t_wall)
        vehicle.step(thrust, tau)
        applied_tau = vehicle.applied_torque_mean()
    wall = time.perf_counter() - t_wall
    if progress is not None:
        progress(n_steps * h, wall)
    cols = TRACE_COLUMNS + EXTRA_COLUMNS
    if batch:
        data = {c: np.stack([np.broadcast_to(np.asarray(r[i], dtype=float), (batch,))
                             for r in rows]) for i, c in enumerate(cols)}
        data["t_s"] = data["t_s"][:, 0].copy()  # one time axis for the whole batch
    else:
        arr = np.asarray(rows, dtype=float)
        data = {c: arr[:, i] for i, c in enumerate(cols)}
    return Trace(sc, data, wall, events, sim_s=n_steps * h)
