"""In-process closed loop (no ROS): plant + ADRC + ASMC at their own rates, zero-order hold between.

Per physics tick k (t = k / physics_hz), in this order — the node graph's lockstep protocol
reproduces exactly the same order (docs/interfaces.md):

1. payload events due at t are applied to the plant (and fed forward to the ASMC if enabled);
2. on an outer tick, the ASMC computes (T_d, phi_d, theta_d) from the state at t and the reference
   at t;
3. on an inner tick, the ADRC computes tau from the attitude at t and the latest setpoint;
4. the plant integrates one RK4 step from t to t + 1/physics_hz with (T_d, tau) held.

The controllers see the odometry through the scenario's sensor model (noise, bias, delay;
:mod:`quad_sim_node.core.sensors`), drawn once per inner tick as the simulator node publishes it;
the trace records the true state. With ``adrc.use_applied_torque`` the ESO is fed the mean
torque the actuators applied over the last inner period (what the node publishes as
``wrench_applied``), else the torque it commanded.

One row is traced per outer tick. With ``batch`` > 0 every signal is an (N,) numpy array (gains or
payload schedules given as arrays); with the default it runs on Python floats, which is fastest
for one vehicle.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from quad_control.core import adrc as adrc_core
from quad_control.core import asmc as asmc_core
from quad_sim_node.core import plant as plant_core
from quad_sim_node.core.sensors import SensorModel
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


def run(scenario: Scenario, *, asmc_params=None, adrc_params=None, batch: int = 0,
        duration_s: float | None = None, progress=None) -> Trace:
    """Fly ``scenario``; optional Params override those of the scenario (arrays for a batch)."""
    sc = scenario
    veh = sc.vehicle
    ap = asmc_params or sc.asmc
    dp = adrc_params or sc.adrc
    rates = sc.rates
    h = 1.0 / rates.physics_hz
    h_ns = 1_000_000_000 // rates.physics_hz  # times as integer ns, like the stamps of the graph
    div_in = rates.physics_hz // rates.inner_hz
    div_out = rates.physics_hz // rates.outer_hz
    n_steps = int(round((duration_s or sc.duration_s) * rates.physics_hz))

    x0 = None
    pay0 = sc.payload.initial_kg
    if batch:
        x0 = _batched((0.0,) * 12, batch)
        pay0 = _batched(pay0, batch)
    ps = plant_core.initial_state(veh, pay0, sc.payload.offset_b_m, x0=x0)
    a_state = asmc_core.initial_state(ap)
    if batch:
        a_state = asmc_core.AsmcState(**{f.name: _batched(getattr(a_state, f.name), batch)
                                         for f in dataclasses.fields(a_state)})
    inner = adrc_core.Adrc(dp, 1.0 / rates.inner_hz)
    d_state = None  # from the first odometry, as the node does
    event_steps = [(int(round(ev.t_s * rates.physics_hz)), ev) for ev in sc.events]
    ev_i = 0
    traj = sc.trajectory
    dist = sc.disturbances
    rows = []
    events = []
    sp = None
    tau = (0.0, 0.0, 0.0)
    eso_d = (0.0, 0.0, 0.0)
    sensor = SensorModel(sc.sensors, rates.physics_hz)
    sensor.push(ps.x)
    use_applied = bool(dp.use_applied_torque)
    applied_tau = None  # mean applied torque over the last inner period (None before the first)
    acc = [0.0, 0.0, 0.0]
    t_wall = time.perf_counter()
    report_every = max(1, n_steps // 100)
    for k in range(n_steps):
        t = (k * h_ns) * 1e-9
        while ev_i < len(event_steps) and event_steps[ev_i][0] <= k:
            ev = event_steps[ev_i][1]
            ps = plant_core.change_payload(ps, veh, ev.delta_kg, ev.offset_b_m)
            if sc.feedforward_payload:
                a_state = asmc_core.feedforward_mass_change(a_state, ev.delta_kg, ap)
            events.append((t, ev.delta_kg))
            ev_i += 1
        x = ps.x
        if k % div_in == 0:
            xm = sensor.measure()  # the odometry of this tick
        if k % div_out == 0:
            ref = traj.sample(t)
            sp, a_next = asmc_core.step(a_state, ref, xm[0:3], xm[3:6], 1.0 / rates.outer_hz, ap)
            a_state_now = a_state
            a_state = a_next
        if k % div_in == 0:
            if d_state is None:
                d_state = adrc_core.initial_state(xm[6:9])
            out, d_state = inner.step(d_state, (sp.roll_rad, sp.pitch_rad, sp.yaw_rad), xm[6:9],
                                      applied_tau if use_applied else None)
            tau = out.tau_nm
            eso_d = out.disturbance_rad_s2
        if k % div_out == 0:
            rows.append((
                t, x[0], x[1], x[2], *ref.pos_m, x[6], x[7], x[8], sp.roll_rad, sp.pitch_rad,
                sp.yaw_rad, veh.mass_kg + ps.payload_kg, a_state_now.mass_hat_kg, sp.thrust_n,
                *tau, x[3], x[4], x[5], *sp.s, *a_state_now.delta_hat_n, *eso_d,
            ))
            if progress is not None and k % report_every == 0:
                progress(t, time.perf_counter() - t_wall)
        ps, app = plant_core.step(ps, sp.thrust_n, tau, h, veh, dist)
        sensor.push(ps.x)
        if use_applied:
            acc = [a + q for a, q in zip(acc, app.tau_nm)]
            if (k + 1) % div_in == 0:
                applied_tau = tuple(a / div_in for a in acc)
                acc = [0.0, 0.0, 0.0]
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
