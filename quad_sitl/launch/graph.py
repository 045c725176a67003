"""Start the four nodes as separate processes, watch them, stop them — the launcher's API.

``Graph(scenario, namespace=..., domain_id=..., mode=...)`` writes one parameter file in the
``ros__parameters`` form (``<workdir>/params.yaml``) from the scenario, starts each node with
``--ros-args -r __ns:=NS --params-file params.yaml`` in the chosen ROS domain with discovery on
localhost, logs each node's output to ``<workdir>/<node>.log``, and stops them by PID: SIGINT in
reverse start order, then SIGTERM, then SIGKILL, each after a timeout. Children get
PR_SET_PDEATHSIG so that they end if the launcher itself is killed, and the nodes on the lockstep
critical path get, in lockstep, one CPU of their own (:func:`cpu_plan`), or, when not pinned,
real-time (SCHED_FIFO) priority where permitted (:data:`RT_NODES`).
"""

from __future__ import annotations

import ctypes
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from quad_common.params import to_mapping
from quad_control.core import controllers
from quad_sitl import scenario as scenario_mod


@dataclass
class NodeSpec:
    name: str  #: node name (also the log file's name)
    module: str  #: python module with a main()
    params: dict = field(default_factory=dict)
    argv: list | None = None  #: full command instead of ``python -m module``
    remaps: dict = field(default_factory=dict)  #: topic remappings (``-r from:=to``)

    def remap_args(self) -> list:
        """``remaps`` as ROS arguments: ``["-r", "from:=to", ...]``."""
        return [a for k, v in self.remaps.items() for a in ("-r", f"{k}:={v}")]


@dataclass
class NodeProcess:
    spec: NodeSpec
    popen: subprocess.Popen
    log_path: Path

    @property
    def pid(self):
        return self.popen.pid

    def tail(self, n=15) -> str:
        try:
            lines = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join(lines[-n:])


def _pdeathsig():
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


#: Nodes on the lockstep critical path (every tick waits for them) and their SCHED_FIFO priority.
#: A woken real-time thread runs at once instead of waiting for a busy CPU's time slice: on the
#: 2-CPU reference machine the 120 s paper scenario runs ~1.5-2x faster through the graph, and a
#: tick costs ~15 context switches instead of ~45 (docs/performance.md). The nodes block between
#: messages; the kernel's RT throttling (95 %) still bounds them. QUAD_RT_PRIORITY=0 turns it off,
#: QUAD_RT_PRIORITY=N sets the priority; without the privilege (CAP_SYS_NICE or RLIMIT_RTPRIO)
#: the nodes run normally and their log says so. While the nodes run, the launching process's own
#: threads (its listener) get the same priority (:func:`promote_threads`), restored by stop().
RT_NODES = ("quad_sim_node", "adrc_attitude_node", "asmc_position_node")
RT_PRIORITY = 10


#: In realtime mode the trajectory node is on the critical path too: the ASMC flies the latest
#: reference it has, and at normal priority, on a machine whose CPUs real-time tasks keep busy,
#: it got the CPU only when the kernel throttled them (measured: reference gaps of 0.3-0.85 s).
RT_NODES_REALTIME = RT_NODES + ("trajectory_node",)


#: The default priority in realtime mode: a realtime loop has deadlines, a lockstep graph has
#: none and runs flat out, so on a shared machine the realtime one goes first (measured with
#: other lockstep graphs running: stalls of 200-400 ms at 10, ~55 ms at 20).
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


def promote_threads(priority: int) -> dict:
    """Give every thread of this process SCHED_FIFO ``priority``; returns what to pass to
    :func:`restore_threads`. Used by :meth:`Graph.start` for the launcher's own listener: with
    the nodes real-time and the listener not, a busy machine (another graph, say) starves the
    listener until it falls more than a keep-last-1000 history behind and loses messages
    (measured: two concurrent graphs, one listener lost 27 % of the outer ticks)."""
    saved = {}
    if priority <= 0:
        return saved
    for t in os.listdir("/proc/self/task"):
        tid = int(t)
        try:
            policy, param = os.sched_getscheduler(tid), os.sched_getparam(tid)
            if policy != os.SCHED_FIFO:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
                saved[tid] = (policy, param)
        except OSError:  # not permitted, or the thread has ended
            pass
    return saved


