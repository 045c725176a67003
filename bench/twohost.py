"""Two "hosts" on one machine: the realtime graph split across two network namespaces.

:class:`TwoHosts` makes two network namespaces joined by a veth pair (10.x.y.1 and .2/24), with
optional random packet loss each way (an iptables ``statistic`` rule on each side's INPUT, since
netem is not in every kernel); :func:`fly_split` runs ``quad-sitl run --mode realtime --nodes
vehicle`` in one and ``--nodes controllers`` in the other and returns both sides' realtime
results (quad_sitl.launch.realtime_stats) with the veth packet counters. A test and benchmark
harness, not part of the launcher.

Inside the namespaces DDS discovery is ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` with the peer's
address in ``ROS_STATIC_PEERS``, and Fast DDS loads ``config/fastdds_udp.xml`` (UDPv4 only): a
netns does not isolate /dev/shm, so with the default transports the two sides would talk through
shared memory and never use the link. The packet counters of the veth show that they do not.

Needs root (CAP_NET_ADMIN), ``ip`` (iproute2) and ``iptables`` (either backend; this machine
uses iptables-nft); :func:`unavailable` says why not. Used by test/test_netns.py and
bench/two_hosts.py (the README's figures).
"""

from __future__ import annotations

import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FASTDDS_PROFILE = ROOT / "config" / "fastdds_udp.xml"
#: how much longer the vehicle side's run lasts than the controllers' (fly_split)
VEHICLE_EXTRA_S = 3.0


def default_heartbeat_profile(path) -> Path:
    """A copy of :data:`FASTDDS_PROFILE` without its heartbeat setting (Fast DDS's default
    3 s heartbeat), to measure what reliable QoS costs with the DDS defaults (bench)."""
    text = re.sub(r"\s*<times>.*?</times>", "", FASTDDS_PROFILE.read_text(), flags=re.S)
    path = Path(path)
    path.write_text(text)
    return path


def _run(*cmd, check=True, ns=None):
    full = (["ip", "netns", "exec", ns] if ns else []) + [str(c) for c in cmd]
    return subprocess.run(full, check=check, capture_output=True, text=True, timeout=20)


def unavailable() -> str | None:
    """Why two namespaces with packet loss cannot be made here (None: they can)."""
    if os.geteuid() != 0:
        return "needs root (creating network namespaces needs CAP_NET_ADMIN)"
    for tool in ("ip", "iptables"):
        if shutil.which(tool) is None:
            return f"'{tool}' is not installed (apt-get install -y " \
                   f"{'iproute2' if tool == 'ip' else 'iptables'})"
    name = f"qprobe{os.getpid()}"
    try:
        _run("ip", "netns", "add", name)
    except (subprocess.CalledProcessError, OSError) as exc:
        return f"cannot create a network namespace: {_err(exc)}"
    try:
        _run("iptables", "-A", "INPUT", "-m", "statistic", "--mode", "random",
             "--probability", "0.02", "-j", "DROP", ns=name)
    except (subprocess.CalledProcessError, OSError) as exc:
        return f"iptables 'statistic' match does not work in a network namespace: {_err(exc)}"
    finally:
        _run("ip", "netns", "del", name, check=False)
    return None


def _err(exc):
    return (getattr(exc, "stderr", None) or str(exc)).strip().splitlines()[-1:] or [str(exc)]


