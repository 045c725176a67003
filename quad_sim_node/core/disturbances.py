"""External force and torque disturbances F_ext(t) (world, N) and tau_ext(t) (body, N m).

Each disturbance is a sum of terms, each ``bias + amplitude * sin(omega t + phase)`` on three
axes, active for ``start_s <= t < end_s``. A constant is a term with zero amplitude; a step is a
constant with a start time. The paper's disturbances are

.. math::

    F_{ext} = [\\sin 0.1t, \\sin 0.1t, \\sin 0.1t]^T\\ \\mathrm{N},\\qquad
    \\tau_{ext} = [0.3 \\sin 0.1t, 0.3 \\sin 0.1t, 0.5 \\sin 0.1t]^T\\ \\mathrm{N\\,m}.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Term:
    """One term: bias + amplitude * sin(omega_rad_s * t + phase_rad) on (x, y, z)."""

    amplitude: Vec3 = (0.0, 0.0, 0.0)
    omega_rad_s: float = 0.0
    phase_rad: float = 0.0
    bias: Vec3 = (0.0, 0.0, 0.0)
    start_s: float = 0.0
    end_s: float = math.inf

    def value(self, t_s: float) -> Vec3:
        if not (self.start_s <= t_s < self.end_s):
            return (0.0, 0.0, 0.0)
        s = math.sin(self.omega_rad_s * t_s + self.phase_rad)
        a, b = self.amplitude, self.bias
        return (b[0] + a[0] * s, b[1] + a[1] * s, b[2] + a[2] * s)


@dataclass(frozen=True)
class Disturbances:
    """Force terms (world frame, N) and torque terms (body frame, N m)."""

    force_terms: tuple[Term, ...] = field(default_factory=tuple)
    torque_terms: tuple[Term, ...] = field(default_factory=tuple)

    @staticmethod
    def _sum(terms, t_s):
        x = y = z = 0.0
        for term in terms:
            vx, vy, vz = term.value(t_s)
            x += vx
            y += vy
            z += vz
        return (x, y, z)

    def force_w_n(self, t_s: float) -> Vec3:
        return self._sum(self.force_terms, t_s)

    def torque_b_nm(self, t_s: float) -> Vec3:
        return self._sum(self.torque_terms, t_s)


def paper_disturbances() -> Disturbances:
    """The paper's sinusoidal force and torque disturbances."""
    return Disturbances(
        force_terms=(Term(amplitude=(1.0, 1.0, 1.0), omega_rad_s=0.1),),
        torque_terms=(Term(amplitude=(0.3, 0.3, 0.5), omega_rad_s=0.1),),
    )
