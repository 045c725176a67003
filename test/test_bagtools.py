"""Tests of the bag tools: ``quad-sitl run --record``, ``play``, ``replay-check``, ``report``.

The recording tests run the node graph for a few seconds (marked ``graph``); the others use the
committed reference bag (bags/reference/paper-35s, bags/README.md) or small bags written here.
The writer itself is tested against independent readers in test_bag.py; here the recorded bags are
also read with the MCAP reference reader (``mcap``), independently of quad_sitl.bag.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("mcap")

from quad_sitl import cli, overrides  # noqa: E402
from quad_sitl.bag import BagReader, BagWriter  # noqa: E402
from quad_sitl.testing import child_pids as _children  # noqa: E402
from quad_sitl.testing import private_domain_id  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
REF = REPO / "bags" / "reference" / "paper-35s"
SIM_JSON_KEYS = {"scenario", "steady_state", "mass_events", "peaks", "real_time_factor"}
FIGURES = ("overview.png", "path_3d.png", "position_error.png", "attitude.png", "mass.png",
           "thrust_torque.png", "eso_disturbance.png")


def _env(**extra):
    env = dict(os.environ, PYTHONPATH=str(REPO), ROS_DOMAIN_ID=str(private_domain_id()))
    env.update(extra)
    return env


def _sitl(*args, env=None, timeout=240):
    return subprocess.run([sys.executable, "-m", "quad_sitl", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=REPO,
                          env=env or _env())


def _mcap_summary(bag: Path):
    """The MCAP summary as the reference reader sees it (None: the file has none)."""
    from mcap.reader import make_reader

    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:
        try:
            return make_reader(f).get_summary()
        except Exception:  # noqa: BLE001 - a file cut off: no footer, no summary
            return None


def _channel_counts(summary):
    topics = {cid: ch.topic for cid, ch in summary.channels.items()}
    counts = {topics[cid]: n for cid, n in summary.statistics.channel_message_counts.items()}
    return {t: counts.get(t, 0) for t in topics.values()}  # channels without messages: 0


def _metadata_counts(bag: Path):
    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    except (OSError, TypeError, KeyError, yaml.YAMLError):
        return {}
    return {t["topic_metadata"]["name"]: t["message_count"]
            for t in info["topics_with_message_count"] or []}


def _wait_for_messages(bag: Path, proc, topic="/quad/odom", n=1000, timeout_s=120):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if _metadata_counts(bag).get(topic, 0) >= n:
            return
        time.sleep(0.2)
    raise AssertionError(f"{topic} did not reach {n} messages in {bag}")


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _cmdline(pid):
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _end_children(pids, timeout_s=15.0):
    """Wait for the graph's nodes to end (PR_SET_PDEATHSIG sends them SIGTERM when the launcher
    dies); end any left by its PID, so that no test leaves a process behind."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.1)
    for p in pids:
        if _alive(p):
            os.kill(p, signal.SIGTERM)


@pytest.fixture(scope="module")
def ref_source():
    from quad_sitl.bagtools import BagSource

    return BagSource(REF)


