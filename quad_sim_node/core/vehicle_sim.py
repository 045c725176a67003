"""The simulated vehicle without ROS: physics, payload changes, sensors and the realtime stamps.

:class:`VehicleSim` is what the simulator node (``quad_sim_node.node``) and the in-process runner
(``quad_sitl.sim``) fly. It holds the vehicle's explicit state and the rules around the physics:

* the physics backend, anything with ``step(state, thrust_n, tau_nm, dt_s, vehicle,
  disturbances) -> (state, applied)`` and ``change_payload(state, vehicle, delta_kg,
  offset_b_m) -> state`` over :class:`~quad_sim_node.core.plant.PlantState` (the module
  :mod:`~quad_sim_node.core.plant`, our RK4 plant, or
  :class:`~quad_sim_node.core.mujoco_plant.MujocoPlant`);
* :meth:`VehicleSim.step`, one physics step h with the wrench held, and
  :meth:`VehicleSim.advance`, one inner period (``rates.inner_div`` steps). The scenario's payload
  events due at a new step k (t = k h) are applied right after the step that reaches it, before
  anything reads the state at t; payload commands accepted in between
  (:meth:`VehicleSim.command_payload`) at the start of the next step. Both go through the
  backend's ``change_payload``;
* the sensor model (:class:`~quad_sim_node.core.sensors.SensorModel`): the true state is pushed
  after every step, :meth:`VehicleSim.measure` draws once per published tick (a re-sent tick
  repeats its draw);
* the mean wrench the actuators applied over the last inner period,
  :math:`\\bar w = \\frac{1}{n_{in}} \\sum_{j=1}^{n_{in}} w_j` (what ``wrench_applied``
  reports), and the count of inner periods that ended saturated.

One code path for one vehicle and a batch: with Python floats it flies one vehicle; given (N,)
numpy arrays (the initial payload, ``x0``, the commands) every signal is an (N,) array
(quad_common.ops), so a batch of N equals N single runs to the last bit.

:class:`RealtimeGrid` is the realtime mode's stamp grid: the tick stamps t0 + n T_inner (t0 an
outer tick), the ticks the timer skipped, and how many inner periods a late tick catches up.
Every period comes from :class:`quad_common.timegrid.Rates`.
"""

from __future__ import annotations

from dataclasses import dataclass

from quad_common.timegrid import Rates
from quad_common.validate import payload_change_error
from quad_sim_node.core import plant
from quad_sim_node.core.sensors import SensorModel, SensorParams

#: realtime: the most inner periods one timer tick integrates after a stall (5 s at 500 Hz);
#: a longer stall slips the vehicle's time by the rest (``slipped_s`` on /diagnostics)
MAX_CATCH_UP_TICKS = 2500


@dataclass(frozen=True)
class PayloadChange:
    """A payload change the vehicle went through."""

    step: int  #: the physics step k it acts from (t = k h)
    delta_kg: float  #: picked up (> 0) or released (< 0)
    mass_kg: float  #: the vehicle's total mass after it
    commanded: bool  #: a runtime payload command (else a scenario event)


def initial_state(world, payload_kg=None, x0=None) -> plant.PlantState:
    """The vehicle of ``world`` (anything with ``vehicle`` and ``payload``, e.g. a
    :class:`~quad_sim_node.core.world.World`) at rest at the origin (or at ``x0``) with its
    initial payload (or ``payload_kg``, e.g. an (N,) array)."""
    pay = world.payload.initial_kg if payload_kg is None else payload_kg
    return plant.initial_state(world.vehicle, pay, world.payload.offset_b_m, x0=x0)