@dataclass
class TwoHosts:
    """Namespaces ``<tag>v`` (vehicle, 10.a.b.1) and ``<tag>c`` (controllers, 10.a.b.2) joined
    by a veth pair; a context manager that deletes both (and so the veth) however it ends."""

    loss: float = 0.0  #: probability of dropping each packet, on each side's INPUT
    tag: str = field(default_factory=lambda: f"q{os.getpid() % 100000}x{random.randrange(1000)}")

    def __post_init__(self):
        r = random.SystemRandom()
        self.subnet = f"10.{r.randrange(200, 250)}.{r.randrange(1, 254)}"
        self.ns = {"vehicle": f"{self.tag}v", "controllers": f"{self.tag}c"}
        self.dev = {"vehicle": f"{self.tag}a", "controllers": f"{self.tag}b"}
        self.addr = {"vehicle": f"{self.subnet}.1", "controllers": f"{self.subnet}.2"}
        self._made = []

    def __enter__(self):
        try:
            self._setup()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()

    def _setup(self):
        for side in ("vehicle", "controllers"):
            _run("ip", "netns", "add", self.ns[side])
            self._made.append(self.ns[side])
        a, b = self.dev["vehicle"], self.dev["controllers"]
        _run("ip", "link", "add", a, "type", "veth", "peer", "name", b)
        for side in ("vehicle", "controllers"):
            ns, dev = self.ns[side], self.dev[side]
            _run("ip", "link", "set", dev, "netns", ns)
            _run("ip", "-n", ns, "addr", "add", f"{self.addr[side]}/24", "dev", dev)
            _run("ip", "-n", ns, "link", "set", "lo", "up")
            _run("ip", "-n", ns, "link", "set", dev, "up")
            # DDS discovery multicast (239.255.0.1) goes out through the veth
            _run("ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", dev)
        self.set_loss(self.loss)

    def close(self):
        for ns in reversed(self._made):  # the veth ends go with their namespaces
            _run("ip", "netns", "del", ns, check=False)
        self._made = []

    def set_loss(self, p: float):
        """Drop each packet arriving on either veth end with probability ``p`` (0: none)."""
        self.loss = float(p)
        for side in ("vehicle", "controllers"):
            ns = self.ns[side]
            _run("iptables", "-F", "INPUT", ns=ns)
            if p > 0:
                _run("iptables", "-A", "INPUT", "-i", self.dev[side], "-m", "statistic",
                     "--mode", "random", "--probability", f"{p:.6f}", "-j", "DROP", ns=ns)

    def counters(self) -> dict:
        """Per side: the veth's rx/tx packets and the packets the loss rule dropped."""
        out = {}
        for side in ("vehicle", "controllers"):
            ns, dev = self.ns[side], self.dev[side]
            st = json.loads(_run("ip", "-n", ns, "-s", "-j", "link", "show", "dev", dev).stdout)
            s64 = st[0]["stats64"]
            dropped = 0
            rules = _run("iptables", "-L", "INPUT", "-v", "-n", "-x", ns=ns).stdout
            for line in rules.splitlines():
                parts = line.split()
                if len(parts) > 2 and parts[2] == "DROP":
                    dropped += int(parts[0])
            out[side] = {"rx_packets": int(s64["rx"]["packets"]),
                         "tx_packets": int(s64["tx"]["packets"]), "dropped_by_rule": dropped}
        return out

    def env(self, side: str, domain_id: int, extra: dict | None = None,
            profile=FASTDDS_PROFILE) -> dict:
        """The environment of a process on ``side``: discovery to the peer, UDP-only Fast DDS."""
        peer = self.addr["controllers" if side == "vehicle" else "vehicle"]
        env = dict(os.environ)
        env.update({"ROS_DOMAIN_ID": str(domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
                    "ROS_STATIC_PEERS": peer,
                    "FASTRTPS_DEFAULT_PROFILES_FILE": str(profile or ""),
                    "FASTDDS_DEFAULT_PROFILES_FILE": str(profile or ""),
                    "PYTHONPATH": str(ROOT) + (os.pathsep + env["PYTHONPATH"]
                                               if env.get("PYTHONPATH") else "")})
        env.update(extra or {})
        if not profile:  # Fast DDS's defaults (shared memory between the two sides, if it can)
            for k in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"):
                env.pop(k, None)
        return env

    def prefix(self, side: str) -> list:
        return ["ip", "netns", "exec", self.ns[side]]


@dataclass
class SplitResult:
    vehicle: dict  #: realtime results of the vehicle side (its listener: wrench_cmd arrivals)
    controllers: dict  #: of the controller side (its listener: odom arrivals, tracking)
    counters_before: dict
    counters_after: dict
    exit_codes: dict
    workdir: str

    def packets(self, side: str, key: str) -> int:
        return self.counters_after[side][key] - self.counters_before[side][key]


def fly_split(hosts: TwoHosts, domain_id: int, scenario="paper", duration_s=15.0,
              workdir=None, env=None, timeout_s=None, profile=FASTDDS_PROFILE) -> SplitResult:
    """Vehicle in one namespace, controllers in the other, ``duration_s`` of realtime flight.
    Each side's run counts its duration from when it hears the other's topics (about the same
    moment); the vehicle side's lasts ``VEHICLE_EXTRA_S`` longer, so that it still listens when
    the controllers stop, and both end on their own (SIGINT, SIGTERM, SIGKILL after
    ``timeout_s``).
    ``env``: extra environment for both sides (``QUAD_REALTIME_QOS=reliable``, say);
    ``profile``: the Fast DDS XML profile both sides load."""
    work = Path(workdir or tempfile.mkdtemp(prefix="quad-twohost-"))
    work.mkdir(parents=True, exist_ok=True)
    timeout_s = timeout_s or duration_s + 90.0
    procs = {}
    before = hosts.counters()
    try:
        for side, dur in (("vehicle", duration_s + VEHICLE_EXTRA_S),
                          ("controllers", duration_s)):
            cmd = hosts.prefix(side) + [
                sys.executable, "-m", "quad_sitl.cli", "run", scenario, "--mode", "realtime",
                "--nodes", side, "--duration", f"{dur:g}", "--domain-id", str(domain_id),
                "--quiet", "--json", str(work / f"{side}.json"),
                "--workdir", str(work / side)]
            log = open(work / f"{side}.out", "wb")  # noqa: SIM115 - closed below
            procs[side] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                            env=hosts.env(side, domain_id, env, profile),
                                            stdin=subprocess.DEVNULL), log)
        deadline = time.monotonic() + timeout_s
        ctl, veh = procs["controllers"][0], procs["vehicle"][0]
        while ctl.poll() is None and veh.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        after = hosts.counters()  # the flight: until the controllers (or anything) stopped
        while veh.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
    finally:
        codes = {}
        for side in ("controllers", "vehicle"):
            if side in procs:
                codes[side] = _stop(procs[side][0])
                procs[side][1].close()
    results = {}
    for side in ("vehicle", "controllers"):
        path = work / f"{side}.json"
        if not path.exists():
            tail = (work / f"{side}.out").read_text(errors="replace").splitlines()[-15:]
            raise RuntimeError(f"{side} side wrote no results (exit {codes.get(side)}):\n"
                               + "\n".join(tail))
        results[side] = json.loads(path.read_text())
    return SplitResult(results["vehicle"], results["controllers"], before, after, codes,
                       str(work))

