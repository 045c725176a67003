"""The vehicle's rigid-body physics in MuJoCo, behind the same interface as our RK4 plant.

A physics backend is anything with

* ``step(state, thrust_n, tau_nm, dt_s, vehicle, disturbances) -> (state, applied)`` and
* ``change_payload(state, vehicle, delta_kg, offset_b_m=None) -> state``

over :class:`quad_sim_node.core.plant.PlantState`; the module :mod:`quad_sim_node.core.plant`
(our RK4 integration of the paper's model) is one, :class:`MujocoPlant` is the other. The sim
node (``quad_sim_node/node.py``) takes either; everything around the integration (lockstep,
/clock, payload events, disturbances, odometry) is shared.

What MuJoCo does here: the quad is one free body (``<freejoint/>``) with the vehicle's total mass
and inertia about its centre, no geometry and no contacts, gravity −g·e3 (ENU, REP 103), and
MuJoCo's own RK4 integrator at the physics step. Per step, the state is written into ``qpos``
(position, quaternion of R(η)) and ``qvel`` (world linear velocity, body angular velocity: MuJoCo's
free-joint convention is exactly our state's), the wrench goes in as ``xfrc_applied`` (world frame,
at the centre of mass), ``mj_step`` runs, and the state is read back (Euler angles ZYX, yaw kept
continuous). Because the state goes in each step, a payload event (which changes the
:class:`PlantState`) reaches MuJoCo as a change of ``body_mass`` / ``body_inertia`` /
``body_iquat`` followed by ``mj_setConst`` (the derived constants).

Applied per step, as our plant computes them (the same rotor model, :func:`plant.apply_actuators`):
thrust T along body z, the commanded (or saturated) torques, the disturbance force (world) and
torque (body) at the step's midpoint, the gyroscopic rotor moment −ω × (0, 0, J_r Ω_r), and for a
payload off the centre the moment of its weight. What differs from our plant, by design of the
engine: ``xfrc_applied`` is held fixed in the world frame over a step, while our RK4 holds the
body-frame wrench and re-evaluates the state-dependent moments (rotor moment, payload weight)
and the disturbances at each stage. The body-fixed parts are therefore rotated to the world with
the attitude predicted at mid-step, η + W(η)ω·dt/2 (measured: this took the open-loop difference
from 14 mm to 0.9 mm over 3 s at 1 kHz); what remains is first order in dt and halves with it
(``test/test_mujoco_vehicle.py``).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from quad_common.frames import euler_from_quaternion, quaternion_from_euler
from quad_sim_node.core import dynamics, plant
from quad_sim_node.core.disturbances import Disturbances
from quad_sim_node.core.vehicle import VehicleParams, rotor_speed_net

_XML = """
<mujoco model="quad">
  <option timestep="{dt}" integrator="RK4" gravity="0 0 {gz}">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="quad" simple="false">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="{m}" diaginertia="{ixx} {iyy} {izz}"/>
    </body>
  </worldbody>
</mujoco>
"""
_TWO_PI = 2.0 * math.pi


def _mj():
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - a dependency in requirements.txt
        raise RuntimeError("the MuJoCo vehicle needs the 'mujoco' package "
                           "(pip install mujoco)") from exc
    return mujoco


def principal_inertia(i6):
    """(diagonal inertia, quaternion w,x,y,z of the principal axes in the body frame) of the
    symmetric inertia (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) — MuJoCo's body_inertia / body_iquat."""
    a, e, k, b, c, f = (float(v) for v in i6)
    if b == 0.0 and c == 0.0 and f == 0.0:
        return (a, e, k), (1.0, 0.0, 0.0, 0.0)
    vals, vecs = np.linalg.eigh(np.array([[a, b, c], [b, e, f], [c, f, k]]))
    if np.linalg.det(vecs) < 0:
        vecs[:, 2] = -vecs[:, 2]
    quat = np.zeros(4)
    _mj().mju_mat2Quat(quat, vecs.flatten())
    return tuple(vals), tuple(quat)


