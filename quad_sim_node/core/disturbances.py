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

import numpy as np

from quad_common.params import spec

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
class WindParams:
    """Wind as a force on the vehicle: a constant mean plus Dryden turbulence (world frame).

    The wind velocity per world axis is ``mean + gust(t)``; each gust component is the output of
    the Dryden shaping filter of the longitudinal component (MIL-F-8785C, first order,
    H(s) = sigma sqrt(2 L / (pi V)) / (1 + (L / V) s)) driven by white noise from a seeded
    generator. It is sampled exactly (a first-order Gauss-Markov process with correlation time
    L / V and standard deviation sigma) at ``sample_hz`` and linearly interpolated. The force is
    the quadratic drag of the wind speed, F_i = 1/2 rho CdA_i |w| w_i (the vehicle's own
    velocity is neglected against the wind's). The vertical and lateral Dryden components are
    second-order filters; the first-order form used for them here has the same variance and
    correlation time.
    """

    mean_m_s: Vec3 = spec((0.0, 0.0, 0.0), -50.0, 50.0, "m/s", "mean wind velocity, world")
    sigma_m_s: Vec3 = spec((0.0, 0.0, 0.0), 0.0, 20.0, "m/s", "turbulence intensity per axis")
    length_scale_m: Vec3 = spec((44.0, 44.0, 6.0), 0.1, 1e4, "m",
                                "Dryden scale lengths (low altitude, 6 m: L_u = L_v = 44 m, "
                                "L_w = 6 m)")
    airspeed_m_s: float = spec(3.0, 0.1, 100.0, "m/s", "V of the gust time scale L / V")
    drag_area_m2: Vec3 = spec((0.1, 0.1, 0.15), 0.0, 100.0, "m^2", "C_d A per world axis")
    air_density_kg_m3: float = spec(1.225, 0.0, 10.0, "kg/m^3", "rho")
    sample_hz: float = spec(100.0, 1.0, 1e5, "Hz", "gust sample rate")
    seed: int = spec(0, 0, 2**31 - 1, "", "seed of the gust generator")

    @property
    def active(self) -> bool:
        return any(self.mean_m_s) or any(self.sigma_m_s)


class Wind:
    """The wind force F(t) (world, N) of :class:`WindParams`; deterministic for a seed.

    Gust samples are drawn in fixed chunks from one generator as time advances, so the sequence
    (and every F(t)) is the same whatever the order and spacing of the queries.
    """

    CHUNK = 4096

    def __init__(self, params: WindParams):
        self.params = params
        self.dt = 1.0 / params.sample_hz
        self.a = tuple(math.exp(-self.dt * params.airspeed_m_s / L)
                       for L in params.length_scale_m)
        self.rng = np.random.Generator(np.random.PCG64(params.seed))
        first = self.rng.standard_normal(3)
        self.samples = [[s * n for s, n in zip(params.sigma_m_s, first)]]

    def _extend(self, n):
        p = self.params
        while len(self.samples) <= n:
            white = self.rng.standard_normal((self.CHUNK, 3))
            last = self.samples[-1]
            for row in white:
                last = [a * v + s * math.sqrt(1.0 - a * a) * w
                        for a, v, s, w in zip(self.a, last, p.sigma_m_s, row)]
                self.samples.append(last)

    def gust_m_s(self, t_s: float) -> Vec3:
        if t_s <= 0.0:
            return tuple(self.samples[0])
        u = t_s / self.dt
        i = int(u)
        self._extend(i + 1)
        f = u - i
        a, b = self.samples[i], self.samples[i + 1]
        return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]))

    def velocity_m_s(self, t_s: float) -> Vec3:
        g = self.gust_m_s(t_s)
        m = self.params.mean_m_s
        return (m[0] + g[0], m[1] + g[1], m[2] + g[2])

    def force_w_n(self, t_s: float) -> Vec3:
        w = self.velocity_m_s(t_s)
        speed = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        k = 0.5 * self.params.air_density_kg_m3 * speed
        c = self.params.drag_area_m2
        return (k * c[0] * w[0], k * c[1] * w[1], k * c[2] * w[2])


