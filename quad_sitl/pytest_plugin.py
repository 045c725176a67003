"""The pytest plugin of quad_control: launch_testing-style fixtures for the node graph.

Installing the package registers it (the ``pytest11`` entry point ``quad_control``), so that any
project's tests get these fixtures without a conftest.py (docs/testing.md has worked examples):

``launch_graph`` (function scope) and ``launch_graph_module`` (module scope)
    factories: ``g = launch_graph("paper", overrides=..., vehicle=..., mode=..., namespace=...,
    processes=[Process(...)], replace={"asmc_position_node": Process(...)}, topics={...})``
    starts the graph in a private ROS domain and returns a :class:`GraphUnderTest` once every
    contract topic and every topic named in ``topics`` has a matched publisher (launch_testing's
    ``ReadyToTest``). At the end of the scope every graph is stopped by PID and checked for
    leftovers (processes, /dev/shm segments, the domain lock): a leftover fails the test.
``ros_domain``
    a private ROS domain id, claimed for the test and given back (for tests that start their
    own processes).

The graph (:class:`GraphUnderTest`) gives ``wait_for_topics``, ``history``, ``run_until``,
``run_to_end``, ``proc_output`` (``wait_for``, ``assert_sequence``), ``assert_exit_codes`` and
``assert_nothing_left``. Failures name the topic or the process, its log file and its last lines.
"""

from __future__ import annotations

import dataclasses
import re
import shlex
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import pytest

__all__ = ["GraphUnderTest", "Process", "ProcessOutput", "launch_graph", "launch_graph_module",
           "ros_domain"]

_SHM = Path("/dev/shm")


@dataclasses.dataclass
class Process:
    """A process to start with the graph, in its private domain and environment.

    ``cmd``: a command line (list or string), or ``module``: a python module run as
    ``python -m module``. It is started as a ROS node: ``--ros-args -r __ns:=NS -r __node:=NAME
    --params-file <workdir>/params.yaml`` are appended (its ``params`` are in that file under its
    name) unless ``ros_args=False``. ``env`` adds variables for this process only. Its output
    goes to ``<workdir>/<name>.log`` (``g.proc_output``)."""

    name: str
    cmd: Sequence[str] | str | None = None
    module: str | None = None
    params: Mapping | None = None
    remaps: Mapping | None = None
    env: Mapping | None = None
    ros_args: bool = True

    def __post_init__(self):
        if (self.cmd is None) == (self.module is None):
            raise ValueError(f"Process {self.name!r}: give exactly one of cmd= and module=")

    def spec(self, base=None):
        """The launcher's NodeSpec of this process (``base``: the spec it replaces, whose
        parameters and remappings it keeps unless given its own)."""
        from quad_sitl.launch.specs import NodeSpec

        argv = None
        if self.cmd is not None:
            argv = shlex.split(self.cmd) if isinstance(self.cmd, str) else list(self.cmd)
        if self.env:
            argv = ["env", *(f"{k}={v}" for k, v in self.env.items()),
                    *(argv or [sys.executable, "-m", self.module])]
        if not self.ros_args:  # the launcher's --ros-args become unused "$1"... of sh -c
            argv = ["sh", "-c", "exec " + shlex.join(argv or [sys.executable, "-m", self.module]),
                    self.name]
        params = dict(base.params) if base is not None and self.params is None else {}
        params.update(self.params or {})
        remaps = dict(base.remaps) if base is not None and self.remaps is None else {}
        remaps.update(self.remaps or {})
        return NodeSpec(self.name, self.module or (argv[0] if argv else ""), params, argv, remaps)


def _tail_block(proc, n=15) -> str:
    text = proc.tail(n)
    body = "\n".join("    " + line for line in text.splitlines()) or "    (no output)"
    return f"  {proc.spec.name} (pid {proc.pid}, log {proc.log_path}), last lines:\n{body}"


