"""quad_sitl.launch.shm: the Fast DDS shared-memory files a killed process leaves are removed,
and nothing that a live process holds is touched, nor a port that one maps (files made here, in
a temporary folder, with the names and locks Fast DDS uses; the graph case is in test_faults.py
and test_graph.py)."""

import contextlib
import mmap
import os
import subprocess
import sys
import time

from quad_sitl.launch import shm

SEG = "fastrtps_0123456789abcdef"
LIVE = "fastrtps_fedcba9876543210"
MAPPED = "fastrtps_00000000000000aa"
ELSEWHERE = "fastrtps_00000000000000bb"  # mapped by another process, its lock not taken (yet)


def _files(d, *names):
    for n in names:
        (d / n).write_bytes(b"\0" * 4096)


#: what a child process does to a file, as a live participant does: hold its lock file, or map
#: the segment it has just made
_HOLD = "import fcntl; fcntl.flock(f, fcntl.LOCK_EX)"
_MAP = "import mmap; m = mmap.mmap(f.fileno(), 4096)"


def _child(path, action):
    """A process that does ``action`` to ``path`` and then waits (killed by the test)."""
    code = (f"import sys, time; f = open(sys.argv[1], 'r+b'); {action}; print('ready', "
            "flush=True); time.sleep(60)")
    p = subprocess.Popen([sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE,
                         text=True)
    assert p.stdout.readline().strip() == "ready"
    return p


def test_unused_segments_and_ports_go_and_live_ones_stay(tmp_path):
    d = tmp_path
    old = time.time() - 10.0
    _files(d, SEG, SEG + "_el", LIVE, LIVE + "_el", MAPPED, MAPPED + "_el", ELSEWHERE,
           ELSEWHERE + "_el",
           "fastrtps_port7411", "fastrtps_port7411_el", "sem.fastrtps_port7411_mutex",
           "fastrtps_port7413", "sem.fastrtps_port7413_mutex",  # no lock file, just made
           "fastrtps_port7415", "fastrtps_port7415_sl", "sem.fastrtps_port7415_mutex",
           "fastrtps_port7417", "fastrtps_port7417_el", "sem.fastrtps_port7417_mutex",
           "fastrtps_port7419", "sem.fastrtps_port7419_mutex",  # no lock file, 10 s old
           "fastrtps_port7421",  # no lock file, 10 s old, mapped
           "someone_elses_segment", "fastrtps_nothex_el")
    for n in ("fastrtps_port7419", "fastrtps_port7421"):
        os.utime(d / n, (old, old))
    holder = _child(d / (LIVE + "_el"), _HOLD)
    mapper = _child(d / ELSEWHERE, _MAP)
    with contextlib.ExitStack() as maps:
        for n in (MAPPED, "fastrtps_port7417", "fastrtps_port7421"):  # this process maps them
            f = maps.enter_context(open(d / n, "r+b"))
            maps.enter_context(mmap.mmap(f.fileno(), 4096))[0] = 1
        removed = shm.remove_unused(d)
    for p in (holder, mapper):
        p.kill()
        p.wait()
    # a dead participant's segment goes even while this process maps it (MAPPED: the mapping
    # stays valid), not while another does (ELSEWHERE: it may have just made it); a
    # port stays while mapped (7417, 7421: its number is reused) or while it may be just made
    assert sorted(removed) == sorted([
        SEG, SEG + "_el", MAPPED, MAPPED + "_el", "fastrtps_port7411", "fastrtps_port7411_el",
        "sem.fastrtps_port7411_mutex", "fastrtps_port7415", "fastrtps_port7415_sl",
        "sem.fastrtps_port7415_mutex", "fastrtps_port7419", "sem.fastrtps_port7419_mutex"])
    left = {p.name for p in d.iterdir()}
    assert {LIVE, LIVE + "_el", ELSEWHERE, ELSEWHERE + "_el", "fastrtps_port7413",
            "sem.fastrtps_port7413_mutex",
            "fastrtps_port7417", "fastrtps_port7417_el", "fastrtps_port7421",
            "someone_elses_segment", "fastrtps_nothex_el"} <= left
    # once its holder is gone, the live one is unused too; so is the orphan port once old
    time.sleep(0.1)
    for n in ("fastrtps_port7413", "fastrtps_port7421"):  # (a write through a map is a change)
        os.utime(d / n, (old, old))
    assert set(shm.remove_unused(d)) >= {LIVE, LIVE + "_el", "fastrtps_port7413",
                                         "sem.fastrtps_port7413_mutex", "fastrtps_port7417",
                                         "fastrtps_port7417_el", "fastrtps_port7421"}


def test_a_missing_folder_is_nothing_to_remove(tmp_path):
    assert shm.remove_unused(tmp_path / "absent") == []


def test_the_wait_for_a_young_orphan_port_is_what_it_lacks_in_age(tmp_path):
    """Graph.close waits this long once after a killed node (a surviving writer made the killed
    reader's port again just before it stopped; CI saw two left), then removes it."""
    d = tmp_path
    assert shm.orphan_wait_s(d) == 0.0 and shm.orphan_wait_s(d / "absent") == 0.0
    _files(d, "fastrtps_port7431", "sem.fastrtps_port7431_mutex",  # orphan, 0.5 s old
           "fastrtps_port7433", "fastrtps_port7433_el")  # has its lock file: not an orphan
    made = time.time() - 0.5
    os.utime(d / "fastrtps_port7431", (made, made))
    wait = shm.orphan_wait_s(d)
    assert abs(wait - (shm.ORPHAN_PORT_AGE_S - 0.5)) < 0.1, wait
    assert "fastrtps_port7431" not in shm.unused(d)
    time.sleep(wait + 0.05)
    assert shm.orphan_wait_s(d) == 0.0
    assert set(shm.unused(d)) >= {"fastrtps_port7431", "sem.fastrtps_port7431_mutex"}
    with open(d / "fastrtps_port7431", "r+b") as f, mmap.mmap(f.fileno(), 4096):
        os.utime(d / "fastrtps_port7431")  # young again, but mapped: nothing to wait for
        assert shm.orphan_wait_s(d) == 0.0


def test_port_files_without_their_lock_are_told_apart_from_leftovers(tmp_path):
    """What the whole test run removes and reports (a port file a live writer made again, with
    its semaphore) and what fails it (a participant's segment, a port with its lock)."""
    d = tmp_path
    _files(d, "fastrtps_port7004", "sem.fastrtps_port7004_mutex",  # no lock file: an orphan
           "fastrtps_port7433", "fastrtps_port7433_el", "sem.fastrtps_port7433_mutex",
           "fastrtps_0123456789abcdef", "fastrtps_0123456789abcdef_el")
    names = sorted(p.name for p in d.iterdir())
    orphans, rest = shm.split_orphan_ports(names, d)
    assert orphans == ["fastrtps_port7004", "sem.fastrtps_port7004_mutex"]
    assert rest == sorted(set(names) - set(orphans))
    assert shm.split_orphan_ports([], d) == ([], [])