def figures(r: SplitResult) -> dict:
    """The figures of one flight (bench/two_hosts.py prints them, test/test_netns.py asserts
    on them); ``None`` where a side did not report."""
    diag_v = r.vehicle["diagnostics"]
    diag_c = r.controllers["diagnostics"]
    sim = next((d for n, d in {**diag_c, **diag_v}.items() if n.endswith("quad_sim_node")), {})
    adrc = next((d for n, d in {**diag_v, **diag_c}.items()
                 if n.endswith("adrc_attitude_node")), {})
    tr = r.controllers.get("tracking") or {}
    skipped = sim.get("skipped_ticks", 0)
    return {
        # stalls of the machine's scheduling, not of the network: the vehicle's own (largest gap
        # between its timer ticks: no odometry is sent meanwhile) and the controller host's (the
        # ADRC's largest gap between setpoints from the ASMC beside it, minus their 10 ms period)
        "local_stall_ms": max(sim.get("max_tick_gap_ms") or 0.0,
                              (adrc.get("setpoint_max_gap_ms") or 0.0) - 10.0),
        "odom_gap_ms": r.controllers["streams"]["odom"].get("max_gap_ms"),
        "wrench_gap_ms": r.vehicle["streams"]["wrench_cmd"].get("max_gap_ms"),
        "adrc_odom_gap_ms": adrc.get("odom_max_gap_ms"),
        "sim_wrench_gap_ms": sim.get("wrench_cmd_max_gap_ms"),
        "odom_loss_rate": adrc.get("odom_loss_rate"),
        "wrench_loss_rate": sim.get("wrench_cmd_loss_rate"),
        "skipped_ticks": skipped,
        "dropped": {s: r.packets(s, "dropped_by_rule") for s in ("vehicle", "controllers")},
        "rx_packets": {s: r.packets(s, "rx_packets") for s in ("vehicle", "controllers")},
        "max_error_m": tr.get("max_error_m"), "rms_error_m": tr.get("rms_error_m"),
        "flight_s": tr.get("window_s"), "exit_codes": r.exit_codes,
    }


def _stop(p: subprocess.Popen) -> int | None:
    """SIGINT (the run's own clean stop: results and JSON are written), then SIGTERM, SIGKILL."""
    for sig, wait in ((signal.SIGINT, 20.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        if p.poll() is not None:
            break
        try:
            p.send_signal(sig)
        except ProcessLookupError:
            break
        try:
            p.wait(wait)
        except subprocess.TimeoutExpired:
            pass
    return p.poll()
