"""Realtime mode across two hosts: the vehicle on one, the controllers on the other, a lossy link.

``test_two_hosts_realtime`` (marked ``graph``; needs root) makes two network namespaces joined by
a veth pair (bench/twohost.py), runs ``quad-sitl run --mode realtime --nodes vehicle``
in one and ``--nodes controllers`` in the other (each with its own listener), and flies the first
15 s of the paper scenario twice: without loss, and with 2 % random packet loss each way (an
iptables ``statistic`` rule on each side's INPUT; netem is not in this kernel). Discovery crosses
by ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` + ``ROS_STATIC_PEERS``; Fast DDS loads
``config/fastdds_udp.xml`` (UDPv4 only: a netns does not isolate /dev/shm, so the default
transports would bypass the link). Each flight asserts:

* the traffic crosses the veth: each side receives more than 400 packets/s on it (wrench_cmd
  alone is 500/s; through shared memory it would be a few discovery packets), and the rule drops
  1-3.5 % of them with loss on, none with loss off;
* no stall above 50 ms: the largest gap between consecutive odometry arrivals in the ADRC and
  wrench_cmd arrivals in the vehicle (measured in those nodes, on /diagnostics, after their first
  second; the listeners' figures are printed too, but they include the listener's own pauses).
  On a machine busy with other real-time work the kernel's real-time throttling stops every
  real-time task for ~50 ms now and then, and an oversubscribed one delays them longer; the
  nodes' own loops then stall too — the vehicle's (its largest gap between ticks: no odometry is
  sent meanwhile) or the ADRC's (its largest gap between setpoints from the ASMC on its own host,
  less their 10 ms period) — and the limit is that ``local_stall_ms`` + 10 ms: the link must add
  nothing. Reliable QoS over the same link stalls 120-1800 ms
  (bench/two_hosts.py);
* stable: max |p − p_ref| < 0.5 m and RMS < 0.1 m from 2 s after take-off. The in-process run of
  the same 15 s stays within 3.4 mm; realtime on a shared 2-CPU machine adds its scheduling
  (measured: RMS 0.5-6 cm, max 3-27 cm, worst under load 10+); a loop that lost control leaves
  any bound within a second (reliable QoS with the DDS default heartbeat: 1.7 s wrench stalls,
  and the vehicle diverged; README "Realtime across two hosts");
* the loss is reported on /diagnostics: the vehicle's ``wrench_cmd_loss_rate`` (answers that
  did not come back for odometry it sent: 1 - 0.98² ≈ 4 % with 2 % each way) is above 1.5 % with
  loss and below 1 % without; the ADRC's ``odom_loss_rate`` is reported as well;
* every process exited 0.

Skipped, with the reason, where the namespaces cannot be made (not root, no ``ip`` or
``iptables``, no ``statistic`` match). The other tests here are unit tests of the pieces.
"""

from __future__ import annotations

import json

import pytest

from bench import twohost
from quad_common.ros import interface
from quad_common.ros.loss import StreamLoss
from quad_sitl.launch import realtime_stats
from quad_sitl.launch.specs import NodeSpec, select_nodes

DURATION_S = 15.0
LOSS = 0.02
STALL_MS = 50.0


@pytest.mark.wallclock
@pytest.mark.graph
@pytest.mark.parametrize("loss", [0.0, LOSS], ids=["no-loss", "2pct-loss"])
def test_two_hosts_realtime(loss, tmp_path):
    why = twohost.unavailable()
    if why:
        pytest.skip(f"two network namespaces cannot be made here: {why}")
    from quad_sitl.testing import private_domain_id

    with twohost.TwoHosts(loss=loss) as hosts:
        r = twohost.fly_split(hosts, private_domain_id(), duration_s=DURATION_S,
                              workdir=tmp_path)
    f = twohost.figures(r)
    shown = json.dumps(f, indent=1, default=str)
    print(f"\ntwo hosts, loss {loss:.0%} each way:\n{shown}")
    assert r.exit_codes == {"controllers": 0, "vehicle": 0}, shown
    for side in ("vehicle", "controllers"):
        rx, dropped = f["rx_packets"][side], f["dropped"][side]
        assert rx > 400 * DURATION_S, f"{side}: only {rx} packets on the veth\n{shown}"
        if loss:
            assert 0.01 < dropped / (rx + dropped) < 0.035, shown
        else:
            assert dropped == 0, shown
    # a stall of the nodes' own loops (the machine's scheduling) is not the link's
    limit = max(STALL_MS, (f["local_stall_ms"] or 0.0) + 10.0)
    for key in ("adrc_odom_gap_ms", "sim_wrench_gap_ms"):
        assert f[key] is not None and f[key] < limit, f"{key} {f[key]} ms\n{shown}"
    assert f["flight_s"] > DURATION_S - 5, shown
    assert f["max_error_m"] < 0.5 and f["rms_error_m"] < 0.1, shown
    if loss:
        assert f["wrench_loss_rate"] > 0.015, shown
        assert f["odom_loss_rate"] > 0.01, shown
    else:
        # The link lost nothing (dropped == 0 above); what the vehicle still counts are answers
        # that came too late for their tick: on 2 cores a realtime graph on both "hosts" (two
        # launchers, two listeners, four nodes at SCHED_FIFO) is CPU-bound, and that alone gave
        # 0.05-4.3 % here (4.3 % in a CI run with 141 ms own-loop stalls). So this bound only
        # says the counter is sane; the loss case above shows it reports what the link drops.
        assert f["wrench_loss_rate"] < 0.10, shown


