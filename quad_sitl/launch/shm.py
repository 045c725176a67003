"""Fast DDS shared-memory files that a killed process left in /dev/shm, and their removal.

Fast DDS's shared-memory transport keeps, per participant, a segment ``fastrtps_<16 hex>`` and
per listening port ``fastrtps_port<N>``; each comes with a lock file (``..._el`` or ``..._sl``)
that the owner holds with ``flock`` while it lives, and a port also with a named semaphore
``sem.fastrtps_port<N>_mutex``. A process that ends normally removes its segment; one that is
SIGKILLed cannot, and its files stay until someone removes them. The rule for "nobody uses it" is
Fast DDS's own (``fastdds shm clean``, tools/fastdds/shm/clean.py): the lock file can be locked
exclusively, so no live process holds it. The launcher applies it after a graph in which a
process was killed (:meth:`quad_sitl.launch.graph.Graph.stop`, and again in
:meth:`~quad_sitl.launch.graph.Graph.close` once the launcher's listener is gone), and more
cautiously than that tool for ports: a port file that any process we can see still maps is kept
(its number is reused by the next participant listening on it). A dead participant's segment
goes even while this process (the launcher's listener) still maps it, not while another does.
Files of live processes, ours or anyone's, are left alone.
"""

from __future__ import annotations

import fcntl
import os
import re
import time
from pathlib import Path

SHM_DIR = Path("/dev/shm")
_SEGMENT_LOCK = re.compile(r"^fastrtps_[0-9a-z]{16}_(el|sl)$")
_PORT_LOCK = re.compile(r"^fastrtps_port\d{1,5}_(el|sl)$")
_PORT = re.compile(r"^fastrtps_port\d{1,5}$")


def _held(path: Path) -> bool:
    """Whether a live process holds ``path`` locked (we cannot take the lock ourselves)."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_APPEND)
    except OSError:
        return True  # not ours to judge (another user's, or gone): leave it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except OSError:
        return True
    finally:
        os.close(fd)  # drops the lock, if we got it


def mapped(pids=None, shm_dir: Path = SHM_DIR) -> set[str]:
    """Names of the files in ``shm_dir`` that the processes ``pids`` (default: every process
    this user can see) map."""
    prefix = f"{shm_dir}/"
    out = set()
    for pid in pids if pids is not None else (p for p in os.listdir("/proc") if p.isdigit()):
        try:
            with open(f"/proc/{pid}/maps") as f:
                for line in f:
                    i = line.find(prefix)
                    if i >= 0:
                        out.add(line[i + len(prefix):].split()[0])
        except OSError:
            pass
    return out


#: A port file with no lock file (a writer opened the port of a reader that was gone) is judged
#: only once it is this old: the next participant creates the file before it locks it.
ORPHAN_PORT_AGE_S = 2.0


def unused(shm_dir: Path = SHM_DIR) -> list[str]:
    """The Fast DDS files in ``shm_dir`` that nobody uses: a segment (its file and its lock)
    whose lock no live process holds and that no other process maps; a port (its file, lock
    and semaphore) whose lock no live process holds and that no process maps; a port file
    without a lock file that no process maps, older than :data:`ORPHAN_PORT_AGE_S`, with its
    semaphore."""
    try:
        names = os.listdir(shm_dir)
    except OSError:
        return []
    me = str(os.getpid())  # every process's maps read once: the others', then ours
    in_use_elsewhere = mapped((p for p in os.listdir("/proc") if p.isdigit() and p != me),
                              shm_dir=shm_dir)
    in_use = in_use_elsewhere | mapped([me], shm_dir=shm_dir)
    out: list[str] = []
    present = set(names)
    orphans = _orphan_ages(shm_dir, present, in_use)
    for name in sorted(names):
        if name in orphans:
            if orphans[name] >= ORPHAN_PORT_AGE_S:
                out += [f for f in (name, f"sem.{name}_mutex") if f in present]
            continue
        if _SEGMENT_LOCK.match(name):
            files = [name[:-3], name]
        elif _PORT_LOCK.match(name):
            files = [name[:-3], name, f"sem.{name[:-3]}_mutex"]
        else:
            continue
        # a port is kept while anyone maps it: its number is reused by the next participant
        # that listens on it, and a writer that maps the old file would write to nobody; a
        # participant's segment (its GUID, never reused) goes once its owner is gone even
        # while this process still maps it (the launcher's listener read from it; the mapping
        # stays valid, only the name goes), but not while another process maps it: one that
        # has just made its segment maps it before it takes the lock (removing it then left
        # its readers unable to open it, and its reliable writers re-sending for ever)
        busy = in_use_elsewhere if _SEGMENT_LOCK.match(name) else in_use
        if files[0] not in busy and not _held(shm_dir / name):
            out += [f for f in files if (shm_dir / f).exists()]
    return out


def _lockless_port(name: str, present: set[str]) -> bool:
    """Whether ``name`` is a port file whose lock file is not in ``present``."""
    return bool(_PORT.match(name)) and not {name + "_el", name + "_sl"} & present


def _orphan_ages(shm_dir: Path, names: set[str], in_use: set[str]) -> dict[str, float]:
    """Age (s) of each port file in ``names`` without a lock file that no process maps (a
    writer opened the port of a reader that was gone)."""
    now, out = time.time(), {}
    for name in names:
        if _lockless_port(name, names) and name not in in_use:
            try:
                out[name] = now - (shm_dir / name).stat().st_mtime
            except OSError:
                pass
    return out


def split_orphan_ports(names, shm_dir: Path = SHM_DIR) -> tuple[list[str], list[str]]:
    """``names`` (e.g. of :func:`unused`) split into the port files without a lock file, with
    their semaphores, and the rest. Such a port file is not a process's leftover: a live
    writer makes it again when it sends to a reader that is gone (its owner removed it). Port
    numbers from 7000 up are taken in turn by the participants of the machine, whatever their
    domain, and taken again once free, so the writer may be another graph's."""
    try:
        present = set(os.listdir(shm_dir))
    except OSError:
        present = set()
    ports = {n for n in names if _lockless_port(n, present)}
    orphans = ports | {n for n in names if n.startswith("sem.") and n[4:-6] in ports}
    return sorted(orphans), sorted(n for n in names if n not in orphans)


def orphan_wait_s(shm_dir: Path = SHM_DIR) -> float:
    """Seconds until every port file without a lock file that nobody maps is old enough for
    :func:`unused` to take it (0.0 when there is none)."""
    try:
        names = set(os.listdir(shm_dir))
    except OSError:
        return 0.0
    if not any(_PORT.match(n) for n in names):
        return 0.0  # no port at all: no process's maps to read
    ages = _orphan_ages(shm_dir, names, mapped(shm_dir=shm_dir))
    wait = max((ORPHAN_PORT_AGE_S - a for a in ages.values()), default=0.0)
    return min(max(wait, 0.0), ORPHAN_PORT_AGE_S)


def remove_unused(shm_dir: Path = SHM_DIR) -> list[str]:
    """Remove :func:`unused` files; return the names of those removed."""
    return remove(unused(shm_dir), shm_dir)


def remove(names, shm_dir: Path = SHM_DIR) -> list[str]:
    """Remove the files ``names`` of ``shm_dir``; return the names of those removed."""
    removed: list[str] = []
    for name in names:
        try:
            (shm_dir / name).unlink()
            removed.append(name)
        except OSError:
            pass  # gone meanwhile, or another user's: not ours to remove
    return removed