# -- the recorder itself ------------------------------------------------------------------------
def test_recorder_log_times_and_counted_drops(tmp_path):
    """Log times (lockstep: header stamp, else the latest sim time; realtime: receive time) and a
    writer that falls behind: what it cannot take is dropped *and counted*, in the bag too."""
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    from quad_sitl.bag import BagError
    from quad_sitl.bagtools import report
    from quad_sitl.bagtools.record import Recorder, select_topics
    from quad_sitl.bagtools.source import BagSource

    topics = select_topics("/quad", ["odom", "mass_estimate", "/diagnostics"])
    assert [t[0] for t in topics] == ["/quad/odom", "/quad/mass_estimate", "/diagnostics"]
    with pytest.raises(BagError, match="'nosuch' is not a topic of the interface"):
        select_topics("/quad", ["nosuch"])
    odom = Odometry()
    odom.header.stamp = Time(sec=1, nanosec=2_000_000)
    diag = DiagnosticArray()
    diag.header.stamp = Time(sec=1_700_000_000)  # a wall-clock stamp (the simulator's)
    o, f, d = (serialize_message(m) for m in (odom, Float64(data=2.0), diag))
    rec = Recorder(tmp_path / "lockstep", topics, max_queue=50)
    assert rec.log_time("/quad/mass_estimate", f, 5) == 0  # no sim time seen yet
    assert rec.log_time("/quad/odom", o, 5) == 1_002_000_000
    assert rec.log_time("/quad/mass_estimate", f, 5) == 1_002_000_000
    assert rec.log_time("/diagnostics", d, 5) == 1_002_000_000
    assert rec.wait_final_tick(1_002_000_000, timeout_s=1.0, quiet_s=0.0)
    assert not rec.wait_final_tick(1_010_000_000, timeout_s=0.05)  # odom is 8 ms short
    assert rec.missing_final_tick == {"/quad/odom": pytest.approx(0.008)}
    for _ in range(20000):  # a burst the writer thread cannot keep up with
        rec.sink("/quad/odom", "nav_msgs/msg/Odometry", o, 0)
    rec.sink("/quad/tracking_error", "geometry_msgs/msg/Vector3Stamped", o, 0)  # not selected
    st = rec.close()
    assert st.total_dropped > 0 and st.total + st.total_dropped == 20000 and st.ignored == 1
    src = BagSource(tmp_path / "lockstep")
    assert src.counts["/quad/odom"] == st.total
    lines = report._lines(report.recording_summary(src))
    assert lines == [f"warning: the recorder dropped messages: /quad/odom={st.total_dropped}"]
    rt = Recorder(tmp_path / "realtime", topics, mode="realtime")
    assert rt.log_time("/quad/odom", o, 123456789) == 123456789
    rt.close()


def test_a_realtime_recording_offers_the_realtime_qos(tmp_path):
    """The bag says what the publishers offered: in realtime the control streams are best effort,
    keep last 1 (a player then offers the same); telemetry stays reliable; lockstep all
    reliable."""
    from rclpy.qos import ReliabilityPolicy

    from quad_sitl.bag.qos import qos_to_rclpy
    from quad_sitl.bagtools.record import Recorder, select_topics

    for mode, odom_rel, depth in (("realtime", ReliabilityPolicy.BEST_EFFORT, 1),
                                  ("lockstep", ReliabilityPolicy.RELIABLE, 5000)):
        topics = select_topics("/quad", ["odom", "wrench_cmd", "mass_estimate"], mode)
        Recorder(tmp_path / mode, topics, mode=mode).close()
        offered = {t.name: qos_to_rclpy(t.offered_qos_profiles[0])
                   for t in BagReader(tmp_path / mode).topics}
        for name in ("/quad/odom", "/quad/wrench_cmd"):
            assert (offered[name].reliability, offered[name].depth) == (odom_rel, depth), mode
        assert offered["/quad/mass_estimate"].reliability == ReliabilityPolicy.RELIABLE


