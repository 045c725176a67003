"""quad_sitl.launch.shm: the Fast DDS shared-memory files a killed process leaves are removed,
and nothing that a live process holds or maps is touched (files made here, in a temporary
folder, with the names and locks Fast DDS uses; the graph case is in test_faults.py)."""

import mmap
import subprocess
import sys
import time

from quad_sitl.launch import shm

SEG = "fastrtps_0123456789abcdef"
LIVE = "fastrtps_fedcba9876543210"
MAPPED = "fastrtps_00000000000000aa"


def _files(d, *names):
    for n in names:
        (d / n).write_bytes(b"\0" * 4096)


def _hold_lock(path):
    """A process that holds ``path`` with flock, as a live participant holds its lock file."""
    code = ("import fcntl, sys, time; f = open(sys.argv[1], 'ab'); "
            "fcntl.flock(f, fcntl.LOCK_EX); print('locked', flush=True); time.sleep(60)")
    p = subprocess.Popen([sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE,
                         text=True)
    assert p.stdout.readline().strip() == "locked"
    return p


def test_unused_segments_and_ports_go_and_live_ones_stay(tmp_path):
    d = tmp_path
    _files(d, SEG, SEG + "_el", LIVE, LIVE + "_el", MAPPED, MAPPED + "_el",
           "fastrtps_port7411", "fastrtps_port7411_el", "sem.fastrtps_port7411_mutex",
           "fastrtps_port7413", "sem.fastrtps_port7413_mutex",  # a port kept by design
           "fastrtps_port7415", "fastrtps_port7415_sl", "sem.fastrtps_port7415_mutex",
           "someone_elses_segment", "fastrtps_nothex_el")
    holder = _hold_lock(d / (LIVE + "_el"))
    with open(d / MAPPED, "r+b") as f, mmap.mmap(f.fileno(), 4096) as m:
        m[0] = 1
        removed = shm.remove_unused(d)  # MAPPED: this process maps it (/proc/self/maps)
    holder.kill()
    holder.wait()
    assert sorted(removed) == sorted([
        SEG, SEG + "_el", "fastrtps_port7411", "fastrtps_port7411_el",
        "sem.fastrtps_port7411_mutex", "fastrtps_port7415", "fastrtps_port7415_sl",
        "sem.fastrtps_port7415_mutex"])
    left = {p.name for p in d.iterdir()}
    assert {LIVE, LIVE + "_el", MAPPED, MAPPED + "_el", "fastrtps_port7413",
            "sem.fastrtps_port7413_mutex", "someone_elses_segment",
            "fastrtps_nothex_el"} <= left
    # once its holder is gone, the live one is unused too
    time.sleep(0.1)
    assert set(shm.remove_unused(d)) >= {LIVE, LIVE + "_el"}


def test_a_missing_folder_is_nothing_to_remove(tmp_path):
    assert shm.remove_unused(tmp_path / "absent") == []