def restore_threads(saved: dict):
    for tid, (policy, param) in saved.items():
        try:
            os.sched_setscheduler(tid, policy, param)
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
    nothing from a second CPU, and on the reference machine (a 2-vCPU VM) every hand-over to a
    process asleep on the other CPU costs far more than the work: a bare Odometry/Wrench
    ping-pong takes ~140 us a round trip with both processes on one CPU and ~480 us across two,
    and the 4-process paper graph runs ~1.6x faster with the sim, ADRC and ASMC on one CPU
    (docs/performance.md, ``bench/bench_graph.py`` measures both). The trajectory node (it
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
    import fcntl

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
#: the preemption in the middle of a callback (the reader's DDS thread, then its executor thread,
#: then back to the writer to finish its callback): on the reference machine the sim's context
#: switches per tick fell from ~18 to ~3 and the 4-process graph ran 1.03-1.4x faster side by
#: side (120 s; more when context switches are dear, which varies with the machine's state), the
#: floor ping-pong ~1.3x (docs/performance.md, session 4). Unprivileged, unlike SCHED_FIFO.
#: ``QUAD_PIN_SCHED=other`` keeps SCHED_OTHER (to measure the difference).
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
    for t in os.listdir("/proc/self/task"):
        tid = int(t)
        try:
            saved[tid] = (os.sched_getaffinity(tid), os.sched_getscheduler(tid),
                          os.sched_getparam(tid))
            os.sched_setaffinity(tid, cpus)
        except OSError:  # the thread has ended
            saved.pop(tid, None)
            continue
        if policy is not None:
            set_pinned_policy(policy, tid)
    return saved


def restore_pinned(saved: dict):
    """Undo :func:`pin_threads`: each thread's affinity and scheduling as they were."""
    for tid, (cpus, policy, param) in saved.items():
        try:
            os.sched_setaffinity(tid, cpus)
            if os.sched_getscheduler(tid) != policy:
                os.sched_setscheduler(tid, policy, param)
        except OSError:
            pass


def _child_setup(name, mode=None, cpus=None, policy=os.SCHED_OTHER):
    """preexec_fn of a node: PR_SET_PDEATHSIG; pinned: the CPUs of :func:`cpu_plan` and
    ``policy`` (:func:`pin_policy`); else real-time priority for the critical path (a node not
    in :data:`RT_NODES` gets normal scheduling even though the launching thread may be
    real-time by then, :meth:`Graph.start`)."""
    prio = 0 if cpus else rt_priority(name, mode)
    policy = policy if cpus else os.SCHED_OTHER

    def setup():
        _pdeathsig()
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


def free_domain_id() -> int:
    """A ROS domain id for a private graph (1..101, chosen at random)."""
    return random.SystemRandom().randint(1, 101)


def child_env(domain_id: int, extra: dict | None = None) -> dict:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env["PYTHONUNBUFFERED"] = "1"
    # Synchronous publication: the publishing thread writes to the transport itself instead of
    # handing the sample to Fast DDS's asynchronous writer thread. Measured here: an
    # Odometry/Wrench round trip of ~0.3 ms instead of ~0.45-0.8 ms (bench/bench_graph.py).
    env.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    if extra:
        env.update(extra)
    return env


#: The vehicles of this package (our plant, MuJoCo): they publish every vehicle-side topic of the
#: contract, ``odom_outer`` included.
SIM_MODULES = ("quad_sim_node.node", "quad_sim_node.mujoco_node")


def node_specs(sc: scenario_mod.Scenario, scenario_path: str, mode: str, duration_s=None,
               expected_odom_subscribers=2, expected_clock_subscribers=4,
               step_timeout_s=10.0, vehicle: NodeSpec | None = None):
    """The four nodes with their parameters, derived from the scenario.

    In lockstep with one of our vehicles (:data:`SIM_MODULES`) the ASMC's ``odom`` is remapped
    to ``odom_outer`` (the outer-tick odometry only): it is then not woken by the 4 in 5
    messages it does not use, on the critical path of every tick (docs/performance.md)."""
    r = sc.rates
    sim_time = mode == "lockstep"
    pos_law = controllers.position_law(sc.controller.position)
    att_law = controllers.attitude_law(sc.controller.attitude)
    sim = vehicle or NodeSpec("quad_sim_node", "quad_sim_node.node")
    sim.params = {"scenario": scenario_path, "mode": mode,
                  "duration_s": float(duration_s or 0.0),
                  "expected_odom_subscribers": int(expected_odom_subscribers),
                  "expected_clock_subscribers": int(expected_clock_subscribers),
                  "step_timeout_s": float(step_timeout_s),
                  "applied_every_tick": bool(att_law.uses_applied_torque(sc.attitude_params)),
                  **sim.params}
    traj = NodeSpec("trajectory_node", "quad_control.nodes.trajectory_node",
                    {"scenario": scenario_path, "mode": mode, "rate_hz": float(r.outer_hz),
                     "use_sim_time": sim_time})
    asmc = NodeSpec("asmc_position_node", "quad_control.nodes.asmc_position_node",
                    {"controller": pos_law.name, **to_mapping(sc.position_params), "mode": mode,
                     "rate_hz": float(r.outer_hz),
                     "feedforward_payload": bool(sc.feedforward_payload),
                     "use_sim_time": sim_time})
    if mode == "lockstep" and sim.module in SIM_MODULES and sim.argv is None:
        asmc.remaps = {"odom": "odom_outer"}
    adrc = NodeSpec("adrc_attitude_node", "quad_control.nodes.adrc_attitude_node",
                    {"controller": att_law.name, **to_mapping(sc.attitude_params), "mode": mode,
                     "rate_hz": float(r.inner_hz), "setpoint_rate_hz": float(r.outer_hz),
                     "gravity_m_s2": float(pos_law.gravity_m_s2(sc.position_params)),
                     "use_sim_time": sim_time})
    return [sim, traj, asmc, adrc]


#: ``quad-sitl run --nodes``: the vehicle side of the graph (the first spec of
#: :func:`node_specs`, whichever vehicle it is) and the controller side, which may run on two
#: hosts in realtime mode (README, "Realtime across two hosts"); or node names, comma-separated.
NODE_GROUPS = ("all", "vehicle", "controllers")


def select_nodes(specs, which: str = "all") -> list:
    """The specs ``which`` names: ``all``, ``vehicle``, ``controllers`` or ``name1,name2``;
    ValueError naming what is unknown."""
    which = (which or "all").strip()
    if which == "all":
        return list(specs)
    if which == "vehicle":
        return list(specs[:1])
    if which == "controllers":
        return list(specs[1:])
    names = [n.strip() for n in which.split(",") if n.strip()]
    known = [s.name for s in specs]
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise ValueError(f"--nodes {which!r}: unknown node {', '.join(bad) or '(none)'}; "
                         f"use {', '.join(NODE_GROUPS)} or names from {', '.join(known)}")
    return [s for s in specs if s.name in names]


def params_yaml(specs, namespace: str) -> str:
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    doc = {f"{ns}/{s.name}": {"ros__parameters": s.params} for s in specs}
    return yaml.safe_dump(doc, sort_keys=False)


class GraphError(RuntimeError):
    pass


class Graph:
    """A running node graph. Use as a context manager, or call start()/stop()."""

    def __init__(self, specs, namespace="/quad", domain_id=None, workdir=None, env=None):
        self.specs = list(specs)
        self.namespace = "/" + namespace.strip("/") if namespace.strip("/") else "/"
        self.domain_id = free_domain_id() if domain_id is None else int(domain_id)
        self.workdir = Path(workdir or tempfile.mkdtemp(prefix="quad-sitl-"))
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.env = child_env(self.domain_id, env)
        self.procs: list[NodeProcess] = []
        self._promoted = {}
        self._pinned = {}
        self.cpus: CpuPlan | None = None
        self.exit_codes: dict[str, int] = {}

    def _pinnable(self) -> bool:
        """Only a whole lockstep graph is pinned: a part of one (the vehicle alone for an outside
        controller, a bag replay's controllers) talks to processes this launcher did not place."""
        modes = {s.params.get("mode") for s in self.specs}
        return modes == {"lockstep"} and set(CPU_PIN_NODES) <= {s.name for s in self.specs}

    def will_pin(self) -> bool:
        """Whether :meth:`start` will pin the graph (:func:`cpu_plan`); then nothing of it runs
        at real-time priority."""
        return self._pinnable() and cpu_plan("lockstep", claim=False) is not None

    def start(self):
        self.cpus = cpu_plan("lockstep") if self._pinnable() else None
        policy = pin_policy() if self.cpus is not None else os.SCHED_OTHER
        if self.cpus is not None:
            # Pinned: the nodes alone on their CPU, not real-time (SCHED_FIFO gains nothing
            # there, measured, and one busy loop at SCHED_FIFO on a single CPU would starve the
            # rest: seen once, four empty node logs after 60 s) but SCHED_BATCH (pin_policy),
            # and so is the launcher, off that CPU.
            self._pinned = pin_threads(self.cpus.others, policy)
        else:
            # This process listens to the nodes (the launcher's monitor records every message):
            # at their priority, its threads (its DDS receive threads too) are not starved by
            # them. Threads already real-time keep theirs (run.py sets its spinning thread's).
            self._promoted = promote_threads(max((rt_priority(s.name, s.params.get("mode"))
                                                  for s in self.specs), default=0))
        pfile = self.workdir / "params.yaml"
        pfile.write_text(params_yaml(self.specs, self.namespace))
        for spec in self.specs:
            log = self.workdir / f"{spec.name}.log"
            cmd = spec.argv or [sys.executable, "-m", spec.module]
            cmd = cmd + ["--ros-args", "-r", f"__ns:={self.namespace}", "-r",
                         f"__node:={spec.name}", "--params-file", str(pfile),
                         *spec.remap_args()]
            fh = open(log, "wb")  # noqa: SIM115 - lives as long as the process
            p = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=self.env,
                                 stdin=subprocess.DEVNULL, start_new_session=True,
                                 preexec_fn=_child_setup(
                                     spec.name, spec.params.get("mode"),
                                     self.cpus.cpus_for(spec.name) if self.cpus else None,
                                     policy))
            fh.close()
            self.procs.append(NodeProcess(spec, p, log))
        return self

    def dead(self):
        """Processes that have exited: [(NodeProcess, returncode)]."""
        out = []
        for p in self.procs:
            rc = p.popen.poll()
            if rc is not None:
                out.append((p, rc))
        return out

    def by_name(self, name) -> NodeProcess:
        for p in self.procs:
            if p.spec.name == name:
                return p
        raise KeyError(name)

    def stop(self, timeout_s: float = 2.0) -> dict:
        """Stop every process by PID (SIGINT, then SIGTERM, then SIGKILL); return exit codes."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [p for p in reversed(self.procs) if p.popen.poll() is None]
            if not alive:
                break
            for p in alive:
                try:
                    os.kill(p.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + (timeout_s if sig != signal.SIGKILL else 5.0)
            for p in alive:
                try:
                    p.popen.wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        self.exit_codes = {p.spec.name: p.popen.poll() for p in self.procs}
        restore_threads(self._promoted)
        self._promoted = {}
        restore_pinned(self._pinned)
        self._pinned = {}
        if self.cpus is not None:
            self.cpus.release()
        return self.exit_codes

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