# -- recording -----------------------------------------------------------------------------------
@pytest.mark.graph
def test_lockstep_run_records_exactly_what_was_published(tmp_path):
    """3 s of lockstep: every topic holds exactly what the nodes publish (the protocol fixes the
    counts: odometry and wrench per inner tick, telemetry per outer tick, references 0.2 s
    ahead), every stamp once, and the report is written next to the bag."""
    bag = tmp_path / "run3s"
    # a re-sent tick (the vehicle re-sends after 0.5 s of wall time without an answer, as on a
    # loaded machine) repeats its messages: this test counts the protocol, not the re-sends
    r = _sitl("run", "paper", "--duration", 3, "--record", bag, "--quiet",
              "--vehicle-param", "resend_after_s=5.0")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "bag finalised" in r.stdout
    assert "DROPPED" not in r.stderr and "counts differ" not in r.stderr
    assert "final tick" not in r.stdout + r.stderr, r.stdout + r.stderr  # no topic ends early
    n_in, n_out = 3 * 500 + 1, 3 * 100 + 1  # ticks 0 .. 3 s inclusive
    expected = {"/clock": 3 * 20 + 1, "/quad/odom": n_in, "/quad/wrench_cmd": n_in,
                "/quad/reference": n_out + 20, "/quad/wrench_applied": n_out - 1,
                "/quad/payload/event": 0, "/quad/payload/command": 0}
    for name in ("odom_outer", "ground_truth/odom", "attitude_setpoint", "thrust_setpoint",
                 "mass_estimate", "inertia_estimate", "payload/mass", "payload/inertia",
                 "asmc/sliding_surface", "asmc/disturbance_estimate", "tracking_error",
                 "adrc/disturbance_estimate", "adrc/euler_rate_setpoint"):
        expected[f"/quad/{name}"] = n_out
    counts = _channel_counts(_mcap_summary(bag))  # the MCAP reference reader
    diag = counts.pop("/diagnostics", 0)
    assert diag > 0
    assert {k: counts.get(k, 0) for k in expected} == expected
    # the visualization topics: /tf of every outer tick with Jazzy's tf2_msgs type (the built
    # interfaces/tf2_msgs), the static frames and the marker once, the paths as they grow
    viz = {"/tf": n_out, "/tf_static": 1, "/quad/vehicle_marker": 1}
    assert {k: counts.pop(k, 0) for k in viz} == viz
    assert counts.pop("/quad/path") >= 6 and counts.pop("/quad/reference_path") >= 6
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    tf_meta = [t["topic_metadata"] for t in meta["topics_with_message_count"]
               if t["topic_metadata"]["name"] == "/tf"]
    assert tf_meta[0]["type"] == "tf2_msgs/msg/TFMessage"
    assert tf_meta[0]["type_description_hash"].startswith("RIHS01_e369d0f05a23ae52508854b66f6aa0")
    metadata = _metadata_counts(bag)
    for k in (*viz, "/quad/path", "/quad/reference_path"):
        metadata.pop(k)
    assert metadata == {**expected, "/diagnostics": diag}
    reader = BagReader(bag)
    assert not reader.truncated and reader.metadata["custom_data"]["quad_sitl.dropped"] == "{}"
    from quad_sitl.bagtools import BagSource

    periods = {"/clock": 50_000_000, "/quad/odom": 2_000_000, "/quad/wrench_cmd": 2_000_000}
    for name, count, uniq, period, gaps, dups in BagSource(bag).completeness():
        assert (count, uniq, period, gaps, dups) == (
            expected[name], expected[name], periods.get(name, 10_000_000), 0, 0), name
    st = BagSource(bag).stamps("/quad/odom")
    assert st[0] == 0 and st[-1] == 3 * 10**9 and np.all(np.diff(st) == 2_000_000)
    for f in ("results.txt", "results.json", "recording.json", *FIGURES):
        assert (bag / "report" / f).is_file(), f


