"""Vehicle parameters and the rotor mixer of the paper's plus-configuration quadrotor.

Frames (REP 103): world ENU, body FLU (x forward, y left, z up). Rotor 1 sits on +x (front),
2 on -y (right), 3 on -x (back), 4 on +y (left), each at arm length ``l``. Rotors 1 and 3 spin
counter-clockwise seen from above (+z), 2 and 4 clockwise, which is what gives the paper's signs:

.. math::

    T = b \\sum_i \\Omega_i^2,\\quad
    \\tau_\\phi = l b (\\Omega_4^2 - \\Omega_2^2),\\quad
    \\tau_\\theta = l b (\\Omega_3^2 - \\Omega_1^2),\\quad
    \\tau_\\psi = d (\\Omega_2^2 + \\Omega_4^2 - \\Omega_1^2 - \\Omega_3^2)

The net rotor speed for the gyroscopic moment is
:math:`\\Omega_r = \\Omega_1 - \\Omega_2 + \\Omega_3 - \\Omega_4`
(rad/s, positive = net spin about +z).
"""

from __future__ import annotations

from dataclasses import dataclass

from quad_common.ops import ops_for
from quad_common.params import spec

ACTUATOR_MODELS = ("ideal", "rotors")


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of the empty vehicle (the paper's table is the default)."""

    mass_kg: float = spec(0.875, 0.05, 100.0, "kg", "m0, empty mass")
    ixx_kg_m2: float = spec(9.506e-3, 1e-6, 10.0, "kg m^2", "I_xx of the empty vehicle")
    iyy_kg_m2: float = spec(9.506e-3, 1e-6, 10.0, "kg m^2", "I_yy of the empty vehicle")
    izz_kg_m2: float = spec(1.658e-2, 1e-6, 10.0, "kg m^2", "I_zz of the empty vehicle")
    thrust_coeff_n_s2: float = spec(1.079e-5, 1e-9, 1e-2, "N s^2/rad^2", "b, rotor thrust coeff.")
    drag_coeff_nm_s2: float = spec(1.899e-7, 1e-11, 1e-3, "N m s^2/rad^2", "d, rotor drag coeff.")
    rotor_inertia_kg_m2: float = spec(6.0e-5, 0.0, 1e-2, "kg m^2", "J_r, rotor inertia")
    arm_length_m: float = spec(0.225, 0.01, 5.0, "m", "l, centre to rotor axis")
    gravity_m_s2: float = spec(9.81, 0.0, 30.0, "m/s^2", "g")
    actuator_model: str = spec("ideal", doc="'ideal': T, tau applied as commanded; "
                               "'rotors': through the mixer within [Omega_min, Omega_max]",
                               choices=ACTUATOR_MODELS)
    rotor_speed_min_rad_s: float = spec(0.0, 0.0, 1e4, "rad/s", "Omega_min (rotors model)")
    rotor_speed_max_rad_s: float = spec(1100.0, 1.0, 1e4, "rad/s", "Omega_max (rotors model)")
    max_takeoff_mass_kg: float = spec(5.0, 0.05, 1000.0, "kg", "heaviest rated total mass")
    motor_time_constant_s: float = spec(0.0, 0.0, 1.0, "s",
                                        "first-order rotor lag (0: none, the paper's model); "
                                        "'rotors': on each Omega_i, 'ideal': on (T, tau)")

    def __post_init__(self):
        if self.actuator_model not in ACTUATOR_MODELS:
            raise ValueError(
                f"actuator_model: {self.actuator_model!r} is not one of {ACTUATOR_MODELS}"
            )

    @property
    def max_thrust_n(self) -> float:
        """Largest collective thrust of the rotors model, 4 b Omega_max^2 (N)."""
        return 4.0 * self.thrust_coeff_n_s2 * self.rotor_speed_max_rad_s**2


def mix(w, p: VehicleParams):
    """Rotor speeds squared ``w = (Omega_1^2..Omega_4^2)`` (rad^2/s^2) -> (T [N], tau [N m] x3)."""
    b, d, lb = p.thrust_coeff_n_s2, p.drag_coeff_nm_s2, p.arm_length_m * p.thrust_coeff_n_s2
    w1, w2, w3, w4 = w
    return (
        b * (w1 + w2 + w3 + w4),
        (lb * (w4 - w2), lb * (w3 - w1), d * (w2 + w4 - w1 - w3)),
    )


def unmix(thrust_n, tau_nm, p: VehicleParams):
    """Inverse mixer: (T, tau) -> rotor speeds squared (rad^2/s^2), unclipped (may be < 0)."""
    b, d, lb = p.thrust_coeff_n_s2, p.drag_coeff_nm_s2, p.arm_length_m * p.thrust_coeff_n_s2
    wt = thrust_n / (4.0 * b)
    rx = tau_nm[0] / (2.0 * lb)
    ry = tau_nm[1] / (2.0 * lb)
    rz = tau_nm[2] / (4.0 * d)
    return (wt - ry - rz, wt - rx + rz, wt + ry - rz, wt + rx + rz)


def rotor_speed_net(w, xp=None):
    """Omega_r = Omega_1 - Omega_2 + Omega_3 - Omega_4 (rad/s) from speeds squared (>= 0)."""
    xp = xp or ops_for(*w)
    o = [xp.sqrt(xp.maximum(wi, 0.0)) for wi in w]
    return o[0] - o[1] + o[2] - o[3]


def _max_scale(base, part, lo, hi, xp):
    """Largest a in [0, 1] with lo <= base_i + a * part_i <= hi for all rotors (0 if none)."""
    a = 1.0
    for bi, pi in zip(base, part):
        pos = pi > 0.0
        neg = pi < 0.0
        safe = xp.where(pos | neg, pi, 1.0)
        up = xp.where(pos, (hi - bi) / safe, xp.where(neg, (lo - bi) / safe, 1.0))
        a = xp.minimum(a, up)
    return xp.clip(a, 0.0, 1.0)


def allocate(thrust_n, tau_nm, p: VehicleParams):
    """Map a commanded wrench to rotor speeds squared within [Omega_min^2, Omega_max^2].

    Priority when the wrench cannot be produced (documented in docs/interfaces.md):
    collective thrust first, then roll/pitch, yaw last. The yaw torque is scaled down first until
    the rotors fit; if they still do not fit with zero yaw, the roll/pitch torques are scaled down;
    what remains out of range (thrust beyond the rotors' total) is clipped.
    Returns the four speeds squared (rad^2/s^2).
    """
    xp = ops_for(thrust_n, *tau_nm)
    lo, hi = p.rotor_speed_min_rad_s**2, p.rotor_speed_max_rad_s**2
    wt = xp.clip(thrust_n / (4.0 * p.thrust_coeff_n_s2), lo, hi)
    base = (wt, wt, wt, wt)
    rp = unmix(0.0 * thrust_n, (tau_nm[0], tau_nm[1], 0.0 * tau_nm[2]), p)
    yaw = unmix(0.0 * thrust_n, (0.0 * tau_nm[0], 0.0 * tau_nm[1], tau_nm[2]), p)
    a_rp = _max_scale(base, rp, lo, hi, xp)
    with_rp = tuple(bi + a_rp * ri for bi, ri in zip(base, rp))
    a_yaw = _max_scale(with_rp, yaw, lo, hi, xp)
    return tuple(xp.clip(wi + a_yaw * yi, lo, hi) for wi, yi in zip(with_rp, yaw))