class MemberWind:
    """One :class:`Wind` per batch member: ``params.seed`` an (N,) integer array, ``mean_m_s``
    and ``sigma_m_s`` 3-vectors of floats or (N,) arrays (the rest shared). Member i's force is
    that of ``Wind`` with member i's values to the bit: the same generator stream, the same
    recursion and interpolation, element by element."""

    CHUNK = Wind.CHUNK

    def __init__(self, params: WindParams):
        self.params = params
        seeds = np.asarray(params.seed).astype(np.int64)
        n = seeds.shape[0]
        self.dt = 1.0 / params.sample_hz
        self.a = tuple(math.exp(-self.dt * params.airspeed_m_s / L)
                       for L in params.length_scale_m)
        self.rngs = [np.random.Generator(np.random.PCG64(int(s))) for s in seeds]
        self.sigma = np.stack([np.broadcast_to(np.asarray(v, dtype=float), (n,))
                               for v in params.sigma_m_s])  # (3, N)
        self.mean = tuple(np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
                          for v in params.mean_m_s)
        first = np.stack([g.standard_normal(3) for g in self.rngs], axis=-1)  # (3, N)
        self.samples = [self.sigma * first]

    def _extend(self, n):
        while len(self.samples) <= n:
            white = np.stack([g.standard_normal((self.CHUNK, 3)) for g in self.rngs],
                             axis=-1)  # (CHUNK, 3, N)
            a = np.asarray(self.a).reshape(3, 1)
            gain = self.sigma * np.sqrt(1.0 - a * a)
            last = self.samples[-1]
            for row in white:
                last = a * last + gain * row
                self.samples.append(last)

    def gust_m_s(self, t_s: float):
        if t_s <= 0.0:
            return tuple(self.samples[0])
        u = t_s / self.dt
        i = int(u)
        self._extend(i + 1)
        f = u - i
        a, b = self.samples[i], self.samples[i + 1]
        return tuple(a + f * (b - a))

    def velocity_m_s(self, t_s: float):
        g = self.gust_m_s(t_s)
        m = self.mean
        return (m[0] + g[0], m[1] + g[1], m[2] + g[2])

    def force_w_n(self, t_s: float):
        w = self.velocity_m_s(t_s)
        speed = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        k = 0.5 * self.params.air_density_kg_m3 * speed
        c = self.params.drag_area_m2
        return (k * c[0] * w[0], k * c[1] * w[1], k * c[2] * w[2])


@dataclass(frozen=True)
class Disturbances:
    """Force terms (world frame, N), torque terms (body frame, N m), and an optional wind."""

    force_terms: tuple[Term, ...] = field(default_factory=tuple)
    torque_terms: tuple[Term, ...] = field(default_factory=tuple)
    wind: Wind | None = field(default=None, compare=False)
    #: the last time :meth:`at` was asked for and its answer (a step's end is the next one's
    #: start: the same float)
    _last: tuple | None = field(default=None, init=False, compare=False, repr=False)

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
        f = self._sum(self.force_terms, t_s)
        if self.wind is None:
            return f
        w = self.wind.force_w_n(t_s)
        return (f[0] + w[0], f[1] + w[1], f[2] + w[2])

    def torque_b_nm(self, t_s: float) -> Vec3:
        return self._sum(self.torque_terms, t_s)

    def at(self, t_s: float) -> tuple[Vec3, Vec3]:
        """``(force_w_n(t_s), torque_b_nm(t_s))``. The plant asks at t, t + h/2 and t + h of
        each step, and the next step starts at t + h: the last answer is kept for it (each is a
        function of t alone: the wind's samples do not depend on the order of the queries)."""
        if type(t_s) is not float:  # only a Python float is kept (hashable, exact ==)
            return (self.force_w_n(t_s), self.torque_b_nm(t_s))
        last = self._last
        if last is not None and last[0] == t_s:
            return last[1]
        v = (self.force_w_n(t_s), self.torque_b_nm(t_s))
        object.__setattr__(self, "_last", (t_s, v))
        return v


def paper_disturbances() -> Disturbances:
    """The paper's sinusoidal force and torque disturbances."""
    return Disturbances(
        force_terms=(Term(amplitude=(1.0, 1.0, 1.0), omega_rad_s=0.1),),
        torque_terms=(Term(amplitude=(0.3, 0.3, 0.5), omega_rad_s=0.1),),
    )