@pytest.mark.graph
def test_sigint_finalises_the_bag(tmp_path):
    bag = tmp_path / "interrupted"
    p = subprocess.Popen([sys.executable, "-m", "quad_sitl", "run", "paper", "--duration",
                          "120", "--record", str(bag), "--no-report", "--quiet"], cwd=REPO,
                         env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_messages(bag, p, n=1500)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.terminate()
            p.wait(30)
    assert p.returncode == 0, out + err
    summary = _mcap_summary(bag)
    assert summary is not None and summary.statistics is not None  # a complete MCAP file
    reader = BagReader(bag)
    assert not reader.truncated and reader.problems == []
    assert _metadata_counts(bag) == _channel_counts(summary)
    assert reader.metadata["custom_data"]["quad_sitl.end"] == "stopped by SIGINT"
    assert _channel_counts(summary)["/quad/odom"] >= 1500


@pytest.mark.graph
def test_sigkill_of_the_recorder_leaves_a_bag_reported_as_truncated(tmp_path):
    """The recorder (in the launcher) is killed: the bag ends after its last flushed chunk; the
    report says so and reports what is there -- no traceback. The killed launcher cannot remove
    its Fast DDS files (with discovery on localhost rmw_fastrtps uses shared memory whatever
    FASTDDS_BUILTIN_TRANSPORTS says): the test removes them as the launcher does after a killed
    node (quad_sitl.launch.shm), and then its listener's segment is gone."""
    from quad_sitl.launch import shm

    bag = tmp_path / "killed"
    env = _env(FASTDDS_BUILTIN_TRANSPORTS="UDPv4")
    p = subprocess.Popen([sys.executable, "-m", "quad_sitl", "run", "paper", "--duration",
                          "120", "--record", str(bag), "--no-report", "--quiet"], cwd=REPO,
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids = []
    try:
        _wait_for_messages(bag, p, n=2000)
        kids = _children(p.pid)
        theirs = {f for f in shm.mapped([p.pid]) if f.startswith("fastrtps_")}
        p.send_signal(signal.SIGKILL)
        p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
        _end_children(kids)
        left = shm.remove_unused()
    assert theirs and not theirs & set(shm.unused()), (theirs & set(shm.unused()), left)
    flushed = _metadata_counts(bag)["/quad/odom"]
    assert _mcap_summary(bag) is None  # no summary: the file was not closed
    r = _sitl("report", bag, "--out", tmp_path / "rep")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    assert "truncated" in r.stderr and "reporting the" in r.stderr
    rec = json.loads((tmp_path / "rep" / "recording.json").read_text())
    assert rec["truncated"] and rec["topics"]["/quad/odom"]["count"] >= flushed
    assert set(json.loads((tmp_path / "rep" / "results.json").read_text())) == SIM_JSON_KEYS


@pytest.mark.graph
def test_a_crashing_node_does_not_corrupt_the_bag(tmp_path):
    bag = tmp_path / "crash"
    env = _env(FASTDDS_BUILTIN_TRANSPORTS="UDPv4")
    p = subprocess.Popen([sys.executable, "-m", "quad_sitl", "run", "paper", "--duration",
                          "120", "--record", str(bag), "--no-report", "--quiet"], cwd=REPO,
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_messages(bag, p, n=1000)
        (victim,) = [c for c in _children(p.pid) if "asmc_position_node" in _cmdline(c)]
        os.kill(victim, signal.SIGKILL)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.terminate()
            p.wait(30)
    assert p.returncode == 1 and "asmc_position_node" in err
    assert "bag finalised" in out
    summary = _mcap_summary(bag)
    assert summary is not None and _metadata_counts(bag) == _channel_counts(summary)
    reader = BagReader(bag)
    assert not reader.truncated
    assert "asmc_position_node" in reader.metadata["custom_data"]["quad_sitl.end"]


# -- play ----------------------------------------------------------------------------------------
@pytest.mark.wallclock  # bag time against the wall clock: 0.64 s of lag once beside a wheel build
@pytest.mark.graph
def test_play_clock_drives_a_sim_time_subscriber_at_the_recorded_rate():
    """``play --clock --rate 2`` of the last 6 s of the reference bag: a use_sim_time node gets
    every reference, its clock reads the stamp of each (95 % within 2 /clock periods of bag
    time, 50 ms) and bag time advances at 2x wall time (within 5 %); the topics keep their
    recorded QoS (payload/event transient-local)."""
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from quad_common.ros import interface
    from quad_common.ros.runtime import make_executor, spin

    env = _env()
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]),
               signal_handler_options=SignalHandlerOptions.NO)
    node = Node("sim_time_listener", context=ctx,
                parameter_overrides=[Parameter("use_sim_time", value=True)])
    got = []

    def on_ref(m):
        got.append((time.monotonic(), node.get_clock().now().nanoseconds,
                    m.header.stamp.sec * 10**9 + m.header.stamp.nanosec))

    node.create_subscription(MultiDOFJointTrajectory, "/quad/reference", on_ref,
                             interface.CONTROL_QOS)
    events = []
    node.create_subscription(String, "/quad/payload/event", lambda m: events.append(m.data),
                             interface.EVENT_QOS)
    ex = make_executor(context=ctx)
    ex.add_node(node)
    done = threading.Event()
    th = threading.Thread(target=lambda: spin(ex, ctx, stop=done.is_set), daemon=True)
    th.start()
    qos = None
    try:
        p = subprocess.Popen([sys.executable, "-m", "quad_sitl", "play", str(REF), "--clock",
                              "100", "--rate", "2", "--start-offset", "29", "--delay", "0.5",
                              "--wait-for-subscribers", "60",
                              "--topics", "/quad/reference", "/quad/payload/event", "--quiet"],
                             cwd=REPO, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
        while p.poll() is None:
            info = node.get_publishers_info_by_topic("/quad/payload/event")
            qos = info[0].qos_profile if info else qos
            time.sleep(0.05)
        out = p.communicate()[0]
    finally:
        done.set()
        th.join(5)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert p.returncode == 0, out
    a = np.asarray(got, dtype=float)
    assert len(a) == 621, out  # every reference stamped 29.00 .. 35.20 s
    rate = np.polyfit(a[:, 0], a[:, 2] * 1e-9, 1)[0]
    assert rate == pytest.approx(2.0, rel=0.05)
    lag_s = (a[:, 1] - a[:, 2]) * 1e-9
    # one /clock period (10 ms of bag time) plus scheduling jitter under load
    assert np.percentile(np.abs(lag_s), 95) <= 0.05, lag_s
    assert qos is not None and qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert events == ["t=30.000 s release 1.5 kg: total 2.375 kg"]


# -- replay-check --------------------------------------------------------------------------------
def test_replay_check_reproduces_the_reference_bag(capsys):
    assert cli.main(["replay-check", str(REF)]) == 0
    out = capsys.readouterr().out
    assert "3501 ASMC and 17501 ADRC steps" in out and "replay-check: PASS" in out
    assert re.search(r"/quad/wrench_cmd +17501 compared +equal", out), out


def test_replay_check_with_a_changed_gain_fails_with_a_readable_diff(ref_source):
    from quad_sitl.bagtools import replay

    sc = ref_source.scenario()
    asmc_p, adrc_p = overrides.apply_overrides(sc.asmc, sc.adrc, ["adrc.omega_c_rad_s[0]=19"])
    rep = replay.replay_cores(ref_source, dataclasses.replace(sc, asmc=asmc_p, adrc=adrc_p))
    diffs = {d.topic: d for d in replay.compare(ref_source, rep, 1e-9)}
    assert diffs["/quad/attitude_setpoint"].ok  # the outer loop does not see the inner gain
    w = diffs["/quad/wrench_cmd"]
    assert not w.ok and w.first[0] == 1  # step 0 has no error yet: tau = 0 either way
    text = "\n".join(replay.format_diffs(list(diffs.values()), 1e-9))
    assert "/quad/wrench_cmd" in text and "first difference at step 1 (stamp t = 0.002 s)" in text
    assert "torque.x" in text and "<-" in text and "largest |diff|" in text


def test_replay_check_cli_exit_code_on_a_difference(tmp_path, ref_source, capsys):
    small = _small_bag(tmp_path / "first2s", ref_source, seconds=2.0)
    assert cli.main(["replay-check", str(small)]) == 0
    assert "replay-check: PASS" in capsys.readouterr().out
    assert cli.main(["replay-check", str(small), "--set", "asmc.gamma2=0.7"]) == 1
    out = capsys.readouterr().out
    assert "replay-check: FAIL: /quad/attitude_setpoint" in out
    assert "first difference at step" in out


@pytest.mark.graph
def test_replay_check_of_a_realistic_recording(tmp_path, capsys):
    """The realistic scenario's ADRC feeds its ESO the applied torque (``wrench_applied``) and
    its ASMC feeds the payload forward (``payload/inertia``), both waited for in lockstep: the
    replay feeds them from the bag, in-process and through the node processes (it used to
    ignore them, and --nodes then waited 10 s for every step). A bag without them is refused
    with a message naming the topic."""
    from quad_sitl import scenario as scenario_mod
    from quad_sitl.bagtools import BagSource

    # the realistic scenario with its first payload change at 3 s instead of 30 s (the flight
    # recorded is 3.2 s, not 30.2 s: 20 s less of this test's 145 s in CI)
    path = tmp_path / "realistic_short.yaml"
    path.write_text(f"base: {scenario_mod.resolve('realistic').resolve()}\n"
                    "name: realistic_short\npayload: {events: [{t_s: 3.0, delta_kg: -1.5}]}\n")
    sc = scenario_mod.load(path)
    assert sc.adrc.use_applied_torque and sc.feedforward_payload  # what this test is about
    assert sc.events[0].t_s == 3.0  # the payload change is in the recording
    bag = tmp_path / "realistic3s"
    r = _sitl("run", path, "--duration", 3.2, "--record", bag, "--no-report", "--quiet")
    assert r.returncode == 0, r.stdout + r.stderr
    assert cli.main(["replay-check", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "321 ASMC and 1601 ADRC steps through the in-process cores" in out, out
    assert "replay-check: PASS" in out and "note:" not in out, out
    src = BagSource(bag)
    small = _small_bag(tmp_path / "realistic1s", src, seconds=1.0)
    assert cli.main(["replay-check", str(small), "--nodes",
                     "--domain-id", str(private_domain_id())]) == 0
    out = capsys.readouterr().out
    assert "101 ASMC and 501 ADRC steps through the controller node processes" in out, out
    assert "replay-check: PASS" in out and "note:" not in out, out
    src = BagSource(bag)
    stripped = tmp_path / "no_applied"
    with BagWriter(stripped, custom_data=src.custom) as w:
        for t in src.reader.topics:
            if t.name != "/quad/wrench_applied":
                w.create_topic(t.name, t.type, t.offered_qos_profiles)
        for m in src.reader.messages():
            if m.topic != "/quad/wrench_applied":
                w.write(m.topic, m.data, log_time_ns=m.log_time_ns)
    assert cli.main(["replay-check", str(stripped)]) == 2
    err = capsys.readouterr().err
    assert ("has no /quad/wrench_applied (replay-check with the realistic_short gains needs it)"
            in err)


@pytest.mark.graph
def test_replay_check_nodes_runs_the_real_controller_processes(tmp_path, ref_source, capsys):
    small = _small_bag(tmp_path / "first1s", ref_source, seconds=1.0)
    assert cli.main(["replay-check", str(small), "--nodes",
                     "--domain-id", str(private_domain_id())]) == 0
    out = capsys.readouterr().out
    assert "101 ASMC and 501 ADRC steps through the controller node processes" in out
    assert "replay-check: PASS" in out


# -- report --------------------------------------------------------------------------------------
def test_report_of_the_reference_bag(tmp_path, capsys):
    assert cli.main(["report", str(REF), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "report: 3500 outer ticks (0 incomplete)" in out and "t = 30.0 s" in out
    res = json.loads((tmp_path / "results.json").read_text())
    assert set(res) == SIM_JSON_KEYS
    assert [e["t_s"] for e in res["mass_events"]] == [30.0]
    assert res["steady_state"]["max_abs_error_m"]["x"] < 0.01
    committed = json.loads((REF / "report" / "results.json").read_text())
    assert res == committed  # the report run --record wrote when the bag was made
    for f in FIGURES:
        assert (tmp_path / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f
    rec = json.loads((tmp_path / "recording.json").read_text())
    assert not rec["truncated"] and rec["dropped_by_recorder"] == {}
    assert all(t.get("gaps", 0) == 0 for t in rec["topics"].values())


def test_report_of_a_bag_written_by_another_tool(tmp_path, ref_source):
    """A rosbag2 MCAP bag written by ``rosbags`` (no custom_data, vehicle namespace /uav1,
    wall-clock log times, odometry at the outer rate only, stamps up to 34.99 s -- the recorded
    run's duration is not known here) reports the same results."""
    rosbag2 = pytest.importorskip("rosbags.rosbag2")
    typesys = pytest.importorskip("rosbags.typesys")
    from quad_common.ros.convert import peek_stamp_ns
    from quad_sitl.bagtools import report

    store = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)
    path = tmp_path / "foreign"
    keep = [ref_source.topic(n) for n in (*report.REQUIRED, "payload/event",
                                          "asmc/sliding_surface", "adrc/disturbance_estimate")]
    wall0 = 1_765_000_000_000_000_000
    with rosbag2.Writer(path, version=9, storage_plugin=rosbag2.StoragePlugin.MCAP) as w:
        conns = {t: w.add_connection(t.replace("/quad/", "/uav1/"), ref_source.types[t],
                                     typestore=store) for t in keep}
        for m in ref_source.reader.messages(keep):
            stamp = peek_stamp_ns(m.data) if not m.topic.endswith("/event") else 0
            if stamp >= 35 * 10**9 or (m.topic.endswith("/odom") and stamp % 10_000_000):
                continue
            w.write(conns[m.topic], wall0 + m.log_time_ns, m.data)
    res = report.run_report(path, tmp_path / "rep", quiet_table=True, make_figures=False)
    committed = json.loads((REF / "report" / "results.json").read_text())
    res = json.loads(json.dumps(res))  # NaN (a settle time of "never") as JSON's one NaN
    assert {"scenario": "foreign", **res} == {**committed, "scenario": "foreign",
                                              "real_time_factor": None}


# -- bad input -----------------------------------------------------------------------------------
def _small_bag(path: Path, ref_source, seconds=0.5, rename=None, chunk_size=64 * 1024):
    """The first ``seconds`` of the reference bag (or of another BagSource), rewritten (small
    chunks)."""
    with BagWriter(path, chunk_size=chunk_size, flush_interval_s=None,
                   custom_data=ref_source.custom) as w:
        for t in ref_source.reader.topics:
            w.create_topic(t.name, t.type, t.offered_qos_profiles)
        for m in ref_source.reader.messages():
            if m.log_time_ns > seconds * 1e9:
                break
            w.write(m.topic, m.data, log_time_ns=m.log_time_ns)
    return path


def _one_error_line(err: str, *needles):
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("quad-sitl: error: "), err
    for n in needles:
        assert n in lines[0], err
    return lines[0]


def test_bad_input_gives_one_line_and_exit_code_2(tmp_path, ref_source, capsys):
    not_a_bag = tmp_path / "photos"
    not_a_bag.mkdir()
    (not_a_bag / "cat.jpg").write_bytes(b"\xff\xd8\xff")
    no_meta = _small_bag(tmp_path / "nometa", ref_source)
    (no_meta / "metadata.yaml").unlink()
    unknown = tmp_path / "unknown"
    with BagWriter(unknown) as w:
        w.create_topic("/quad/thing", "nosuch_msgs/msg/Thing", definition="float64 x")
        w.write("/quad/thing", b"\x00\x01\x00\x00" + bytes(8), log_time_ns=1)
    corrupt = _small_bag(tmp_path / "corrupt", ref_source)
    mcap = corrupt / "corrupt_0.mcap"
    data = bytearray(mcap.read_bytes())
    chunk = _mcap_summary(corrupt).chunk_indexes[1]  # damage the middle of the second chunk
    mid = chunk.chunk_start_offset + chunk.chunk_length // 2
    for i in range(mid, mid + 64):
        data[i] ^= 0x5A
    mcap.write_bytes(bytes(data))
    wrong_type = tmp_path / "wrongtype"
    with BagWriter(wrong_type) as w:
        w.create_topic("/quad/odom", "std_msgs/msg/Float64")
    cases = [
        (["report", not_a_bag], ("not a rosbag2 bag", "has no metadata.yaml")),
        (["report", tmp_path / "nowhere"], ("bag not found",)),
        (["play", no_meta], ("has no metadata.yaml", "nometa_0.mcap", "reindex")),
        (["play", unknown, "--delay", "0"], ("nosuch_msgs/msg/Thing",)),
        (["report", wrong_type], ("/quad/odom has type std_msgs/msg/Float64",)),
        (["report", corrupt], ("corrupt MCAP chunk", "corrupt_0.mcap")),
        (["replay-check", corrupt], ("corrupt MCAP chunk",)),
        (["play", corrupt, "--delay", "0"], ("corrupt MCAP chunk",)),
        (["play", REF, "--rate", "0"], ("--rate",)),
        (["replay-check", REF, "--set", "asmc.nosuch=1"], ("asmc.nosuch: unknown key",)),
        (["run", "paper", "--record", not_a_bag], ("already exists and is not empty",)),
    ]
    for argv, needles in cases:
        assert cli.main([str(a) for a in argv]) == 2, argv
        captured = capsys.readouterr()
        _one_error_line(captured.err, *needles)
        assert "Traceback" not in captured.out + captured.err
    r = _sitl("report", corrupt)  # and as a process: exit code 2, one line
    assert r.returncode == 2 and "Traceback" not in r.stderr
    _one_error_line(r.stderr, "corrupt MCAP chunk")
