"""Sensor realism on the published odometry: seeded noise, constant bias and a transport delay.

``SensorModel.push(x)`` records the true 12-component state (layout of
:mod:`quad_sim_node.core.dynamics`) after every physics step; ``measure()`` returns what the
odometry reports at the current step: the state of ``delay_steps`` physics steps ago, plus a
constant bias and white Gaussian noise from a seeded generator (``numpy`` PCG64), per component:

* position (m, world) and velocity (m/s, world),
* Euler angles (rad) and body rates (rad/s).

The delay is ``round(delay_s * physics_hz)`` physics steps (a transport delay: the message is
stamped at the tick it is published, its content is that much older). Before the buffer has
filled, the oldest state recorded is reported. All options zero = the paper's ideal sensor,
and :meth:`SensorModel.measure` then returns the state itself (no draw, bit-identical).

The odometry rate is the inner-loop rate (``rates.inner_hz``), below the physics rate.

A batch with one sensor per member: ``seed`` an (N,) integer array (one PCG64 generator per
member, each drawing 12 normals per measurement exactly as a batch of one with that seed does),
and any option an (N,) array, ``delay_s`` included (member i reads the state of its own
``round(delay_s[i] * physics_hz)`` steps ago). A batch of N then equals N batches of one to the
bit. With an integer seed a batch shares one generator (the draws then depend on N).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from quad_common.params import spec

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class SensorParams:
    pos_noise_m: float = spec(0.0, 0.0, 10.0, "m", "position noise, standard deviation")
    vel_noise_m_s: float = spec(0.0, 0.0, 10.0, "m/s", "velocity noise, standard deviation")
    att_noise_rad: float = spec(0.0, 0.0, 1.0, "rad", "Euler angle noise, standard deviation")
    rate_noise_rad_s: float = spec(0.0, 0.0, 10.0, "rad/s", "body rate noise, std. deviation")
    pos_bias_m: Vec3 = spec((0.0, 0.0, 0.0), -10.0, 10.0, "m", "position bias, world")
    att_bias_rad: Vec3 = spec((0.0, 0.0, 0.0), -1.0, 1.0, "rad", "Euler angle bias")
    rate_bias_rad_s: Vec3 = spec((0.0, 0.0, 0.0), -10.0, 10.0, "rad/s", "body rate bias")
    delay_s: float = spec(0.0, 0.0, 1.0, "s", "transport delay (rounded to physics steps)")
    seed: int = spec(0, 0, 2**31 - 1, "", "seed of the noise generator")

    @property
    def ideal(self) -> bool:
        return not (self.pos_noise_m or self.vel_noise_m_s or self.att_noise_rad
                    or self.rate_noise_rad_s or any(self.pos_bias_m) or any(self.att_bias_rad)
                    or any(self.rate_bias_rad_s) or self.delay_s)


class SensorModel:
    """Delay buffer + bias + noise; one instance per vehicle (it holds the generator)."""

    def __new__(cls, params: SensorParams, physics_hz: int):
        if cls is SensorModel and isinstance(params.seed, np.ndarray):
            return super().__new__(MemberSensorModel)
        return super().__new__(cls)

    def __init__(self, params: SensorParams, physics_hz: int):
        self.params = params
        self.delay_steps = int(round(params.delay_s * physics_hz))
        self.buf = deque(maxlen=self.delay_steps + 1)
        self.rng = np.random.Generator(np.random.PCG64(params.seed))
        p = params
        self.std = np.array([p.pos_noise_m] * 3 + [p.vel_noise_m_s] * 3 + [p.att_noise_rad] * 3
                            + [p.rate_noise_rad_s] * 3)
        self.bias = np.array([*p.pos_bias_m, 0.0, 0.0, 0.0, *p.att_bias_rad, *p.rate_bias_rad_s])
        self.ideal = params.ideal

    def push(self, x) -> None:
        """Record the true state after a physics step (and the initial state)."""
        self.buf.append(tuple(x))

    def measure(self) -> tuple:
        """The odometry content now: delayed state + bias + noise (12 floats)."""
        x = self.buf[0]
        if self.ideal:
            return self.buf[-1]
        arr = np.asarray(x, dtype=float)
        shape = (12,) + (1,) * (arr.ndim - 1)  # a batch: (12, N), one draw per member
        noise = (self.rng.standard_normal(arr.shape) * self.std.reshape(shape)
                 + self.bias.reshape(shape))
        out = arr + noise
        return tuple(float(v) for v in out) if arr.ndim == 1 else tuple(out)


class MemberSensorModel(SensorModel):
    """One sensor per batch member (``params.seed`` an (N,) array; module docstring)."""

    BLOCK = 256  #: measurements drawn ahead per member (the same stream as one at a time)

    def __init__(self, params: SensorParams, physics_hz: int):
        self.params = params
        seeds = np.asarray(params.seed).astype(np.int64)
        n = seeds.shape[0]
        self.n = n
        delay = np.broadcast_to(np.asarray(params.delay_s, dtype=float), (n,))
        self.delay = np.rint(delay * physics_hz).astype(np.int64)
        self.delay_steps = int(self.delay.max())
        self.ring = np.zeros((self.delay_steps + 1, 12, n))
        self.count = 0
        self.rngs = [np.random.Generator(np.random.PCG64(int(s))) for s in seeds]
        p = params

        def col(v):
            return np.broadcast_to(np.asarray(v, dtype=float), (n,))

        self.std = np.stack([col(v) for v in [p.pos_noise_m] * 3 + [p.vel_noise_m_s] * 3
                             + [p.att_noise_rad] * 3 + [p.rate_noise_rad_s] * 3])
        self.bias = np.stack([col(v) for v in (*p.pos_bias_m, 0.0, 0.0, 0.0, *p.att_bias_rad,
                                               *p.rate_bias_rad_s)])
        self.ideal = False
        self._block = None
        self._used = self.BLOCK
        self._members = np.arange(n)

    def push(self, x) -> None:
        row = self.ring[self.count % self.ring.shape[0]]
        for c in range(12):
            row[c] = x[c]  # an (N,) array, or a float for all members
        self.count += 1

    def _draw(self):
        if self._used == self.BLOCK:
            self._block = np.stack([g.standard_normal((self.BLOCK, 12)) for g in self.rngs],
                                   axis=-1)  # (BLOCK, 12, N)
            self._used = 0
        z = self._block[self._used]
        self._used += 1
        return z

    def measure(self) -> tuple:
        newest = self.count - 1
        j = np.maximum(newest - self.delay, 0) % self.ring.shape[0]
        x = self.ring[j, :, self._members].T  # (12, N): member i, d_i steps ago
        out = x + (self._draw() * self.std + self.bias)
        return tuple(out)
