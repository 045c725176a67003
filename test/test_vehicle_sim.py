"""The ROS-free vehicle core (quad_sim_node.core.vehicle_sim): payload changes through the physics
backend, the mean applied wrench, the sensor draw per tick, the realtime stamp grid, and a flight
through the core against the simulator node's former per-step loop."""

import math

import numpy as np
import pytest

from quad_common.timegrid import Rates
from quad_sim_node.core import plant, world
from quad_sim_node.core.sensors import SensorModel
from quad_sim_node.core.vehicle_sim import (
    MAX_CATCH_UP_TICKS,
    RealtimeGrid,
    VehicleSim,
    initial_state,
)

MS = 1_000_000
EVENTS = [{"t_s": 0.0, "delta_kg": -0.5}, {"t_s": 0.013, "delta_kg": -1.0},
          {"t_s": 0.1, "delta_kg": 0.5, "offset_b_m": [0.0, 0.02, -0.05]}]


def _world(name="realistic", events=EVENTS):
    return world.load(name, overrides={"payload": {"events": events}})


def _command(w, i, mass_kg):
    """A deterministic open-loop wrench for inner tick i: hover and a slow torque wobble."""
    return (mass_kg * w.vehicle.gravity_m_s2 * (1.0 + 0.02 * math.sin(0.3 * i)),
            (0.01 * math.sin(0.2 * i), -0.01 * math.cos(0.25 * i), 0.005 * math.sin(0.1 * i)))


class RecordingPlant:
    """Our RK4 plant, recording the payload changes asked of it."""

    def __init__(self):
        self.changes = []

    def change_payload(self, state, vehicle, delta_kg, offset_b_m=None):
        self.changes.append((delta_kg, offset_b_m))
        return plant.change_payload(state, vehicle, delta_kg, offset_b_m)

    def step(self, *args):
        return plant.step(*args)


# ---------------------------------------------------------------------------- the flight
def _old_loop(w, ticks):
    """The simulator node's loop before the split (QuadSimNode._advance, _apply_events, _measure),
    verbatim but for the ROS calls: (true states, measurements, applied means, masses) per tick."""
    veh, r = w.vehicle, w.rates
    h_s, div_in = r.physics_s, r.inner_div
    ps = plant.initial_state(veh, w.payload.initial_kg, w.payload.offset_b_m)
    events = [(int(round(e.t_s * r.physics_hz)), e) for e in w.events]
    ev_i, k = 0, 0
    sensor = SensorModel(w.sensors, r.physics_hz)
    sensor.push(ps.x)

    def apply_events():
        nonlocal ps, ev_i
        while ev_i < len(events) and events[ev_i][0] <= k:
            ev = events[ev_i][1]
            ps = plant.change_payload(ps, veh, ev.delta_kg, ev.offset_b_m)
            ev_i += 1

    apply_events()
    out = []
    for i in range(ticks):
        xm = sensor.measure()
        thrust, tau = _command(w, i, ps.mass_kg(veh))
        acc = [0.0, 0.0, 0.0, 0.0]
        for _ in range(div_in):
            ps, a = plant.step(ps, thrust, tau, h_s, veh, w.disturbances)
            sensor.push(ps.x)
            acc = [acc[0] + a.thrust_n, acc[1] + a.tau_nm[0], acc[2] + a.tau_nm[1],
                   acc[3] + a.tau_nm[2]]
            k += 1
            apply_events()
        out.append((ps.x, xm, tuple(v / div_in for v in acc), ps.mass_kg(veh)))
    return out


def _core_loop(w, ticks):
    sim = VehicleSim.for_world(w)
    out = []
    for i in range(ticks):
        xm = sim.measure()
        mean = sim.advance(*_command(w, i, sim.mass_kg))
        out.append((sim.state.x, xm, mean, sim.mass_kg))
    return out, sim


def test_a_flight_through_the_core_equals_the_former_per_step_loop():
    """Rotors with lag, an off-centre payload, wind, sensor noise and delay, events at t = 0, in
    the middle of an inner period (13 ms) and with a new offset: equal to the last bit."""
    ticks = 100
    old = _old_loop(_world(), ticks)
    new, sim = _core_loop(_world(), ticks)
    assert new == old
    assert sim.k == ticks * sim.rates.inner_div and sim.t_ns == ticks * sim.rates.inner_ns
    assert sim.state.payload_offset_b_m == (0.0, 0.02, -0.05)


