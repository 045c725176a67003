"""Bags written by rosbag2 itself, and bags in rosbag2's documented layouts: read, info, play,
report.

``test/data/rosbag2_bags/`` holds two bags from rosbag2's own test resources (copied from
``../shared/rosbag2_bags``, see its README): ``wbag`` (metadata version 4, split over 5 files,
no QoS recorded, a metadata starting_time after the first message) and
``bag_with_topics_and_service_events`` (version 8, QoS as a YAML string with integer enums,
``history: 3`` / ``depth: 0``, service-event topics, types not installed here).

The other bags are written here with the project's writer plus a metadata.yaml written by hand
the way rosbag2_storage/yaml.hpp encodes each version (4 to 9): the QoS YAML string of versions
<= 8, ``files`` from 5, ``custom_data`` from 6, ``type_description_hash`` from 7, ``ros_distro``
from 8, the QoS list of 9; split over several files; zstd compression per file
(``<name>_0.mcap.zstd``) or per message. The ``graph`` tests play them to an independent
subscriber process (test/count_subscriber.py) in a private ROS_DOMAIN_ID and count what arrives.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("mcap")
zstandard = pytest.importorskip("zstandard")

from quad_sitl import cli  # noqa: E402
from quad_sitl.bag import BagError, BagReader, BagWriter  # noqa: E402
from quad_sitl.bag.qos import (  # noqa: E402
    load_qos_overrides,
    playback_qos_profile,
    qos_to_rclpy,
)
from quad_sitl.testing import private_domain_id  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "test" / "data" / "rosbag2_bags"
WBAG = DATA / "wbag"
SRV = DATA / "bag_with_topics_and_service_events"
REF = REPO / "bags" / "reference" / "paper-35s"
WBAG_COUNTS = {"AAA": 804, "BBB": 742, "CCC": 742, "DDD": 753, "EEE": 804, "FFF": 772,
               "GGG": 731, "HHH": 726}

# rmw_qos_*_policy_t values (what metadata versions <= 8 store)
_INT = {
    "history": {"system_default": 0, "keep_last": 1, "keep_all": 2, "unknown": 3},
    "reliability": {"system_default": 0, "reliable": 1, "best_effort": 2, "unknown": 3},
    "durability": {"system_default": 0, "transient_local": 1, "volatile": 2, "unknown": 3},
    "liveliness": {"system_default": 0, "automatic": 1, "manual_by_topic": 3, "unknown": 4},
}
_INF = {"sec": 9223372036, "nsec": 854775807}


def _profile(reliability="reliable", durability="volatile", history="unknown", depth=0):
    """A profile as rosbag2 records a discovered publisher (history unknown, depth 0)."""
    return {"history": history, "depth": depth, "reliability": reliability,
            "durability": durability, "deadline": dict(_INF), "lifespan": dict(_INF),
            "liveliness": "automatic", "liveliness_lease_duration": dict(_INF),
            "avoid_ros_namespace_conventions": False}


def _qos_field(profiles, version):
    if version >= 9:
        return profiles
    if version < 4:
        return None
    as_int = [{k: (_INT[k][v] if k in _INT else v) for k, v in p.items()} for p in profiles]
    return yaml.safe_dump(as_int, sort_keys=False, default_flow_style=False).rstrip("\n")


def _string_cdr(text: str) -> bytes:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    return serialize_message(String(data=text))


def _float_cdr(value: float) -> bytes:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    return serialize_message(Float64(data=value))


#: (topic, type, message maker, count, period ns, QoS profile)
TOPICS = [
    ("/chatter", "std_msgs/msg/String", lambda i: _string_cdr(f"hello {i}"), 40, 25_000_000,
     _profile()),
    ("/level", "std_msgs/msg/Float64", lambda i: _float_cdr(0.5 * i), 20, 50_000_000,
     _profile(reliability="best_effort")),
    ("/latched", "std_msgs/msg/String", lambda i: _string_cdr("latched"), 1, 1,
     _profile(durability="transient_local")),
    ("/thing", "nosuch_msgs/msg/Thing", lambda i: b"\x00\x01\x00\x00" + bytes(8), 10,
     100_000_000, _profile()),
]
T0 = 1_700_000_000_000_000_000


def write_rosbag2_bag(path: Path, version: int, *, files=1, mode="", topics=TOPICS):
    """A bag in rosbag2's layout of metadata ``version``: ``files`` MCAP files (the messages
    dealt round-robin by time), ``mode`` '' / 'file' / 'message' zstd compression. Returns
    ``{topic: [cdr bytes, ...]}`` as written (uncompressed)."""
    msgs = []
    for name, _type, make, count, period, _q in topics:
        for i in range(count):
            msgs.append((T0 + i * period, name, make(i)))
    msgs.sort(key=lambda m: m[0])
    path.mkdir(parents=True)
    stem = path.name
    parts = [msgs[k::files] for k in range(files)]
    rel_paths, file_info = [], []
    for k, part in enumerate(parts):
        tmp = path.parent / f".{stem}-part{k}"
        with BagWriter(tmp, compression="none" if mode else "zstd") as w:
            for name, type_, _m, _c, _p, qos in topics:
                w.create_topic(name, type_, [qos], definition="float64 x"
                               if type_.startswith("nosuch") else None)
            for t, name, data in part:
                if mode == "message":
                    data = zstandard.ZstdCompressor().compress(data)
                w.write(name, data, log_time_ns=t)
        target = path / f"{stem}_{k}.mcap"
        shutil.move(str(next(tmp.glob("*.mcap"))), target)
        shutil.rmtree(tmp)
        if mode == "file":
            zpath = target.with_name(target.name + ".zstd")
            zpath.write_bytes(zstandard.ZstdCompressor().compress(target.read_bytes()))
            target.unlink()
            target = zpath
        rel_paths.append(target.name)
        times = [t for t, _, _ in part]
        file_info.append({"path": target.name,
                          "starting_time": {"nanoseconds_since_epoch": min(times)},
                          "duration": {"nanoseconds": max(times) - min(times)},
                          "message_count": len(part)})
    start, end = msgs[0][0], msgs[-1][0]
    info = {
        "version": version,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": len(msgs),
        "topics_with_message_count": [],
        "compression_format": "zstd" if mode else "",
        "compression_mode": mode.upper() if mode else "",
        "relative_file_paths": rel_paths,
    }
    for name, type_, _m, count, _p, qos in topics:
        meta = {"name": name, "type": type_, "serialization_format": "cdr"}
        if version >= 4:
            meta["offered_qos_profiles"] = _qos_field([qos], version)
        if version >= 7:
            meta["type_description_hash"] = ""
        info["topics_with_message_count"].append({"topic_metadata": meta,
                                                  "message_count": count})
    if version >= 5:
        info["files"] = file_info
    if version >= 6:
        info["custom_data"] = None
    if version >= 8:
        info["ros_distro"] = "jazzy"
    (path / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": info},
                                                       sort_keys=False))
    out: dict[str, list] = {}
    for _t, name, data in msgs:
        out.setdefault(name, []).append(data)
    return out


def _one_error_line(err: str, *needles):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("quad-sitl: error: "), err
    for n in needles:
        assert n in lines[0], err
    return lines[0]


# -- the bags rosbag2 wrote ----------------------------------------------------------------------
def test_data_copies_match_the_shared_bags():
    shared = REPO.parent / "shared" / "rosbag2_bags"
    if not shared.is_dir():
        pytest.skip("../shared/rosbag2_bags is not beside this checkout")
    for bag in (WBAG, SRV):
        for f in bag.iterdir():
            assert f.read_bytes() == (shared / bag.name / f.name).read_bytes(), f


def test_split_v4_bag_of_rosbag2_reads_every_message_in_time_order():
    r = BagReader(WBAG)
    assert r.metadata["version"] == 4 and len(r.metadata["relative_file_paths"]) == 5
    assert {t.name: t.message_count for t in r.topics} == WBAG_COUNTS
    assert all(t.offered_qos_profiles == [] for t in r.topics)  # '' in metadata.yaml
    times = [m.log_time_ns for m in r.messages()]
    assert len(times) == 6074 and times == sorted(times)
    m = next(r.messages("AAA"))
    assert m.type == "std_msgs/msg/String" and isinstance(m.deserialize().data, str)


def test_v8_bag_of_rosbag2_maps_the_integer_qos_as_rosbag2_does():
    r = BagReader(SRV)
    topics = {t.name: t for t in r.topics}
    assert topics["/test_service1/_service_event"].type == "test_msgs/srv/BasicTypes_Event"
    assert sum(t.message_count for t in r.topics) == 10
    p = topics["/test_topic1"].offered_qos_profiles[0]
    # history 3 = unknown, reliability 1 = reliable, durability 2 = volatile (rmw enums)
    assert (p["history"], p["depth"], p["reliability"], p["durability"], p["liveliness"]) == (
        "unknown", 0, "reliable", "volatile", "automatic")
    assert topics["/test_service1/_service_event"].offered_qos_profiles[0]["durability"] == \
        "transient_local"
    offered, warning = playback_qos_profile(topics["/test_topic1"].offered_qos_profiles)
    assert (offered["history"], offered["depth"], warning) == ("keep_last", 10, "")
    q = qos_to_rclpy(offered)  # what `RCLError: create_publisher() failed setting topic QoS` was
    assert q.depth == 10 and q.history.name == "KEEP_LAST"


@pytest.mark.parametrize("bag", [WBAG, SRV], ids=lambda b: b.name)
def test_info_of_the_rosbag2_bags(bag, capsys):
    assert cli.main(["info", str(bag)]) == 0
    out = capsys.readouterr().out
    for label in ("Files:", "Bag size:", "Storage id:", "mcap", "Duration:", "Start:", "End:",
                  "Messages:", "Compression:", "Topic information:", "Serialization Format: cdr",
                  "QoS:"):
        assert label in out, out
    if bag == WBAG:
        assert "wbag_4.mcap" in out and "Messages:          6074" in out
        assert "Topic: AAA | Type: std_msgs/msg/String | Count: 804" in out
    else:
        assert "Service:           2" in out
        assert "Service: /test_service1/_service_event | Type: test_msgs/srv/BasicTypes_Event " \
               "| Event Count: 4" in out
        assert "QoS: unknown (depth 0), reliable, transient_local" in out
        assert "Start:             Nov 07 2023 08:30:36.270074454 UTC" in out


@pytest.mark.parametrize("bag", [WBAG, SRV], ids=lambda b: b.name)
def test_report_of_the_rosbag2_bags_says_what_is_missing(bag, tmp_path, capsys):
    assert cli.main(["report", str(bag), "--out", str(tmp_path / "rep")]) == 0
    out = capsys.readouterr().out
    assert "nothing computed" in out and "no odometry" in out
    rec = json.loads((tmp_path / "rep" / "recording.json").read_text())
    assert rec["message_count"] == (6074 if bag == WBAG else 10)
    res = json.loads((tmp_path / "rep" / "results.json").read_text())
    assert "no odometry" in res["not_computed"]["all results"]


def test_play_of_a_bag_with_no_installed_type_is_one_line(capsys):
    assert cli.main(["play", str(SRV), "--delay", "0"]) == 2
    line = _one_error_line(capsys.readouterr().err, "nothing to play")
    assert "/test_topic1 test_msgs/msg/Strings" in line
    assert "/test_service1/_service_event test_msgs/srv/BasicTypes_Event" in line


# -- bags in each metadata version, split, compressed --------------------------------------------
@pytest.mark.parametrize("version", [4, 5, 6, 7, 8, 9])
@pytest.mark.parametrize("files,mode", [(1, ""), (3, ""), (2, "file"), (3, "message")])
def test_metadata_versions_splits_and_compression(tmp_path, version, files, mode):
    written = write_rosbag2_bag(tmp_path / "bag", version, files=files, mode=mode)
    r = BagReader(tmp_path / "bag")
    assert (r.compression_mode, r.compression_format) == (mode, "zstd" if mode else "")
    got: dict[str, list] = {}
    times = []
    for m in r.messages():
        got.setdefault(m.topic, []).append(m.data)
        times.append(m.log_time_ns)
    assert got == written and times == sorted(times)
    topics = {t.name: t for t in r.topics}
    assert topics["/level"].offered_qos_profiles[0]["reliability"] == "best_effort"
    assert topics["/latched"].offered_qos_profiles[0]["durability"] == "transient_local"
    assert topics["/chatter"].offered_qos_profiles[0]["history"] == "unknown"
    for t in topics.values():
        offered, _ = playback_qos_profile(t.offered_qos_profiles)
        assert offered["history"] == "keep_last" and offered["depth"] == 10
        qos_to_rclpy(offered)


def test_info_of_a_compressed_split_bag(tmp_path, capsys):
    write_rosbag2_bag(tmp_path / "z", 6, files=2, mode="file")
    assert cli.main(["info", str(tmp_path / "z")]) == 0
    out = capsys.readouterr().out
    assert "Compression:       zstd (file mode)" in out and "z_1.mcap.zstd" in out
    assert "Metadata version:  6" in out and "Messages:          71" in out
    assert "Topic: /level | Type: std_msgs/msg/Float64 | Count: 20" in out
    assert "QoS: unknown (depth 0), best_effort, volatile" in out


def test_plan_skips_unknown_types_and_applies_exclude_remap_overrides(tmp_path):
    from quad_sitl.bagtools import play

    write_rosbag2_bag(tmp_path / "b", 5, files=2)
    r = BagReader(tmp_path / "b")
    warnings = []
    overrides = {"/chatter": {"history": "keep_all", "reliability": "best_effort"}}
    sel, start = play.plan(r, exclude="^/lev", remap=play.parse_remaps(["chatter:=/talk"]),
                           qos_overrides=load_qos_overrides_dict(tmp_path, overrides),
                           warn=warnings.append)
    by = {n: (ty, p, out) for n, ty, p, out in sel}
    assert set(by) == {"/chatter", "/latched"} and start == T0
    assert by["/chatter"][2] == "/talk" and by["/latched"][2] == "/latched"
    assert by["/chatter"][1]["history"] == "keep_all"
    assert by["/chatter"][1]["reliability"] == "best_effort"
    assert by["/latched"][1]["durability"] == "transient_local"
    assert by["/latched"][1]["history"] == "keep_last" and by["/latched"][1]["depth"] == 10
    assert len(warnings) == 1 and "/thing" in warnings[0] and "nosuch_msgs" in warnings[0]


def load_qos_overrides_dict(tmp_path, overrides):
    f = tmp_path / "overrides.yaml"
    f.write_text(yaml.safe_dump(overrides))
    return load_qos_overrides(f)


def test_qos_overrides_file_in_rosbag2s_format(tmp_path):
    f = tmp_path / "o.yaml"
    # rosbag2_transport/test/resources/qos_profile_overrides.yaml
    f.write_text("/overrided_topic_qos:\n  history: keep_last\n  depth: 10\n"
                 "  reliability: reliable\n  durability: volatile\n"
                 "  deadline:\n    # unspecified/infinity\n    sec: 0\n    nsec: 0\n"
                 "  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: system_default\n"
                 "  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
                 "  avoid_ros_namespace_conventions: false\n")
    p = load_qos_overrides(f)["/overrided_topic_qos"]
    assert p["liveliness"] == "system_default" and p["deadline"] == {"sec": 0, "nsec": 0}


@pytest.mark.parametrize("text,needles", [
    ("/a:\n  reliabilty: reliable\n", ("unknown key(s) reliabilty", "accepted: history")),
    ("/a:\n  reliability: sometimes\n", ("invalid QoS reliability", "expected one of")),
    ("- /a\n", ("expected a map of topic name -> QoS profile",)),
    ("/a: [\n", ("not valid YAML",)),
    ("/a: 3\n", ("/a: expected a map",)),
])
def test_a_bad_qos_overrides_file_is_one_line(tmp_path, capsys, text, needles):
    f = tmp_path / "o.yaml"
    f.write_text(text)
    assert cli.main(["play", str(WBAG), "--qos-profile-overrides-path", str(f)]) == 2
    _one_error_line(capsys.readouterr().err, str(f), *needles)


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    good = tmp_path / "good"
    write_rosbag2_bag(good, 8, files=2)
    cases = []

    def variant(name, edit):
        p = tmp_path / name
        shutil.copytree(good, p)
        edit(p)
        return p

    cases.append((["info", tmp_path / "nowhere"], ("bag not found",)))
    cases.append((["info", variant("badyaml", lambda p: (p / "metadata.yaml").write_text(
        "rosbag2_bagfile_information: [\n"))], ("cannot parse", "metadata.yaml")))
    cases.append((["info", variant("badver", lambda p: _edit_meta(p, version="nine"))],
                  ("version 'nine'", "1 to 9 are read")))
    cases.append((["play", variant("nokey", lambda p: _edit_meta(p, drop="relative_file_paths")),
                   "--delay", "0"], ("missing key 'relative_file_paths'",)))
    cases.append((["report", variant("badmode", lambda p: _edit_meta(
        p, compression_mode="chunk"))], ("compression_mode 'chunk'", "accepted")))
    cases.append((["info", variant("badqos", lambda p: _edit_topic(
        p, offered_qos_profiles="- history: 1\n  depth: -3\n"))], ("invalid QoS depth",)))
    cases.append((["info", variant("missingfile", lambda p: (p / "good_1.mcap").unlink())],
                  ("missing", "good_1.mcap")))
    z = tmp_path / "zbad"
    write_rosbag2_bag(z, 8, files=1, mode="file")
    (z / "zbad_0.mcap.zstd").write_bytes(b"not zstd at all")
    cases.append((["info", z], ("does not decompress as zstd", "zbad_0.mcap.zstd")))
    cases.append((["play", WBAG, "--remap", "AAA=BBB"], ("--remap 'AAA=BBB'", "FROM:=TO")))
    cases.append((["play", WBAG, "--exclude", "("], ("--exclude", "not a regular expression")))
    cases.append((["play", WBAG, "--playback-duration", "0"], ("--playback-duration",)))
    for argv, needles in cases:
        assert cli.main([str(a) for a in argv]) == 2, argv
        captured = capsys.readouterr()
        _one_error_line(captured.err, *needles)
        assert "Traceback" not in captured.out + captured.err


def test_an_mcap_cut_short_is_read_up_to_the_cut(tmp_path, capsys):
    bag = tmp_path / "cut"
    write_rosbag2_bag(bag, 9, files=1)
    f = bag / "cut_0.mcap"
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    with pytest.warns(UserWarning, match="truncated"):
        r = BagReader(bag)
    assert r.truncated
    assert cli.main(["info", str(bag)]) == 0
    assert "Truncated:" in capsys.readouterr().out


def _edit_meta(path, drop=None, **values):
    f = path / "metadata.yaml"
    doc = yaml.safe_load(f.read_text())
    info = doc["rosbag2_bagfile_information"]
    if drop:
        del info[drop]
    info.update(values)
    f.write_text(yaml.safe_dump(doc, sort_keys=False))


def _edit_topic(path, **values):
    f = path / "metadata.yaml"
    doc = yaml.safe_load(f.read_text())
    doc["rosbag2_bagfile_information"]["topics_with_message_count"][0]["topic_metadata"].update(
        values)
    f.write_text(yaml.safe_dump(doc, sort_keys=False))


def test_pause_control_toggles_on_the_space_bar_of_a_terminal():
    import pty
    import threading

    from quad_sitl.bagtools.keyboard import PauseControl

    master, slave = pty.openpty()
    stdin = os.fdopen(slave, "r")
    out = open(os.devnull, "w")
    stop = threading.Event()
    pc = PauseControl(paused=True, stop=stop, stdin=stdin, out=out)
    try:
        assert pc.interactive and pc.paused
        pc.start()
        os.write(master, b"x ")
        t0 = time.monotonic()
        while pc.paused and time.monotonic() - t0 < 5:
            time.sleep(0.01)
        assert not pc.paused
        os.write(master, b" ")
        t0 = time.monotonic()
        while not pc.paused and time.monotonic() - t0 < 5:
            time.sleep(0.01)
        assert pc.paused
    finally:
        stop.set()
        pc.close()
        stdin.close()
        os.close(master)
        out.close()
    assert not PauseControl(paused=True, stdin=open(os.devnull)).interactive


# -- report takes what it gets -------------------------------------------------------------------
def _subset(src, path, rels, custom=None):
    """The topics ``rels`` of ``src`` with ``custom`` as custom_data (None: none)."""
    keep = [src.topic(r) for r in rels]
    with BagWriter(path, custom_data=custom) as w:
        for t in src.reader.topics:
            if t.name in keep:
                w.create_topic(t.name, t.type, t.offered_qos_profiles)
        for m in src.reader.messages(keep):
            w.write(m.topic, m.data, m.log_time_ns)
    return path


@pytest.fixture(scope="module")
def ref_src():
    from quad_sitl.bagtools.source import BagSource

    return BagSource(REF)


def test_report_of_odom_alone_draws_the_path_and_lists_what_is_missing(tmp_path, ref_src,
                                                                       capsys):
    # the run's duration only (the final tick at 35 s is not part of the flight's results)
    bag = _subset(ref_src, tmp_path / "odom", ["odom"],
                  custom={"quad_sitl.duration_s": ref_src.custom["quad_sitl.duration_s"]})
    assert cli.main(["report", str(bag), "--out", str(tmp_path / "r1")]) == 0
    out = capsys.readouterr().out
    assert "not computed:" in out and "the bag has no /quad/reference" in out
    assert "--scenario NAME" in out and "/quad/attitude_setpoint" in out
    figs = sorted(p.name for p in (tmp_path / "r1").glob("*.png"))
    assert figs == ["attitude.png", "path_3d.png"]
    res = json.loads((tmp_path / "r1" / "results.json").read_text())
    assert res["steady_state"]["max_abs_error_m"] == {"x": None, "y": None, "z": None}
    assert "peaks.thrust_n" in res["not_computed"]
    # with a scenario: its trajectory is the reference, and the errors are the recorded ones
    assert cli.main(["report", str(bag), "--scenario", "paper",
                     "--out", str(tmp_path / "r2")]) == 0
    capsys.readouterr()
    res2 = json.loads((tmp_path / "r2" / "results.json").read_text())
    committed = json.loads((REF / "report" / "results.json").read_text())
    for a in "xyz":
        assert res2["steady_state"]["max_abs_error_m"][a] == pytest.approx(
            committed["steady_state"]["max_abs_error_m"][a], rel=1e-6, abs=1e-9)
    assert (tmp_path / "r2" / "position_error.png").is_file()
    assert [e["t_s"] for e in res2["mass_events"]] == [30.0]


def test_report_of_another_stacks_topics(tmp_path, ref_src, capsys):
    """odom, attitude_setpoint and the Float64 mass topics (the issue's example); the scenario
    gives the event times (the steady-state windows leave out the 5 s after each)."""
    bag = _subset(ref_src, tmp_path / "other",
                  ["odom", "attitude_setpoint", "payload/mass", "mass_estimate"])
    assert cli.main(["report", str(bag), "--out", str(tmp_path / "r"), "--scenario",
                     "paper"]) == 0
    capsys.readouterr()
    res = json.loads((tmp_path / "r" / "results.json").read_text())
    committed = json.loads((REF / "report" / "results.json").read_text())
    assert res["steady_state"]["max_attitude_error_deg"] == pytest.approx(
        committed["steady_state"]["max_attitude_error_deg"], rel=1e-9)
    figs = sorted(p.name for p in (tmp_path / "r").glob("*.png"))
    assert figs == ["attitude.png", "mass.png", "path_3d.png", "position_error.png"]
    ev = res["mass_events"][0]
    assert ev["mass_before_kg"] == pytest.approx(3.875) and ev["mass_after_kg"] == \
        pytest.approx(2.375)


def test_report_progress_is_throttled_when_not_a_tty():
    import io

    from quad_sitl.bagtools import report

    err = io.StringIO()
    show = report._read_progress(err)
    for n in range(0, 100_001, 4096):
        show(n, 100_000)
    show(100_000, 100_000)
    assert err.getvalue() == ""  # under a second: nothing
    err = io.StringIO()
    show = report._read_progress(err)
    time.sleep(1.05)
    for n in range(0, 100_001, 4096):
        show(n, 100_000)
    show(100_000, 100_000)
    lines = err.getvalue().strip().splitlines()
    assert len(lines) == 2 and "100000/100000 messages" in lines[-1], lines


# -- play to an independent subscriber -----------------------------------------------------------
def _count(topics, play_args, *, idle=3.0, timeout=90):
    """Start test/count_subscriber.py for ``topics`` ({name: type[:qos]}), then
    ``quad-sitl play`` with ``play_args`` in the same private domain; return (counts, play)."""
    domain = private_domain_id()
    env = dict(os.environ, PYTHONPATH=str(REPO), ROS_DOMAIN_ID=str(domain))
    sub = subprocess.Popen([sys.executable, str(REPO / "test" / "count_subscriber.py"),
                            "--domain", str(domain), "--idle", str(idle), "--timeout",
                            str(timeout), *[f"{n}={t}" for n, t in topics.items()]],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert sub.stdout.readline().strip() == "READY"
        play = subprocess.run([sys.executable, "-m", "quad_sitl", "play", *map(str, play_args),
                               "--domain-id", str(domain), "--wait-for-subscribers", "30",
                               "--quiet"], capture_output=True, text=True, timeout=timeout,
                              cwd=REPO, env=env)
        out, err = sub.communicate(timeout=timeout + 30)
    finally:
        if sub.poll() is None:
            sub.kill()
    assert sub.returncode == 0, err
    return json.loads(out.strip().splitlines()[-1]), play


@pytest.mark.graph
def test_play_of_rosbag2s_split_v4_bag_delivers_every_message(tmp_path):
    """With a keep_all override (rosbag2's override format) every one of the 6074 messages,
    which rosbag2 wrote within 2 us, arrives; the 1623 ns starting_time of metadata.yaml
    after the first message is said and does not cut the bag."""
    over = tmp_path / "keep_all.yaml"
    over.write_text(yaml.safe_dump({f"/{t}": {"history": "keep_all", "reliability": "reliable",
                                              "durability": "volatile"} for t in WBAG_COUNTS}))
    counts, play = _count({f"/{t}": "std_msgs/msg/String" for t in WBAG_COUNTS},
                          [WBAG, "--qos-profile-overrides-path", over])
    assert play.returncode == 0, play.stdout + play.stderr
    assert counts == {f"/{t}": n for t, n in WBAG_COUNTS.items()}, play.stdout + play.stderr
    assert "starting_time is 1623 ns after the first message" in play.stderr
    assert "Traceback" not in play.stderr


@pytest.mark.graph
def test_play_of_a_v4_bag_with_string_qos_split_and_compressed(tmp_path):
    """A version-4 bag (QoS string: history 3, depth 0), over 3 files, zstd per message, with a
    type that is not installed: it plays (one warning for that topic), ``--exclude`` and
    ``--remap`` choose and rename, ``--playback-duration`` stops at 0.5 s of bag time; the
    latched topic keeps transient_local (a late-joining subscriber would get it)."""
    bag = tmp_path / "v4"
    write_rosbag2_bag(bag, 4, files=3, mode="message")
    counts, play = _count({"/talk": "std_msgs/msg/String", "/chatter": "std_msgs/msg/String",
                           "/level": "std_msgs/msg/Float64",
                           "/latched": "std_msgs/msg/String:durability=transient_local"},
                          [bag, "--exclude", "^/lev", "--remap", "/chatter:=/talk",
                           "--playback-duration", "0.5"])
    assert play.returncode == 0, play.stdout + play.stderr
    # /chatter every 25 ms from T0: 0 .. 0.5 s -> 21 messages, published as /talk
    assert counts == {"/talk": 21, "/chatter": 0, "/level": 0, "/latched": 1}, play.stderr
    warns = [ln for ln in play.stderr.splitlines() if "warning" in ln]
    assert len(warns) == 1 and "skipping topic /thing" in warns[0], play.stderr
    assert "Traceback" not in play.stderr


def test_bag_error_is_raised_for_a_version_below_one(tmp_path):
    write_rosbag2_bag(tmp_path / "b", 9)
    _edit_meta(tmp_path / "b", version=0)
    with pytest.raises(BagError, match="not a rosbag2 metadata version"):
        BagReader(tmp_path / "b")


def test_a_service_event_topic_of_an_installed_type_reads_and_plays(tmp_path):
    """rosbag2 records services as ``<service>/_service_event`` topics of ``pkg/srv/Name_Event``:
    read, deserialized, listed apart by info, selected by play."""
    from rcl_interfaces.srv import GetParameters
    from rclpy.serialization import serialize_message

    from quad_sitl.bagtools import info, play

    ev = GetParameters.Event()
    ev.info.event_type = 1
    ev.request.append(GetParameters.Request(names=["gain"]))
    bag = tmp_path / "srv"
    with BagWriter(bag) as w:
        w.create_topic("/node/get_parameters/_service_event",
                       "rcl_interfaces/srv/GetParameters_Event", definition="uint8 x")
        w.write("/node/get_parameters/_service_event", serialize_message(ev), log_time_ns=5)
    r = BagReader(bag)
    (m,) = list(r.messages())
    assert m.deserialize().request[0].names == ["gain"]
    facts = info.bag_info(bag)
    assert facts["topics"] == [] and facts["services"][0]["count"] == 1
    sel, _ = play.plan(r, warn=pytest.fail)
    assert sel[0][0] == "/node/get_parameters/_service_event"


def test_playback_qos_of_mixed_offers_and_foxy_infinities():
    mixed = [_profile(), _profile(reliability="best_effort")]
    offered, warning = playback_qos_profile(mixed)
    assert "not all recorded publishers offered the same QoS" in warning
    assert (offered["reliability"], offered["durability"]) == ("reliable", "volatile")
    foxy = dict(_profile(), deadline={"sec": 2147483647, "nsec": 4294967295},
                lifespan={"sec": 2147483647, "nsec": 2147483647})
    offered, warning = playback_qos_profile([foxy, dict(foxy, history="keep_all")])
    assert warning == "" and offered["deadline"] == _INF and offered["lifespan"] == _INF
    offered, _ = playback_qos_profile([_profile(reliability="unknown")])
    assert offered["reliability"] == "system_default"
    qos_to_rclpy(offered)


def test_report_of_a_bag_on_wall_clock_stamps_matches_by_latest_sample(tmp_path, ref_src, capsys):
    """Header stamps on the wall clock (a realtime run, another stack): no lockstep tick grid;
    the signals are matched by their latest sample and the table says so."""
    import struct

    keep = [ref_src.topic(r) for r in ("odom", "reference", "attitude_setpoint")]
    shift_s = 1_700_000_000
    bag = tmp_path / "wall"
    with BagWriter(bag) as w:
        for t in ref_src.reader.topics:
            if t.name in keep:
                w.create_topic(t.name, t.type, t.offered_qos_profiles)
        for m in ref_src.reader.messages(keep):
            data = bytearray(m.data)
            sec, nsec = struct.unpack_from("<iI", data, 4)
            sec, nsec = divmod((sec + shift_s) * 10**9 + nsec + 123_457, 10**9)
            struct.pack_into("<iI", data, 4, sec, nsec)
            w.write(m.topic, bytes(data), m.log_time_ns + shift_s * 10**9)
    assert cli.main(["report", str(bag), "--out", str(tmp_path / "r"), "--scenario",
                     "paper"]) == 0
    out = capsys.readouterr().out
    assert "not a lockstep recording" in out and "latest sample" in out
    res = json.loads((tmp_path / "r" / "results.json").read_text())
    committed = json.loads((REF / "report" / "results.json").read_text())
    for a in "xyz":  # the same flight, sampled a little differently
        assert res["steady_state"]["max_abs_error_m"][a] == pytest.approx(
            committed["steady_state"]["max_abs_error_m"][a], rel=0.5, abs=1e-4)
    assert sorted(p.name for p in (tmp_path / "r").glob("*.png")) == [
        "attitude.png", "path_3d.png", "position_error.png"]


@pytest.mark.graph
def test_start_paused_waits_for_the_space_bar_of_a_terminal(tmp_path):
    import pty

    bag = tmp_path / "p"
    write_rosbag2_bag(bag, 9, files=1)
    master, slave = pty.openpty()
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen([sys.executable, "-m", "quad_sitl", "play", str(bag),
                             "--start-paused", "--delay", "0", "--quiet",
                             "--domain-id", str(private_domain_id())],
                            stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, cwd=REPO, env=env)
    try:
        line = ""
        while "paused" not in line:
            line = proc.stdout.readline()
            assert line, "play ended before pausing"
        time.sleep(1.0)
        assert proc.poll() is None  # still paused
        os.write(master, b" ")
        out = proc.communicate(timeout=60)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
        os.close(slave)
    assert proc.returncode == 0, out
    assert "resumed" in out and "done: 61 messages on 3 topics" in out, out