class VehicleSim:
    """The vehicle's physics, payload, sensors and applied wrench (module docstring).

    Read-only for callers: ``state`` (PlantState at ``t_ns``), ``k`` (physics steps done),
    ``applied`` (the last step's AppliedWrench), ``applied_mean`` ((T, tau_x, tau_y, tau_z) over
    the last inner period, None before the first), ``saturated_ticks`` and the payload command
    counters.
    """

    def __init__(self, vehicle, rates: Rates, disturbances, sensors: SensorParams,
                 state: plant.PlantState, events=(), command_offset_b_m=(0.0, 0.0, 0.0),
                 physics=plant):
        self.vehicle = vehicle
        self.rates = rates
        self.disturbances = disturbances
        self.physics = physics
        #: where a commanded payload sits (the scenario's payload offset)
        self.command_offset_b_m = tuple(command_offset_b_m)
        self.state = state
        self.k = 0
        self._events = [(rates.steps(ev.t_s), ev) for ev in events]
        self._next_event = 0
        self.sensor = SensorModel(sensors, rates.physics_hz)
        self.sensor.push(state.x)
        self._meas_key = None
        self._meas = None
        self.applied = None
        self.applied_mean = None
        self._acc = [0.0, 0.0, 0.0, 0.0]
        self.saturated_ticks = 0
        self._pending = []  # accepted payload commands, applied at the next step
        self.commands_accepted = 0
        self.commands_refused = 0
        self.last_refusal = ""
        self._changes = []  # applied, not yet taken (take_changes)
        self._apply_events()  # those due at t = 0

    @classmethod
    def for_world(cls, world, physics=plant, payload_kg=None, x0=None) -> VehicleSim:
        """The vehicle of ``world`` (a World, or a tooling Scenario: the same fields)."""
        return cls(world.vehicle, world.rates, world.disturbances, world.sensors,
                   initial_state(world, payload_kg, x0), world.events,
                   world.payload.offset_b_m, physics)

    # ------------------------------------------------------------------ time
    @property
    def t_ns(self) -> int:
        """The vehicle's time t = k h (ns)."""
        return self.k * self.rates.physics_ns

    @property
    def inner_ticks(self) -> int:
        """Inner periods integrated."""
        return self.k // self.rates.inner_div

    @property
    def mass_kg(self):
        return self.state.mass_kg(self.vehicle)

    # ------------------------------------------------------------------ physics
    def step(self, thrust_n, tau_nm):
        """One physics step from t to t + h with the wrench held; returns the applied wrench.

        Payload commands accepted before it act from t; scenario events due at t + h are applied
        after it. At the end of an inner period, ``applied_mean`` and ``saturated_ticks`` are
        updated.
        """
        if self._pending:
            self._apply_commands()
        self.state, a = self.physics.step(self.state, thrust_n, tau_nm, self.rates.physics_s,
                                          self.vehicle, self.disturbances)
        self.applied = a
        self.sensor.push(self.state.x)
        acc = self._acc
        self._acc = [acc[0] + a.thrust_n, acc[1] + a.tau_nm[0], acc[2] + a.tau_nm[1],
                     acc[3] + a.tau_nm[2]]
        self.k += 1
        self._apply_events()  # events due at the new step, before anything sees it
        div = self.rates.inner_div
        if self.k % div == 0:
            self.applied_mean = tuple(v / div for v in self._acc)
            self._acc = [0.0, 0.0, 0.0, 0.0]
            self.saturated_ticks += a.saturated  # a count per member for a batch
        return a

    def advance(self, thrust_n, tau_nm):
        """One inner period (``rates.inner_div`` physics steps) with the wrench held; returns
        ``applied_mean``, the mean wrench applied over it."""
        for _ in range(self.rates.inner_div):
            self.step(thrust_n, tau_nm)
        return self.applied_mean

    def applied_torque_mean(self):
        """(tau_x, tau_y, tau_z) of ``applied_mean``, or None before the first inner period."""
        return None if self.applied_mean is None else self.applied_mean[1:]

    # ------------------------------------------------------------------ payload
    def command_payload(self, delta_kg) -> str:
        """A runtime pick-up (+kg) or release (-kg), applied at the next physics step; refused
        (and the refusal returned, else "") if the mass would leave (0, max take-off mass] or
        drop below the empty vehicle's (quad_common.validate.payload_change_error)."""
        carried = self.state.payload_kg + sum(self._pending)
        why = payload_change_error(carried, delta_kg, self.vehicle.mass_kg,
                                   self.vehicle.max_takeoff_mass_kg)
        if why:
            self.commands_refused += 1
            self.last_refusal = f"{delta_kg:+g} kg refused: {why}"
            return self.last_refusal
        self._pending.append(delta_kg)
        return ""

    def take_changes(self) -> list[PayloadChange]:
        """The payload changes applied since the last call, in order."""
        out, self._changes = self._changes, []
        return out

    def _change(self, delta_kg, offset_b_m, commanded: bool):
        self.state = self.physics.change_payload(self.state, self.vehicle, delta_kg, offset_b_m)
        self._changes.append(PayloadChange(self.k, delta_kg, self.mass_kg, commanded))

    def _apply_events(self):
        evs = self._events
        while self._next_event < len(evs) and evs[self._next_event][0] <= self.k:
            ev = evs[self._next_event][1]
            self._change(ev.delta_kg, ev.offset_b_m, False)
            self._next_event += 1

    def _apply_commands(self):
        for delta in self._pending:
            self._change(delta, self.command_offset_b_m, True)
            self.commands_accepted += 1
        self._pending = []

    # ------------------------------------------------------------------ sensors
    def measure(self, key=None):
        """The odometry content of the tick ``key`` (default: the stamp ``t_ns``) through the
        sensor model: drawn once per tick, a re-sent tick repeats it."""
        key = self.t_ns if key is None else key
        if self._meas_key != key:
            self._meas_key = key
            self._meas = self.sensor.measure()
        return self._meas


