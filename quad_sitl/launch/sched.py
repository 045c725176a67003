"""Where and how the graph's processes run: CPU pinning and scheduling policy (Linux).

Two regimes, chosen per graph by :meth:`quad_sitl.launch.graph.Graph.start`:

* **pinned** (a whole lockstep graph on a machine of two or more CPUs, :func:`cpu_plan`): the
  nodes of the lockstep critical path (:data:`CPU_PIN_NODES`) share one CPU that no other graph
  of this machine holds (an flock, :func:`claim_lock`); the rest of the graph and the launcher
  run on the other CPUs; everything at SCHED_BATCH (:func:`pin_policy`);
* **not pinned** (realtime mode, one CPU, ``QUAD_CPU_PIN=off``, a part of a graph): the nodes of
  the critical path at SCHED_FIFO where permitted (:func:`rt_priority`), and the launcher's own
  threads at the same priority while they run (:func:`promote_threads`).

docs/performance.md has the measurements behind both.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import threading
from dataclasses import dataclass

#: Nodes on the lockstep critical path (every tick waits for them) and their SCHED_FIFO priority.
#: A woken real-time thread runs at once instead of waiting for a busy CPU's time slice, and the
#: kernel's RT throttling (95 %) still bounds the nodes, which block between messages.
#: QUAD_RT_PRIORITY=0 turns it off, QUAD_RT_PRIORITY=N sets the priority; without the privilege
#: (CAP_SYS_NICE or RLIMIT_RTPRIO) the nodes run normally and their log says so.
RT_NODES = ("quad_sim_node", "adrc_attitude_node", "asmc_position_node")
RT_PRIORITY = 10

#: In realtime mode the trajectory node is on the critical path too: the ASMC flies the latest
#: reference it has, and at normal priority beside busy real-time nodes it gets the CPU only when
#: the kernel throttles them.
RT_NODES_REALTIME = RT_NODES + ("trajectory_node",)

#: The default priority in realtime mode: a realtime loop has deadlines, a lockstep graph has none
#: and runs flat out, so on a shared machine the realtime one goes first.
RT_PRIORITY_REALTIME = 20


def rt_priority(name: str, mode: str | None = None) -> int:
    """The SCHED_FIFO priority the launcher gives node ``name`` in ``mode`` (0: normal
    scheduling)."""
    if name not in (RT_NODES_REALTIME if mode == "realtime" else RT_NODES):
        return 0
    default = RT_PRIORITY_REALTIME if mode == "realtime" else RT_PRIORITY
    text = os.environ.get("QUAD_RT_PRIORITY", "").strip().lower()
    if text in ("0", "off", "no", "false"):
        return 0
    try:
        return max(0, min(99, int(text))) if text else default
    except ValueError:
        return default


def set_realtime(priority: int) -> bool:
    """Make the calling process SCHED_FIFO at ``priority``; False (and one line on stderr) if
    that is not permitted."""
    if priority <= 0:
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return True
    except (OSError, AttributeError) as exc:
        os.write(2, f"quad-sitl: no real-time priority ({exc}); running with normal "
                 "scheduling\n".encode())
        return False


def _threads() -> list:
    return [int(t) for t in os.listdir("/proc/self/task")]


#: the key under which :func:`promote_threads` and :func:`pin_threads` keep the state to give a
#: thread started while they were in force (it inherited theirs, and may outlive the graph: a DDS
#: thread of a context the process keeps, in a pytest session say)
NEW_THREADS = "new"


def promote_threads(priority: int) -> dict:
    """Give every thread of this process SCHED_FIFO ``priority``; returns what to pass to
    :func:`restore_threads`. For the launcher's own listener: with the nodes real-time and the
    listener not, a busy machine starves the listener until it falls more than its history
    behind and loses messages."""
    saved = {}
    if priority <= 0:
        return saved
    me = threading.get_native_id()
    for tid in _threads():
        try:
            policy, param = os.sched_getscheduler(tid), os.sched_getparam(tid)
            if policy != os.SCHED_FIFO:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
                saved[tid] = (policy, param)
        except OSError:  # not permitted, or the thread has ended
            pass
    if me in saved:
        saved[NEW_THREADS] = saved[me]
    return saved


def restore_threads(saved: dict):
    """Undo :func:`promote_threads`, for the threads started since too."""
    new = saved.get(NEW_THREADS)
    for tid in _threads():
        was = saved.get(tid)
        try:
            if was is None and new is not None and os.sched_getscheduler(tid) == os.SCHED_FIFO:
                was = new  # started while promoted: it inherited SCHED_FIFO
            if was is not None:
                os.sched_setscheduler(tid, *was)
        except OSError:
            pass


#: Lockstep: the nodes that share one CPU (:func:`cpu_plan`); the others and the launcher get the
#: remaining CPUs.
CPU_PIN_NODES = RT_NODES
_CPU_LOCK_DIR = os.path.join(tempfile.gettempdir(), "quad_control-cpus")


@dataclass
class CpuPlan:
    """Where a lockstep graph runs: ``critical`` (one CPU) for :data:`CPU_PIN_NODES`, ``others``
    for the rest of the graph and the launcher. ``fd`` holds the flock that claims ``critical``
    while the graph runs (None: not claimed, every CPU was taken by other graphs)."""

    critical: int
    others: frozenset
    fd: int | None = None

    def cpus_for(self, name: str) -> set:
        return {self.critical} if name in CPU_PIN_NODES else set(self.others)

    def release(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def cpu_plan(mode: str | None = "lockstep", claim: bool = True) -> CpuPlan | None:
    """The CPUs of a lockstep graph, or None (realtime mode, one CPU, ``QUAD_CPU_PIN=off``).

    A lockstep tick is a chain (odom -> ADRC -> wrench_cmd, and on outer ticks through the ASMC):
    at any moment one of its processes works and the others wait for it, so the chain gains
    nothing from a second CPU, and a hand-over to a process asleep on another CPU costs more than
    one on the same CPU (``bench/bench_graph.py`` measures both). The trajectory node (it
    publishes ahead) and the launcher's listener run on the other CPUs.

    ``QUAD_CPU_PIN``: ``auto`` (default) claims a CPU no other graph of this machine holds (an
    flock under ``$TMPDIR/quad_control-cpus``), the last one first, so two graphs on two CPUs
    take one each; ``N``: CPU N; ``off``: no pinning. ``claim`` False: whether there would be a
    plan, without claiming a CPU (the plan's CPU is then only a guess).
    """
    text = os.environ.get("QUAD_CPU_PIN", "auto").strip().lower()
    if mode == "realtime" or text in ("off", "no", "false", "none"):
        return None
    try:
        allowed = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None
    if len(allowed) < 2:
        return None
    if text not in ("", "auto"):
        try:
            cpu = int(text)
        except ValueError:
            cpu = None
        if cpu not in allowed:
            os.write(2, f"quad-sitl: QUAD_CPU_PIN={text!r} is not one of the CPUs {allowed} "
                     "(or auto, off): no CPU pinning\n".encode())
            return None
        return CpuPlan(cpu, frozenset(allowed) - {cpu})
    if not claim:
        return CpuPlan(allowed[-1], frozenset(allowed[:-1]))
    for cpu in reversed(allowed):
        fd = claim_lock(_CPU_LOCK_DIR, f"{cpu}.lock")
        if fd is not None:
            return CpuPlan(cpu, frozenset(allowed) - {cpu}, fd)
    cpu = allowed[os.getpid() % len(allowed)]  # more graphs than CPUs: share one
    return CpuPlan(cpu, frozenset(allowed) - {cpu})


def claim_lock(directory: str, name: str) -> int | None:
    """An exclusive, non-blocking ``flock`` on ``directory/name`` (created as needed): the open
    file descriptor that holds it (close it to give it back; the kernel drops it when the process
    ends, however it ends), or None if another process holds it."""
    os.makedirs(directory, exist_ok=True)
    fd = os.open(os.path.join(directory, name), os.O_CREAT | os.O_RDWR, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


#: The scheduling policy of a pinned lockstep graph: its nodes and the launcher's threads.
#: SCHED_BATCH is normal time-sharing without wake-up preemption: a node that publishes wakes the
#: reader, but the reader runs when the writer blocks, not at once. A lockstep tick is a chain in
#: which the writer blocks right after publishing anyway, so nothing waits longer; what goes is
#: the preemption in the middle of a callback (fewer context switches a tick). Unprivileged,
#: unlike SCHED_FIFO. ``QUAD_PIN_SCHED=other`` keeps SCHED_OTHER (to measure the difference).
PIN_POLICIES = {"batch": os.SCHED_BATCH, "other": os.SCHED_OTHER}


def pin_policy() -> int:
    """The policy of :data:`PIN_POLICIES` that ``QUAD_PIN_SCHED`` names (default batch)."""
    text = os.environ.get("QUAD_PIN_SCHED", "batch").strip().lower()
    if text not in PIN_POLICIES:
        os.write(2, f"quad-sitl: QUAD_PIN_SCHED={text!r} is not one of "
                 f"{', '.join(PIN_POLICIES)}: batch\n".encode())
        text = "batch"
    return PIN_POLICIES[text]


def set_pinned_policy(policy: int, tid: int = 0):
    """Give thread ``tid`` (0: the caller) ``policy`` at static priority 0; a thread that has
    ended, or a policy that is not permitted, is left as it is."""
    try:
        if os.sched_getscheduler(tid) != policy:
            os.sched_setscheduler(tid, policy, os.sched_param(0))
    except OSError:
        pass


def pin_threads(cpus, policy: int | None = None) -> dict:
    """Set the CPU affinity (and, unless None, the scheduling ``policy``) of every thread of this
    process (threads started later inherit both from theirs); returns what to pass to
    :func:`restore_pinned`."""
    saved = {}
    me = threading.get_native_id()
    for tid in _threads():
        try:
            saved[tid] = (os.sched_getaffinity(tid), os.sched_getscheduler(tid),
                          os.sched_getparam(tid))
            os.sched_setaffinity(tid, cpus)
        except OSError:  # the thread has ended
            saved.pop(tid, None)
            continue
        if policy is not None:
            set_pinned_policy(policy, tid)
    if me in saved:
        saved[NEW_THREADS] = saved[me] + (set(cpus),)
    return saved


def restore_pinned(saved: dict):
    """Undo :func:`pin_threads`: each thread's affinity and scheduling as they were; a thread
    started since, still on the pinned CPUs, gets what the caller had."""
    new = saved.get(NEW_THREADS)
    for tid in _threads():
        was = saved.get(tid)
        try:
            if was is None and new is not None and os.sched_getaffinity(tid) == new[3]:
                was = new[:3]
            if was is None:
                continue
            cpus, policy, param = was
            os.sched_setaffinity(tid, cpus)
            if os.sched_getscheduler(tid) != policy:
                os.sched_setscheduler(tid, policy, param)
        except OSError:
            pass


def child_scheduling(name, mode=None, cpus=None, policy=os.SCHED_OTHER):
    """What a node's process does to itself before it runs (called in the child): pinned, the
    CPUs of :func:`cpu_plan` and ``policy`` (:func:`pin_policy`); else real-time priority for the
    critical path (a node not in :data:`RT_NODES` gets normal scheduling even though the
    launching thread may be real-time by then)."""
    prio = 0 if cpus else rt_priority(name, mode)
    policy = policy if cpus else os.SCHED_OTHER

    def setup():
        if cpus:
            try:
                os.sched_setaffinity(0, cpus)
            except OSError:
                pass
        if prio > 0:
            set_realtime(prio)
        else:
            set_pinned_policy(policy)

    return setup