class MujocoPlant:
    """A physics backend (see the module doc) whose integration is MuJoCo's."""

    def __init__(self, vehicle: VehicleParams, state: plant.PlantState, dt_s: float):
        mj = _mj()
        self._mj = mj
        ixx, iyy, izz = state.inertia[0:3]
        xml = _XML.format(dt=repr(float(dt_s)), gz=repr(-float(vehicle.gravity_m_s2)),
                          m=repr(float(state.mass_kg(vehicle))), ixx=repr(float(ixx)),
                          iyy=repr(float(iyy)), izz=repr(float(izz)))
        self.model = mj.MjModel.from_xml_string(xml)
        self.data = mj.MjData(self.model)
        self.body = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_BODY, "quad")
        self._mass = None
        self._inertia = None
        self._dt = float(dt_s)
        self._step = mj.mj_step
        self._qpos = self.data.qpos  # views into MjData, valid as long as it lives
        self._qvel = self.data.qvel
        self._xfrc = self.data.xfrc_applied[self.body]
        self._sync_mass(state, vehicle)

    def _sync_mass(self, state: plant.PlantState, vehicle: VehicleParams):
        m = float(state.mass_kg(vehicle))
        i6 = tuple(float(v) for v in state.inertia)
        if m == self._mass and i6 == self._inertia:
            return
        diag, iquat = principal_inertia(i6)
        b = self.body
        self.model.body_mass[b] = m
        self.model.body_inertia[b] = diag
        self.model.body_iquat[b] = iquat
        self._mj.mj_setConst(self.model, self.data)
        self._mass, self._inertia = m, i6

    def change_payload(self, state, vehicle, delta_kg, offset_b_m=None):
        state = plant.change_payload(state, vehicle, delta_kg, offset_b_m)
        self._sync_mass(state, vehicle)
        return state

    def step(self, state: plant.PlantState, thrust_n, tau_nm, dt_s: float,
             vehicle: VehicleParams, disturbances: Disturbances):
        """Advance by ``dt_s`` with the wrench held (MuJoCo RK4); returns (state, applied)."""
        model = self.model
        self._sync_mass(state, vehicle)
        if dt_s != self._dt:
            model.opt.timestep = self._dt = dt_s
        applied, w = plant.apply_actuators(thrust_n, tau_nm, vehicle)
        x = state.x
        eta = x[6:9]
        p, q, r = x[9:12]
        self._qpos[:] = tuple(x[0:3]) + quaternion_from_euler(*eta)
        self._qvel[:] = tuple(x[3:6]) + (p, q, r)
        self.data.time = state.t_s
        t_mid = state.t_s + 0.5 * dt_s
        h = vehicle.rotor_inertia_kg_m2 * rotor_speed_net(w)
        tq = applied.tau_nm
        dt_b = disturbances.torque_b_nm(t_mid)
        # body-frame moments: command + disturbance - omega x (0, 0, h)
        mx = tq[0] + dt_b[0] - q * h
        my = tq[1] + dt_b[1] + p * h
        mz = tq[2] + dt_b[2]
        # the body-fixed wrench is held in the world frame over the step (xfrc_applied): rotate
        # it with the attitude predicted at mid-step, which makes the hold error second order
        w0, w1, w2 = dynamics.euler_rate_matrix(eta)
        hh = 0.5 * dt_s
        eta_mid = (eta[0] + hh * (w0[0] * p + w0[1] * q + w0[2] * r),
                   eta[1] + hh * (w1[0] * p + w1[1] * q + w1[2] * r),
                   eta[2] + hh * (w2[0] * p + w2[1] * q + w2[2] * r))
        arm = plant.payload_arm(state, vehicle)
        if arm is not None:
            rx, ry, rz = arm
            st, sf = math.sin(eta_mid[1]), math.sin(eta_mid[0])
            ct, cf = math.cos(eta_mid[1]), math.cos(eta_mid[0])
            gx, gy, gz = st, -sf * ct, -cf * ct
            mx += ry * gz - rz * gy
            my += rz * gx - rx * gz
            mz += rx * gy - ry * gx
        r0, r1, r2 = dynamics.rotation_matrix(eta_mid)
        thrust = float(applied.thrust_n)
        fd = disturbances.force_w_n(t_mid)
        self._xfrc[:] = (r0[2] * thrust + fd[0], r1[2] * thrust + fd[1], r2[2] * thrust + fd[2],
                         r0[0] * mx + r0[1] * my + r0[2] * mz,
                         r1[0] * mx + r1[1] * my + r1[2] * mz,
                         r2[0] * mx + r2[1] * my + r2[2] * mz)
        self._step(model, self.data)
        qp = self._qpos.tolist()
        roll, pitch, yaw = euler_from_quaternion(*qp[3:7])
        # continuous Euler angles, as our plant integrates them (no wrap at +-pi)
        roll += _TWO_PI * round((eta[0] - roll) / _TWO_PI)
        yaw += _TWO_PI * round((eta[2] - yaw) / _TWO_PI)
        qv = self._qvel.tolist()
        return replace(state, t_s=state.t_s + dt_s,
                       x=tuple(qp[0:3]) + tuple(qv[0:3]) + (roll, pitch, yaw) + tuple(qv[3:6])), \
            applied