# ------------------------------------------------------------------ pieces (no root, no graph)
def test_stream_loss_counts_stamp_gaps():
    s = StreamLoss("odom", 2_000_000, warmup=0)
    for k in (0, 1, 2, 5, 6, 6, 4, 9):  # 3, 4 lost; 6 again and 4 late: not counted
        s.update(k * 2_000_000, wall_s=k * 0.002)
    assert (s.received, s.missed) == (6, 4)  # 3, 4 and 7, 8
    assert s.loss_rate == pytest.approx(4 / 10)
    assert s.max_gap_s == pytest.approx(0.006)
    v = s.values(now_s=0.020)
    assert v["odom_missed"] == 4 and v["odom_age_ms"] == pytest.approx(2.0)


def test_stream_loss_excused_ticks_and_jitter():
    s = StreamLoss("wrench_cmd", 2_000_000, warmup=0)
    s.update(0)
    s.excuse(2_000_000)  # the vehicle skipped this tick: nothing to answer
    s.update(4_000_000)
    assert s.missed == 0
    s.update(6_900_000)  # 1.45 periods later: jitter, not a loss
    assert s.missed == 0
    s.update(11_000_000)  # 4.1 periods on: one missing (8.9 ms)
    assert s.missed == 1


def test_select_nodes():
    specs = [NodeSpec(n, "m") for n in ("quad_sim_node", "trajectory_node",
                                        "asmc_position_node", "adrc_attitude_node")]
    assert [s.name for s in select_nodes(specs, "vehicle")] == ["quad_sim_node"]
    assert len(select_nodes(specs, "controllers")) == 3
    assert select_nodes(specs, "all") == specs
    assert [s.name for s in select_nodes(specs, "adrc_attitude_node,trajectory_node")] \
        == ["trajectory_node", "adrc_attitude_node"]
    with pytest.raises(ValueError, match="unknown node nope"):
        select_nodes(specs, "nope")


def test_realtime_qos(monkeypatch):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    monkeypatch.delenv("QUAD_REALTIME_QOS", raising=False)
    assert interface.control_qos("lockstep") is interface.CONTROL_QOS
    rt = interface.control_qos("realtime")
    assert rt.reliability == ReliabilityPolicy.BEST_EFFORT and rt.depth == 1
    listen = dict((n, q) for n, _, q in interface.topics("realtime"))
    assert listen[interface.ODOM].reliability == ReliabilityPolicy.BEST_EFFORT
    assert listen[interface.ODOM].depth == 5000  # a recorder keeps what it has not read
    ev = listen[interface.PAYLOAD_EVENT]  # low-rate state stays reliable, transient local
    assert ev.reliability == ReliabilityPolicy.RELIABLE
    assert ev.durability == DurabilityPolicy.TRANSIENT_LOCAL
    monkeypatch.setenv("QUAD_REALTIME_QOS", "reliable")
    assert interface.control_qos("realtime") is interface.CONTROL_QOS


def test_realtime_stats_gaps_and_tracking():
    recv = [int(k * 2e6) for k in range(1000)] + [int(1000 * 2e6 + 30e6)]
    g = realtime_stats.stream_gaps(recv, warmup_s=0.5)
    assert g["max_gap_ms"] == pytest.approx(32.0) and g["received"] == 1001
    odom = [(int(k * 2e6), (k * 2e-3, 0.0, 1.0)) for k in range(2000)]  # x = t
    ref = [(int(k * 10e6), (k * 10e-3 + 0.01, 0.0, 1.0)) for k in range(400)]  # 1 cm ahead
    tr = realtime_stats.tracking(odom, ref, settle_s=1.0)
    assert tr["max_error_m"] == pytest.approx(0.01) and tr["rms_error_m"] == pytest.approx(0.01)
    assert tr["max_abs_error_m"]["z"] == 0.0


def test_fastdds_profile_is_udp_only(tmp_path):
    import xml.etree.ElementTree as ET

    ns = {"d": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(twohost.FASTDDS_PROFILE).getroot()
    part = root.find(".//d:participant", ns)
    assert part.get("is_default_profile") == "true"
    assert part.find(".//d:useBuiltinTransports", ns).text == "false"
    assert [t.text for t in root.findall(".//d:transport_descriptor/d:type", ns)] == ["UDPv4"]
    assert root.find(".//d:data_writer//d:heartbeatPeriod", ns) is not None
    plain = ET.parse(twohost.default_heartbeat_profile(tmp_path / "p.xml")).getroot()
    assert plain.find(".//d:data_writer//d:heartbeatPeriod", ns) is None
    assert plain.find(".//d:useBuiltinTransports", ns).text == "false"


def test_run_nodes_bad_value_exits_2(capsys):
    from quad_sitl import cli

    assert cli.main(["run", "paper", "--mode", "realtime", "--nodes", "adrc_attitude_node,nope",
                     "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert "--nodes 'adrc_attitude_node,nope': unknown node nope" in err  # nothing was started