def test_a_batch_flies_like_its_members_one_by_one():
    w = _world("paper")
    pay = np.array([3.0, 2.5, 2.0])
    batch = VehicleSim.for_world(w, payload_kg=pay, x0=tuple(np.zeros(3) for _ in range(12)))
    ones = [VehicleSim.for_world(w, payload_kg=pay[i:i + 1],
                                 x0=tuple(np.zeros(1) for _ in range(12))) for i in range(3)]
    for i in range(50):
        thrust, tau = _command(w, i, batch.mass_kg)
        batch.advance(thrust, tau)
        for j, one in enumerate(ones):
            one.advance(thrust[j:j + 1], tau)
    for j, one in enumerate(ones):
        for a, b in zip(batch.state.x, one.state.x):
            assert a[j] == b[0]
        assert batch.applied_mean[0][j] == one.applied_mean[0][0]
    np.testing.assert_array_equal(batch.state.payload_kg, pay - 0.5 - 1.0 + 0.5)  # t = 0.1 s


# ---------------------------------------------------------------------------- payload
def test_events_are_applied_right_after_the_step_that_reaches_them():
    sim = VehicleSim.for_world(_world())
    first = sim.take_changes()
    assert [(c.step, c.delta_kg, c.commanded) for c in first] == [(0, -0.5, False)]
    carried = sim.state.payload_kg
    thrust, tau = _command(sim, 0, sim.mass_kg)
    for _ in range(12):
        sim.step(thrust, tau)
    assert sim.state.payload_kg == carried and sim.take_changes() == []
    sim.step(thrust, tau)  # reaches k = 13, t = 13 ms: mid inner period (2 steps per period)
    (ch,) = sim.take_changes()
    assert (ch.step, ch.delta_kg) == (13, -1.0)
    assert ch.mass_kg == sim.mass_kg == sim.vehicle.mass_kg + carried - 1.0


def test_payload_commands_and_events_go_through_the_physics_backend():
    """Before the split, the node's _apply_commands called plant.change_payload itself, past the
    backend (MuJoCo then only saw the new mass because its step re-synced it)."""
    w = _world()
    backend = RecordingPlant()
    sim = VehicleSim.for_world(w, physics=backend)
    assert backend.changes == [(-0.5, w.events[0].offset_b_m)]
    assert sim.command_payload(0.25) == ""
    assert len(backend.changes) == 1  # at the next physics step, not at once
    sim.step(*_command(w, 0, sim.mass_kg))
    assert backend.changes[1] == (0.25, w.payload.offset_b_m)
    (ch,) = sim.take_changes()[-1:]
    assert (ch.step, ch.delta_kg, ch.commanded) == (0, 0.25, True)
    assert sim.commands_accepted == 1 and sim.commands_refused == 0


def test_a_payload_command_beyond_the_limits_is_refused_counting_those_pending():
    w = _world("paper", events=[])
    sim = VehicleSim.for_world(w)
    room = w.vehicle.max_takeoff_mass_kg - sim.mass_kg  # 5 - 3.875 kg
    assert sim.command_payload(room - 0.1) == ""
    why = sim.command_payload(0.2)  # fits alone, not with the pending pick-up
    assert "above the maximum take-off mass" in why and why == sim.last_refusal
    assert "releases" in sim.command_payload(-(sim.state.payload_kg + room))
    assert sim.commands_refused == 2
    sim.step(*_command(w, 0, sim.mass_kg))
    assert sim.mass_kg == pytest.approx(w.vehicle.max_takeoff_mass_kg - 0.1)
    assert sim.commands_accepted == 1


# ---------------------------------------------------------------------------- wrench, sensors
def test_the_mean_applied_wrench_is_over_the_last_inner_period():
    w = _world(events=[])  # rotors with lag: the applied wrench differs from the command
    sim = VehicleSim.for_world(w)
    assert sim.applied_mean is None and sim.applied_torque_mean() is None
    cmd = _command(w, 3, sim.mass_kg)
    sim.advance(*cmd)
    state = sim.state
    applied = []
    sim.step(*cmd)
    applied.append(sim.applied)
    first = sim.applied_mean
    sim.step(*cmd)
    applied.append(sim.applied)
    assert sim.applied_mean != first  # updated at the end of the period only
    div = w.rates.inner_div
    assert div == 2
    want = ((0.0 + applied[0].thrust_n + applied[1].thrust_n) / div,) + tuple(
        (0.0 + a + b) / div for a, b in zip(applied[0].tau_nm, applied[1].tau_nm))
    assert sim.applied_mean == want
    assert sim.applied_torque_mean() == want[1:]
    # what the plant applies, step by step
    s, a0 = plant.step(state, *cmd, w.rates.physics_s, w.vehicle, w.disturbances)
    assert a0 == applied[0]
    assert abs(want[0] - cmd[0]) > 1e-6  # the lag shows