@dataclass(frozen=True)
class RealtimeTick:
    """One realtime timer tick on the stamp grid."""

    stamp_ns: int
    #: inner periods from the previous tick's stamp to this one (1 at the first tick)
    periods: int
    #: the stamps of the ticks the timer skipped in between (no odometry was published for them)
    skipped: range


class RealtimeGrid:
    """The realtime mode's stamps: t0 + n T_inner, t0 the outer tick at or before the first call.

    The timer fires on that grid, late by its latency, so stamps step by exactly one inner period
    and outer ticks are multiples of T_outer. A tick the timer skipped (a callback more than a
    period late) leaves a gap in the stamps that the controllers count as a missed odometry
    message; the vehicle counts it too (``skipped_ticks``) and flies it (:meth:`catch_up`).
    """

    def __init__(self, rates: Rates):
        self.rates = rates
        self.t0_ns = None
        self.tick = None  #: n of the last stamp
        self.ticks = 0  #: timer ticks seen
        self.skipped_ticks = 0
        self.slipped_ticks = 0  #: inner periods not integrated (stalls beyond the catch-up)
        self.max_tick_gap_s = 0.0  #: the largest gap between two ticks after the first second
        self._prev_now_ns = None

    def delay_to_outer_ns(self, now_ns: int) -> int:
        """How long from ``now_ns`` to the next outer tick of the wall clock (0 on one): a timer
        started then fires on the grid."""
        outer = self.rates.outer_ns
        return (outer - now_ns % outer) % outer

    def stamp(self, now_ns: int) -> RealtimeTick:
        """The stamp of a timer tick at wall time ``now_ns``; a late tick then an early one
        keep unique stamps (the second takes the next slot)."""
        inner = self.rates.inner_ns
        if self.t0_ns is None:
            self.t0_ns = now_ns - now_ns % self.rates.outer_ns
        n = (now_ns - self.t0_ns) // inner
        last = self.tick
        skipped = range(0)
        if last is not None:
            if n <= last:
                n = last + 1
            else:
                self.skipped_ticks += n - last - 1
                skipped = range(self.t0_ns + (last + 1) * inner, self.t0_ns + n * inner, inner)
        self.tick = n
        if self._prev_now_ns is not None and self.ticks >= self.rates.inner_hz:  # after 1 s
            self.max_tick_gap_s = max(self.max_tick_gap_s, (now_ns - self._prev_now_ns) * 1e-9)
        self._prev_now_ns = now_ns
        self.ticks += 1
        return RealtimeTick(self.t0_ns + n * inner, n - last if last is not None else 1, skipped)

    def catch_up(self, periods: int, limit: int = MAX_CATCH_UP_TICKS) -> int:
        """How many of ``periods`` inner periods to integrate now (at most ``limit``); the rest
        slips the vehicle's time and is counted (``slipped_ticks``)."""
        n = min(periods, limit)
        self.slipped_ticks += periods - n
        return n

    @property
    def slipped_s(self) -> float:
        return self.slipped_ticks * self.rates.inner_ns * 1e-9
