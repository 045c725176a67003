"""Process control of the node graph: start the nodes as processes, watch them, stop them.

``Graph(specs, namespace=..., domain_id=..., workdir=...)`` takes the :class:`NodeSpec` list of
quad_sitl.launch.specs, writes their parameter file (``<workdir>/params.yaml``, the
``ros__parameters`` form), starts each node with ``--ros-args -r __ns:=NS -r __node:=NAME
--params-file params.yaml`` in the chosen ROS domain with discovery on localhost, logs each
node's output to ``<workdir>/<node>.log``, and stops them by PID: SIGINT in reverse start order,
then SIGTERM, then SIGKILL, each after a timeout. Children get PR_SET_PDEATHSIG so that they end
if the launcher itself is killed; where and how they run (CPU pinning, real-time priority) is
quad_sitl.launch.sched.
"""

from __future__ import annotations

import ctypes
import functools
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from quad_sitl.launch import domains, sched, shm
from quad_sitl.launch.specs import NodeSpec, node_specs, params_yaml

#: node_specs and NodeSpec live in quad_sitl.launch.specs; bagtools.replay reaches them here too
__all__ = ["Graph", "GraphError", "NodeProcess", "NodeSpec", "child_env", "domain_from_env",
           "node_specs"]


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


@functools.cache
def _libc():
    """libc through ctypes, loaded once in the launcher (not after fork in each child), with the
    prototype of signal(2); None where it cannot be loaded."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
    except OSError:
        return None
    libc.signal.restype = ctypes.c_void_p
    libc.signal.argtypes = (ctypes.c_int, ctypes.c_void_p)
    return libc


def _child_signals(libc):
    """In a child: PR_SET_PDEATHSIG (SIGTERM when the launcher dies), and SIGINT and SIGTERM
    back to their default action. An ignored signal stays ignored across exec, and a launcher
    started where SIGINT is ignored (a background job of a script, a pytest-xdist worker) would
    otherwise start nodes that SIGINT cannot stop (a plain Python process then never raises
    KeyboardInterrupt; stop() had to escalate to SIGTERM)."""
    if libc is None:
        return
    for sig in (signal.SIGINT, signal.SIGTERM):
        libc.signal(int(sig), None)  # SIG_DFL == 0
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def _preexec(scheduling):
    """preexec_fn of a node: its signals (:func:`_child_signals`), then its scheduling
    (sched.child_scheduling)."""
    libc = _libc()

    def setup():
        _child_signals(libc)
        scheduling()

    return setup


def domain_from_env(domain_id: int | None) -> int | None:
    """``domain_id``, or when None ``$ROS_DOMAIN_ID`` when set (else None)."""
    if domain_id is None and os.environ.get("ROS_DOMAIN_ID"):
        return int(os.environ["ROS_DOMAIN_ID"])
    return domain_id


def child_env(domain_id: int, extra: dict | None = None) -> dict:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env["PYTHONUNBUFFERED"] = "1"
    # Synchronous publication: the publishing thread writes to the transport itself instead of
    # handing the sample to Fast DDS's asynchronous writer thread, a thread hop less a message
    # (docs/performance.md).
    env.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    # Writers heartbeat every 50 ms, not every 3 s: a reliable stream that lost a sample (a busy
    # reader's shared-memory port full) is repaired that much sooner (config/fastdds_local.xml).
    # A profile the environment names (config/fastdds_udp.xml across hosts) is kept.
    if not (env.get("FASTRTPS_DEFAULT_PROFILES_FILE") or env.get("FASTDDS_DEFAULT_PROFILES_FILE")):
        profile = local_profile()
        if profile is not None:
            env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    if extra:
        env.update(extra)
    return env


def local_profile() -> Path | None:
    """config/fastdds_local.xml (the graph's Fast DDS profile on one machine), None if absent."""
    from quad_common.params import ParamError
    from quad_common.scenario_file import config_dir

    try:
        path = config_dir() / "fastdds_local.xml"
    except ParamError:  # no config folder: Fast DDS's defaults
        return None
    return path if path.is_file() else None


class GraphError(RuntimeError):
    pass


class Graph:
    """A running node graph. Use as a context manager, or call start()/stop()."""

    def __init__(self, specs: list[NodeSpec], namespace="/quad", domain_id=None, workdir=None,
                 env=None):
        self.specs = list(specs)
        self.namespace = "/" + namespace.strip("/") if namespace.strip("/") else "/"
        #: the domain claimed for this graph when none was given (quad_sitl.launch.domains): no
        #: other graph of this machine gets it until :meth:`close`
        self.domain_claim = domains.claim() if domain_id is None else None
        self.domain_id = self.domain_claim.domain if domain_id is None else int(domain_id)
        self.workdir = Path(workdir or tempfile.mkdtemp(prefix="quad-sitl-"))
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.env = child_env(self.domain_id, env)
        self.procs: list[NodeProcess] = []
        self._promoted = {}
        self._pinned = {}
        self.cpus: sched.CpuPlan | None = None
        self.exit_codes: dict[str, int] = {}
        self.shm_removed: list[str] = []  # /dev/shm files removed after a killed node
        #: nodes that ignored SIGINT and SIGTERM at :meth:`stop` (SIGKILLed; ours wrote their
        #: threads' stacks to their logs first)
        self.stuck_at_stop: list[str] = []

    def _pinnable(self) -> bool:
        """Only a whole lockstep graph is pinned: a part of one (the vehicle alone for an outside
        controller, a bag replay's controllers) talks to processes this launcher did not place."""
        modes = {s.params.get("mode") for s in self.specs}
        return modes == {"lockstep"} and set(sched.CPU_PIN_NODES) <= {s.name for s in self.specs}

    def will_pin(self) -> bool:
        """Whether :meth:`start` will pin the graph (:func:`sched.cpu_plan`); then nothing of it
        runs at real-time priority."""
        return self._pinnable() and sched.cpu_plan("lockstep", claim=False) is not None

    def start(self):
        self.cpus = sched.cpu_plan("lockstep") if self._pinnable() else None
        policy = sched.pin_policy() if self.cpus is not None else os.SCHED_OTHER
        if self.cpus is not None:
            # Pinned: the nodes alone on their CPU, not real-time (SCHED_FIFO gains nothing
            # there, and one busy loop at SCHED_FIFO on a single CPU would starve the rest) but
            # SCHED_BATCH (sched.pin_policy), and so is the launcher, off that CPU.
            self._pinned = sched.pin_threads(self.cpus.others, policy)
        else:
            # This process listens to the nodes (the launcher's monitor records every message):
            # at their priority, its threads (its DDS receive threads too) are not starved by
            # them. Threads already real-time keep theirs (run.py sets its spinning thread's).
            self._promoted = sched.promote_threads(max((sched.rt_priority(s.name,
                                                                          s.params.get("mode"))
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
                                 preexec_fn=_preexec(sched.child_scheduling(
                                     spec.name, spec.params.get("mode"),
                                     self.cpus.cpus_for(spec.name) if self.cpus else None,
                                     policy)))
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

    def stop(self, timeout_s: float = 5.0) -> dict:
        """Stop every process by PID (SIGINT, then SIGTERM, then SIGKILL, ``timeout_s`` each);
        return exit codes. A node ends in well under a second on SIGINT (docs/interfaces.md);
        the grace is for a machine so loaded that its DDS teardown takes seconds (2 s was seen
        to SIGKILL a healthy node at load average 6)."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [p for p in reversed(self.procs) if p.popen.poll() is None]
            if not alive:
                break
            if sig == signal.SIGKILL:
                self._dump_stacks(alive)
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
        if any(c is not None and c < 0 for c in self.exit_codes.values()):
            # a killed node could not remove its Fast DDS shared memory: what nobody holds or
            # maps any more goes (quad_sitl.launch.shm, Fast DDS's own rule)
            self.shm_removed = shm.remove_unused()
        sched.restore_threads(self._promoted)
        self._promoted = {}
        sched.restore_pinned(self._pinned)
        self._pinned = {}
        if self.cpus is not None:
            self.cpus.release()
        return self.exit_codes

    def _dump_stacks(self, procs, wait_s: float = 0.5):
        """Before the SIGKILL of nodes that ignored SIGINT and SIGTERM: SIGUSR1 to each of ours
        (``python -m`` a module: quad_common.ros.runtime registers faulthandler on it), which
        writes every thread's Python stack to the node's log, so that what it was stuck in is
        kept. Not sent to another program (a vehicle's own executable): it may not handle it.
        The names go to ``stuck_at_stop``."""
        ours = [p for p in procs if p.spec.argv is None]
        for p in ours:
            try:
                os.kill(p.pid, signal.SIGUSR1)
            except ProcessLookupError:
                pass
        if ours:
            time.sleep(wait_s)
        self.stuck_at_stop = [p.spec.name for p in procs]

    def close(self):
        """Give back the domain id claimed for this graph (after :meth:`stop`, and after any
        listener of this process in that domain is gone). After a killed node, what it left in
        /dev/shm is removed once more: the ports this process's listener mapped until it went
        could not go in :meth:`stop`, and a port file that a surviving node's writer made again
        for the killed node's reader just before it stopped is waited for until it is old enough
        to judge (at most ``shm.ORPHAN_PORT_AGE_S``; CI saw two left)."""
        if any(c is not None and c < 0 for c in self.exit_codes.values()):
            self.shm_removed = self.shm_removed + shm.remove_unused()
            wait = shm.orphan_wait_s()
            if wait > 0.0:
                time.sleep(wait + 0.05)
                self.shm_removed = self.shm_removed + shm.remove_unused()
        if self.domain_claim is not None:
            self.domain_claim.release()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
        self.close()