def test_saturated_inner_periods_are_counted():
    w = _world(events=[])
    sim = VehicleSim.for_world(w)
    sim.advance(200.0, (0.0, 0.0, 0.0))  # far above the rotors' 76 N
    sim.advance(sim.mass_kg * 9.81, (0.0, 0.0, 0.0))
    assert sim.saturated_ticks == 1


def test_one_sensor_draw_per_tick_and_a_resent_tick_repeats_it():
    sim = VehicleSim.for_world(_world())  # noisy odometry
    a = sim.measure(10)
    assert sim.measure(10) == a
    b = sim.measure(11)
    assert b != a and sim.measure(11) == b
    assert sim.measure() != b  # key t_ns = 0: a new tick


def test_initial_state_is_the_worlds_vehicle_at_rest():
    w = _world()
    s = initial_state(w)
    assert s.x == (0.0,) * 12 and s.payload_kg == w.payload.initial_kg
    assert initial_state(w, payload_kg=1.0).payload_kg == 1.0


# ---------------------------------------------------------------------------- realtime grid
T0 = 1_000_000_000_000  # on the outer grid


def test_realtime_stamps_start_on_an_outer_tick_and_step_by_one_period():
    r = Rates()  # 1000/500/100 Hz: 2 ms inner, 10 ms outer
    g = RealtimeGrid(r)
    first = g.stamp(T0 + 7 * MS + 300)
    assert g.t0_ns == T0 and first.stamp_ns == T0 + 6 * MS and first.periods == 1
    t = g.stamp(T0 + 8 * MS + 900_000)
    assert (t.stamp_ns, t.periods, list(t.skipped)) == (T0 + 8 * MS, 1, [])
    assert g.delay_to_outer_ns(T0 + 3 * MS) == 7 * MS and g.delay_to_outer_ns(T0) == 0


def test_realtime_skipped_ticks_are_counted_and_named():
    g = RealtimeGrid(Rates())
    g.stamp(T0)
    t = g.stamp(T0 + 10 * MS + 5)  # 4 ticks skipped
    assert t.stamp_ns == T0 + 10 * MS and t.periods == 5
    assert list(t.skipped) == [T0 + k * 2 * MS for k in range(1, 5)]
    assert g.skipped_ticks == 4


def test_realtime_a_late_tick_then_an_early_one_keep_unique_stamps():
    g = RealtimeGrid(Rates())
    g.stamp(T0)
    g.stamp(T0 + 3 * MS)  # slot 1
    t = g.stamp(T0 + 3 * MS + 500)  # still slot 1: takes slot 2
    assert t.stamp_ns == T0 + 4 * MS and t.periods == 1 and g.skipped_ticks == 0


def test_realtime_catch_up_is_bounded_and_the_rest_slips():
    r = Rates()
    g = RealtimeGrid(r)
    assert g.catch_up(3) == 3 and g.slipped_ticks == 0
    assert g.catch_up(MAX_CATCH_UP_TICKS + 7) == MAX_CATCH_UP_TICKS
    assert g.catch_up(50, limit=10) == 10
    assert g.slipped_ticks == 7 + 40
    assert g.slipped_s == pytest.approx(47 * r.inner_ns * 1e-9)


def test_realtime_max_tick_gap_is_measured_after_the_first_second():
    r = Rates()
    g = RealtimeGrid(r)
    for n in range(r.inner_hz):
        g.stamp(T0 + n * 2 * MS + (50 * MS if n == 10 else 0))  # a stall in the first second
    assert g.max_tick_gap_s == 0.0
    g.stamp(T0 + 1000 * MS + 30 * MS)
    assert g.max_tick_gap_s == pytest.approx(32e-3)