class ProcessOutput:
    """The output of the graph's processes (launch_testing's ``proc_output``), read from their
    log files. ``process`` is a node name (``"asmc_position_node"``) or a :class:`Process`."""

    def __init__(self, graph: GraphUnderTest):
        self._g = graph

    def _proc(self, process):
        name = getattr(process, "name", process)
        try:
            return self._g.graph.by_name(name)
        except KeyError:
            names = ", ".join(p.spec.name for p in self._g.graph.procs)
            raise AssertionError(f"no process {name!r} in the graph (processes: {names})") \
                from None

    def lines(self, process) -> list[str]:
        p = self._proc(process)
        try:
            return p.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return []

    def wait_for(self, process, pattern, timeout=30.0, *, after=0) -> re.Match:
        """Wait until a line of ``process``'s output (from line ``after`` on) matches the regular
        expression ``pattern``; returns the match. AssertionError naming the process, its log
        and its last lines on timeout, or at once if the process exits without printing it."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        p = self._proc(process)
        while True:
            for line in self.lines(process)[after:]:
                m = rx.search(line)
                if m:
                    return m
            exited = p.popen.poll()
            if exited is not None or time.monotonic() >= deadline:
                why = f"exited with code {exited}" if exited is not None else \
                    f"did not print it within {timeout:g} s"
                raise AssertionError(f"process {p.spec.name} {why}: no line matches "
                                     f"{pattern!r}\n{_tail_block(p)}")
            time.sleep(0.05)

    def assert_sequence(self, process, patterns: Sequence[str]):
        """The output of ``process`` has lines matching ``patterns`` in this order (other lines
        between them allowed); AssertionError naming the first pattern not found after the
        previous one."""
        lines = self.lines(process)
        i = 0
        for k, pat in enumerate(patterns):
            rx = re.compile(pat)
            while i < len(lines) and not rx.search(lines[i]):
                i += 1
            if i == len(lines):
                p = self._proc(process)
                where = f" after a line matching {patterns[k - 1]!r}" if k else ""
                raise AssertionError(f"process {p.spec.name}: pattern {k + 1} of "
                                     f"{len(patterns)}, {pat!r}, not found{where}\n"
                                     f"{_tail_block(p)}")
            i += 1


class GraphUnderTest:
    """A graph started by the ``launch_graph`` fixtures (a :class:`quad_sitl.launch.run.Runner`
    inside). ``namespace``, ``domain_id``, ``workdir``, ``processes`` (name -> pid), ``exit_codes``
    (None until stopped), ``result`` (the :class:`RunResult` of :meth:`run_to_end`)."""

    def __init__(self, scenario="paper", *, overrides=None, vehicle=None, mode="lockstep",
                 namespace="/quad", duration_s=None, processes=(), replace=None, topics=None,
                 node_params=None, listen_all=True, domain_id=None, start_timeout_s=60.0,
                 **options):
        from quad_sitl import testing
        from quad_sitl.launch.run import Runner, RunOptions

        self._own_domain = domain_id is None
        options.setdefault("keep_messages", True)  # history() and waits read them, realtime too
        self.domain_id = testing.private_domain_id() if domain_id is None else int(domain_id)
        opts = RunOptions(namespace=namespace, mode=mode, duration_s=duration_s,
                          domain_id=self.domain_id, vehicle=vehicle, listen_all=listen_all,
                          node_params=node_params, scenario_overrides=overrides,
                          start_timeout_s=start_timeout_s, **options)
        try:
            self._runner = Runner(scenario, opts)
        except BaseException:
            self._release_domain()
            raise
        r = self._runner
        self.namespace = r.namespace
        self.mode = mode
        self.duration_s = r.duration_s
        specs = list(r.graph.specs)
        for name, proc in (replace or {}).items():
            idx = [i for i, s in enumerate(specs) if s.name == name]
            if not idx:
                raise ValueError(f"replace: no node {name!r} in the graph "
                                 f"({', '.join(s.name for s in specs)})")
            if isinstance(proc, Process) and proc.name != name:
                proc = dataclasses.replace(proc, name=name)
            specs[idx[0]] = proc.spec(specs[idx[0]])
        specs += [p.spec() for p in processes]
        r.graph.specs = specs
        self._topics = {self.topic(k): v for k, v in (topics or {}).items()}
        self.exit_codes: dict | None = None
        self.result = None
        self._shm: dict = {}  # /dev/shm segment -> the process of the graph that mapped it
        self._pids: dict = {}
        self._stopped = False
        self.proc_output = ProcessOutput(self)

    # -- start / stop ------------------------------------------------------------------------
    @property
    def graph(self):
        """The launcher's :class:`quad_sitl.launch.graph.Graph` (``procs``, ``by_name``)."""
        return self._runner.graph

    @property
    def monitor(self):
        """The listener (:class:`quad_sitl.launch.monitor.Monitor`), in this process."""
        return self._runner.monitor

    @property
    def workdir(self) -> Path:
        return Path(self._runner.graph.workdir)

    @property
    def processes(self) -> dict:
        return {p.spec.name: p.pid for p in self.graph.procs}

    def start(self):
        """Start the graph; returns once every contract topic and every topic of ``topics``
        has a matched publisher (ReadyToTest), the listener before the vehicle's first tick."""
        from quad_sitl.launch.run import GraphDied

        r = self._runner
        orig_start = r.graph.start

        def start_graph():  # subscribe to the test's own topics before any process starts
            self._subscribe_many(self._topics)
            out = orig_start()
            self._pids = self.processes
            return out

        r.graph.start = start_graph
        try:
            r.__enter__()
            self._note_shm()
        except GraphDied as exc:
            self._stopped = True
            self.exit_codes = dict(r.graph.exit_codes)
            raise AssertionError(f"graph did not become ready: {exc}\n{self._tails()}") from None
        return self

    def stop(self) -> dict:
        """Stop every process by PID (SIGINT, SIGTERM, SIGKILL) and the listener; returns and
        keeps the exit codes (idempotent)."""
        if not self._stopped:
            self._stopped = True
            self._note_shm()
            self._runner.__exit__(None, None, None)
            self.exit_codes = dict(self._runner.graph.exit_codes)
        return self.exit_codes

    def close(self) -> list[str]:
        """:meth:`stop`, give the domain back; returns the leftovers (:meth:`leftovers`)."""
        self.stop()
        self._release_domain()
        return self.leftovers()

    def _release_domain(self):
        if self._own_domain:
            from quad_sitl import testing

            testing.release_domain_id(self.domain_id)
            self._own_domain = False

    # -- topics ------------------------------------------------------------------------------
    def topic(self, name: str) -> str:
        """The absolute name of a topic (relative names are in the graph's namespace)."""
        from quad_common.ros import interface

        return interface.resolve(self.namespace, name)

    def _subscribe_many(self, topics: Mapping):
        """Subscribe the listener to ``{topic: type string or None}`` (in its spinning thread)."""
        from quad_common.ros import interface

        mon = self.monitor
        todo = {}
        for full, type_str in topics.items():
            if full in mon.subscribed():
                continue
            type_str = type_str or mon.types.get(full) or self._discover_type(full)
            qos = mon.qos.get(full) or interface.TELEMETRY_QOS
            mon.types[full], mon.qos[full] = type_str, qos
            todo[full] = (type_str, qos)
        if not todo:
            return
        done = threading.Event()

        def sub():
            try:
                for full, (type_str, qos) in todo.items():
                    mon._subscribe(full, type_str, qos)
            finally:
                done.set()

        self._runner._calls.put(sub)
        if not done.wait(10.0):
            raise AssertionError(f"could not subscribe to {', '.join(todo)} within 10 s")

    def _discover_type(self, full, timeout=10.0) -> str:
        deadline = time.monotonic() + timeout
        while True:
            types = dict(self.monitor.get_topic_names_and_types())
            if types.get(full):
                return types[full][0]
            if time.monotonic() >= deadline:
                raise AssertionError(
                    f"topic {full}: no publisher within {timeout:g} s, type unknown (give "
                    f"topics={{{full!r}: 'pkg/msg/Type'}})\n{self._tails()}")
            time.sleep(0.05)

    def listen(self, name, type_str=None):
        """Subscribe the listener to any topic (its type discovered when not given). A
        subscription made after the graph started misses what was published before: name the
        topic in the fixture's ``topics=`` to hear it from the first message."""
        self._subscribe_many({self.topic(name): type_str})

    def count(self, name) -> int:
        return int(self.monitor.counts.get(self.topic(name), 0))

    def history(self, name) -> list:
        """Every message received on a topic, decoded: ``[(receive time ns, msg)]`` (any topic:
        a topic the listener was not subscribed to is subscribed now)."""
        full = self.topic(name)
        if full not in self.monitor.subscribed():
            self.listen(full)
        return self.monitor.decoded(full)

    def wait_for_topics(self, names_or_types, count=1, timeout=30.0) -> dict:
        """Wait until each named topic (a name, or a type string such as
        ``"nav_msgs/msg/Odometry"``: every subscribed topic of that type) carried ``count``
        messages; returns ``{topic: messages}``, every message received so far, each decoded
        when read (quad_sitl.launch.monitor.DecodedMessages: a sequence; launch_testing's
        ``WaitForTopics``).
        AssertionError naming each topic that did not, with its count, and the processes'
        last lines."""
        if isinstance(names_or_types, str):
            names_or_types = [names_or_types]
        want = []
        for item in names_or_types:
            if "/msg/" in item and not item.startswith("/"):  # a type
                hits = [t for t, ty in self.monitor.types.items()
                        if ty == item and t in self.monitor.subscribed()]
                if not hits:
                    raise AssertionError(f"no subscribed topic has type {item}")
                want += hits
            else:
                want.append(self.topic(item))
        self._subscribe_many({t: None for t in want if t not in self.monitor.subscribed()})
        deadline = time.monotonic() + timeout
        while True:
            short = {t: self.monitor.counts.get(t, 0) for t in want
                     if self.monitor.counts.get(t, 0) < count}
            dead = self.graph.dead()
            if not short:
                return {t: self.monitor.messages(t) for t in want}
            if dead or time.monotonic() >= deadline:
                lines = "\n".join(f"  {t}: {n} of {count} messages" for t, n in short.items())
                why = (f"process {dead[0][0].spec.name} exited with code {dead[0][1]}" if dead
                       else f"timed out after {timeout:g} s")
                raise AssertionError(f"wait_for_topics: {why}; did not arrive:\n{lines}\n"
                                     f"{self._tails()}")
            time.sleep(0.02)

    # -- time --------------------------------------------------------------------------------
    @property
    def sim_time(self) -> float:
        """The latest /clock the listener heard (s; -1e-9 before the first)."""
        return self.monitor.clock_ns * 1e-9

    def run_until(self, sim_time: float, timeout=120.0) -> float:
        """Wait until the graph's /clock reaches ``sim_time`` (s); returns the sim time heard.
        (The graph runs on: the time returned is at or just after ``sim_time``.)
        AssertionError on timeout or a process's death, naming it."""
        from quad_sitl.launch.run import GraphDied

        target = int(round(sim_time * 1e9))
        try:
            ok = self._runner.wait_until(lambda: self.monitor.clock_ns >= target, timeout)
        except GraphDied as exc:
            raise AssertionError(f"run_until({sim_time:g}): {exc}") from None
        if not ok:
            raise AssertionError(f"run_until({sim_time:g}): sim time {self.sim_time:.3f} s "
                                 f"after {timeout:g} s\n{self._tails()}")
        return self.sim_time

    def wait_until(self, predicate, timeout=30.0, poll_s=0.02) -> bool:
        """Poll ``predicate()`` until it is true (True) or ``timeout`` (s, wall) passes (False).
        AssertionError if a process of the graph dies meanwhile, naming it, with its log."""
        from quad_sitl.launch.run import GraphDied

        try:
            return self._runner.wait_until(predicate, timeout, poll_s)
        except GraphDied as exc:
            raise AssertionError(f"wait_until: {exc}") from None

    def pause_at(self, sim_time: float, timeout=120.0) -> float:
        """Lockstep: fly to exactly ``sim_time`` (s, on the inner grid) and hold there. When it
        returns, the vehicle has published its state at ``sim_time`` and every node has
        answered it, nothing later exists, and the listener has what it heard up to it
        (``history``, ``wait_for_topics`` look at a frozen flight). :meth:`resume` goes on.
        Ask before the flight gets there (the graph flies at a few times real time), or give
        the time at launch: ``node_params={"quad_sim_node": {"pause_at_s": 2.0}}``.
        The vehicle's ``pause_at_s`` parameter (our sim and MuJoCo vehicles; a vehicle of
        yours that lacks it is named in the AssertionError)."""
        if self.mode != "lockstep":
            raise AssertionError("pause_at: lockstep only (a realtime vehicle does not wait)")
        target = int(round(sim_time * 1e9))
        if target <= self.monitor.clock_ns:
            raise AssertionError(f"pause_at({sim_time:g}): sim time is {self.sim_time:.3f} s "
                                 "already")
        self._set_vehicle_param("pause_at_s", float(sim_time), timeout)
        from quad_common.ros import interface
        from quad_common.ros.convert import stamp_or_none
        from quad_sitl.launch import vehicles

        name = f"{self.namespace.rstrip('/')}/{vehicles.VEHICLE_NODE}"
        deadline = time.monotonic() + timeout

        def paused():
            for _, arr in reversed(self.monitor.decoded(interface.DIAGNOSTICS)[-20:]):
                for st in arr.status:
                    if st.name == name:
                        v = {kv.key: kv.value for kv in st.values}
                        return float(v.get("paused_at_s", -1.0))
            return -1.0

        while (held := paused()) < 0:
            dead = self.graph.dead()
            if dead or time.monotonic() > deadline:
                why = (f"process {dead[0][0].spec.name} exited with code {dead[0][1]}" if dead
                       else f"not paused after {timeout:g} s (sim time {self.sim_time:.3f} s)")
                raise AssertionError(f"pause_at({sim_time:g}): {why}\n{self._tails()}")
            time.sleep(0.05)
        if abs(held * 1e9 - target) > 1e3:
            raise AssertionError(
                f"pause_at({sim_time:g}): the vehicle was past it when asked and holds at "
                f"t={held:.3f} s (ask earlier, or give pause_at_s at launch: node_params="
                f"{{'quad_sim_node': {{'pause_at_s': {sim_time:g}}}}})")
        # the listener: every stamped stream it takes has reached the held step
        for topic in (interface.ODOM, interface.WRENCH_CMD, interface.GROUND_TRUTH):
            full = self.topic(topic)
            if full not in self.monitor.subscribed() or (
                    topic == interface.WRENCH_CMD and self._runner.attitude_level):
                continue  # (an attitude-level vehicle's graph has no wrench_cmd)
            while True:
                msgs = self.monitor.msgs.get(full)
                if msgs and (stamp_or_none(msgs[-1][1]) or -1) >= target:
                    break
                if time.monotonic() > deadline:
                    raise AssertionError(f"pause_at({sim_time:g}): the listener has no {full} "
                                         f"stamped {sim_time:g} s")
                time.sleep(0.01)
        return target * 1e-9

    def resume(self, timeout=30.0):
        """Go on after :meth:`pause_at` (the vehicle's ``pause_at_s`` back to -1)."""
        self._set_vehicle_param("pause_at_s", -1.0, timeout)
        self.monitor.clock_wall = time.monotonic()  # the pause is not a stall (watchdog.hung)

    def _set_vehicle_param(self, name, value: float, timeout: float):
        """``ros2 param set <ns>/quad_sim_node NAME VALUE``, from the listener's thread."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        from quad_sitl.launch import vehicles

        srv = f"{self.namespace.rstrip('/')}/{vehicles.VEHICLE_NODE}/set_parameters"
        box = {}
        made = threading.Event()

        def make():
            try:
                box["cli"] = self.monitor.create_client(SetParameters, srv)
            finally:
                made.set()

        self._runner._calls.put(make)
        made.wait(10.0)
        cli = box.get("cli")
        deadline = time.monotonic() + timeout
        try:
            while cli is None or not cli.service_is_ready():
                if time.monotonic() > deadline:
                    raise AssertionError(f"{srv}: no such service within {timeout:g} s (a "
                                         "vehicle without ROS parameters cannot pause)")
                time.sleep(0.05)
            req = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)))])
            self._runner._calls.put(lambda: box.setdefault("future", cli.call_async(req)))
            while not (box.get("future") is not None and box["future"].done()):
                if time.monotonic() > deadline:
                    raise AssertionError(f"{srv}: no answer within {timeout:g} s")
                time.sleep(0.01)
            result = box["future"].result().results[0]
            if not result.successful:
                raise AssertionError(f"{srv}: {name} = {value:g} refused: {result.reason}")
        finally:
            if cli is not None:
                self._runner._calls.put(lambda: self.monitor.destroy_client(cli))

    def run_to_end(self):
        """Fly to the end of the scenario (or a node's death or hang), stop every process, and
        return the :class:`quad_sitl.launch.result.RunResult` (results table, trace, counts);
        ``exit_codes`` is set."""
        self._note_shm()
        res = self._runner._watch()
        self.result = res
        self.stop()
        self.exit_codes = dict(res.exit_codes)
        return res

    def request_stop(self, reason="stopped by the test"):
        """Make a pending :meth:`run_to_end` return at once (exit code 0)."""
        self._runner.request_stop(reason)

    # -- after shutdown ----------------------------------------------------------------------
    def assert_exit_codes(self, allowed=(0,), processes=None):
        """After the graph stopped: every process (or every one of ``processes``) has an exit
        code in ``allowed``. Fails on an empty or partial set (a process without a code, still
        running, or missing), naming each process, its code, its log and its last lines."""
        if self.exit_codes is None:
            raise AssertionError("assert_exit_codes: the graph has not been stopped "
                                 "(call run_to_end() or stop() first)")
        names = list(processes or [p.spec.name for p in self.graph.procs])
        if not names or not self.exit_codes:
            raise AssertionError("assert_exit_codes: no process exit codes (empty set)")
        bad = []
        for n in names:
            code = self.exit_codes.get(n)
            if code is None or code not in allowed:
                what = "no exit code" if code is None else f"exit code {code}"
                try:
                    bad.append(f"{what}:\n{_tail_block(self.graph.by_name(n))}")
                except KeyError:
                    bad.append(f"  {n}: not a process of the graph")
        if bad:
            raise AssertionError(f"assert_exit_codes(allowed={tuple(allowed)}):\n" +
                                 "\n".join(bad))

    def leftovers(self) -> list[str]:
        """What the graph left behind after stopping: processes still alive (by pid, and their
        children), /dev/shm segments it created that nobody maps, a domain lock still held."""
        out = []
        for name, pid in self._pids.items():
            if _alive(pid):
                out.append(f"process {name} (pid {pid}) still running")
        left = {seg: who for seg, who in self._shm.items() if (_SHM / seg).exists()}
        if left:
            mapped = _shm_mapped()
            for seg, who in sorted(left.items()):
                if seg not in mapped:
                    out.append(f"/dev/shm/{seg} (of {who}) left behind")
        if not self._own_domain:
            from quad_sitl import testing

            if testing.domain_held(self.domain_id):
                out.append(f"ROS domain {self.domain_id}: lock still held by this process")
        return out

    def assert_nothing_left(self):
        """:meth:`leftovers` is empty (the fixtures check it at teardown)."""
        left = self.leftovers()
        assert not left, "left behind after shutdown:\n  " + "\n  ".join(left)

    def _note_shm(self):
        """Note the Fast DDS segments each process of the graph maps (checked at the end)."""
        for name, pid in self._pids.items():
            for seg in _shm_mapped([pid]):
                if seg.startswith("fastrtps_") and not seg.startswith("fastrtps_port"):
                    self._shm.setdefault(seg, name)

    def _tails(self) -> str:
        return "\n".join(_tail_block(p) for p in self.graph.procs)


def _alive(pid) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _shm_mapped(pids=None) -> set:
    """Names of the /dev/shm files the processes ``pids`` (default: every process this user can
    see) map. Fast DDS keeps a participant's segments (``fastrtps_<guid>``) mapped while it
    lives and removes them when it ends; its port segments (``fastrtps_port<N>``) stay by
    design, for the next participant on that port."""
    from quad_sitl.launch import shm

    return shm.mapped(pids)


def _factory(request):
    graphs = []

    def make(scenario="paper", **kw):
        g = GraphUnderTest(scenario, **kw)
        graphs.append(g)
        g.start()
        return g

    yield make
    problems = []
    for g in reversed(graphs):
        left = g.close()
        if left:
            problems.append(f"graph in domain {g.domain_id}: " + "; ".join(left))
    if problems:
        pytest.fail("left behind after shutdown:\n  " + "\n  ".join(problems), pytrace=False)


@pytest.fixture
def launch_graph(request):
    """Factory of graphs for one test: ``g = launch_graph(scenario, overrides=, vehicle=,
    mode=, namespace=, duration_s=, processes=[Process], replace={name: Process}, topics=,
    node_params=)``; returns the ready :class:`GraphUnderTest`, stopped and checked for
    leftovers after the test."""
    yield from _factory(request)


@pytest.fixture(scope="module")
def launch_graph_module(request):
    """:func:`launch_graph` for a whole module (one graph shared by its tests)."""
    yield from _factory(request)


@pytest.fixture
def vehicle_check():
    """``vehicle_check(vehicle, scenario="check", mode=..., env=...)``: the conformance check of
    the vehicle-bridge contract (:func:`quad_sitl.testing.check_vehicle`), each call a vehicle
    started alone in a private domain and stopped by PID; returns the report."""
    from quad_sitl import testing

    return testing.check_vehicle


@pytest.fixture
def ros_domain():
    """A private ROS domain id for this test (claimed by a lock, given back after)."""
    from quad_sitl import testing

    d = testing.private_domain_id()
    yield d
    testing.release_domain_id(d)
