"""Network namespaces for one run: ``ground`` and one per UAV, each with its own address on
one subnet, joined only through the radio medium (``medium``: a TAP per namespace).

Names are unique per run (``uavc-<run>-<host>``, TAPs ``uct<run><i>``), so parallel runs never
collide; a registry file per run in ``/run/uav_coverage_hosts`` (pid and names) lets a later
run remove what a run killed with SIGKILL left behind (``sweep_stale``). ``Hosts.down`` removes
everything: it stops the medium (its TAPs go with it) and deletes the namespaces. Inside a
namespace there is ``lo`` and the radio ``radio0`` (``SUBNET.<i+1>/24``, the multicast route
224.0.0.0/4 for DDS discovery, IPv6 off); no other route, so nothing outside is reachable.
"""
from __future__ import annotations

import json
import os
import secrets
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

from ..runner.ros_processes import RosMissionError
from .link import Link
from .medium import MediumClient

PREFIX = "uavc-"
TAP_PREFIX = "uct"
RADIO = "radio0"
SUBNET = "10.77.0"
REGISTRY = Path("/run/uav_coverage_hosts")
READY_TIMEOUT_S = 10.0


class HostsError(RosMissionError):
    """The namespaces or the medium cannot be made; the message says why (one line). A
    RosMissionError, so ``run --ros`` reports it as one line and exits 1."""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    p = subprocess.run(["ip", *args], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise HostsError(f"`ip {' '.join(args)}` failed: {p.stderr.strip() or p.returncode}")
    return p


def namespaces_unavailable() -> Optional[str]:
    """None when this process can make network namespaces and TAPs, else one line saying why."""
    if shutil.which("ip") is None:
        return "the `ip` command (iproute2) is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root (run as root, e.g. with sudo)"
    if not os.access("/dev/net/tun", os.R_OK | os.W_OK):
        return "/dev/net/tun is missing or not usable (TAP devices cannot be made)"
    probe = f"{PREFIX}probe-{os.getpid()}"
    p = _ip("netns", "add", probe, check=False)
    if p.returncode != 0:
        return f"cannot make a network namespace here: {p.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return None


def list_namespaces() -> list[str]:
    p = _ip("netns", "list", check=False)
    return [line.split()[0] for line in p.stdout.splitlines() if line.strip()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def sweep_stale() -> list[str]:
    """Delete the namespaces of runs whose process is gone (SIGKILL, power loss); their names."""
    removed = []
    if not REGISTRY.is_dir():
        return removed
    for f in REGISTRY.glob("*.json"):
        try:
            data = json.loads(f.read_text())
        except (OSError, ValueError):
            continue
        if _alive(int(data.get("pid", 0))):
            continue
        for ns in data.get("namespaces", []):
            if _ip("netns", "del", ns, check=False).returncode == 0:
                removed.append(ns)
        f.unlink(missing_ok=True)
    return removed


class Hosts:
    """The namespaces of one run (``hosts``: ``ground``, ``uav0``, ...) and their medium."""

    def __init__(self, hosts: list[str], link: Link = Link(), workdir: Optional[Path] = None,
                 seed: int = 0, python: str = sys.executable, env: Optional[dict] = None):
        if len(hosts) > 250:
            raise HostsError(f"{len(hosts)} hosts: at most 250 on one subnet")
        self.hosts = list(hosts)
        self.link = link
        self.run = secrets.token_hex(3)
        self.workdir = Path(workdir or tempfile.mkdtemp(prefix="uavc-hosts-"))
        self.seed, self.python, self.env = seed, python, env
        self.ns = {h: f"{PREFIX}{self.run}-{h}" for h in self.hosts}
        self.taps = {h: f"{TAP_PREFIX}{self.run}{i}" for i, h in enumerate(self.hosts)}
        self.addr = {h: f"{SUBNET}.{i + 1}" for i, h in enumerate(self.hosts)}
        self.medium = None          # a runner.ros_processes.NodeProcess
        self.made: list[str] = []   # namespaces made so far
        self.control = self.workdir / "medium.sock"
        self.inodes: dict[str, int] = {}   # namespace -> inode of its /run/netns file

    # --------------------------------------------------------------------- up
    def up(self) -> "Hosts":
        """Start the medium (its TAPs), make the namespaces, move a TAP into each."""
        why = namespaces_unavailable()
        if why:
            raise HostsError(why)
        sweep_stale()
        self.workdir.mkdir(parents=True, exist_ok=True)
        self._register()
        try:
            self._start_medium()
            for h in self.hosts:
                self._make(h)
            (self.workdir / "hosts.json").write_text(json.dumps(self.manifest(), indent=1))
        except BaseException:
            self.down()
            raise
        return self

    def _register(self) -> None:
        REGISTRY.mkdir(parents=True, exist_ok=True)
        (REGISTRY / f"{self.run}.json").write_text(json.dumps(
            {"pid": os.getpid(), "namespaces": list(self.ns.values()),
             "workdir": str(self.workdir)}))

    def _start_medium(self) -> None:
        from ..runner.ros_processes import NodeProcess

        ready = self.workdir / "medium.ready"
        ready.unlink(missing_ok=True)
        spec = {"ports": [{"name": h, "tap": self.taps[h]} for h in self.hosts],
                "link": self.link.to_dict(), "control": str(self.control),
                "ready": str(ready), "seed": self.seed}
        spec_path = self.workdir / "medium.json"
        spec_path.write_text(json.dumps(spec, indent=1))
        cmd = [self.python, "-m", "uav_coverage_tools.hosts.medium", str(spec_path)]
        env = dict(self.env or os.environ)
        env.setdefault("PYTHONPATH", os.pathsep.join(p for p in sys.path if p))
        self.medium = NodeProcess("medium", cmd, self.workdir / "medium.log").start(env)
        end = time.monotonic() + READY_TIMEOUT_S
        while not ready.exists():
            if not self.medium.running:
                raise HostsError(f"the radio medium exited at start: {self.medium.tail(3)}")
            if time.monotonic() > end:
                raise HostsError(f"the radio medium was not ready in {READY_TIMEOUT_S:g} s: "
                                 f"{self.medium.tail(3)}")
            time.sleep(0.02)

    def _make(self, h: str) -> None:
        ns, tap = self.ns[h], self.taps[h]
        _ip("netns", "add", ns)
        self.made.append(ns)
        self.inodes[ns] = os.stat(f"/run/netns/{ns}").st_ino
        _ip("link", "set", tap, "netns", ns)
        _ip("-n", ns, "link", "set", tap, "name", RADIO)
        _ip("-n", ns, "addr", "add", f"{self.addr[h]}/24", "dev", RADIO)
        _ip("-n", ns, "link", "set", "lo", "up")
        _ip("-n", ns, "link", "set", RADIO, "up")
        _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", RADIO)
        subprocess.run(["ip", "netns", "exec", ns, "sysctl", "-q", "-w",
                        "net.ipv6.conf.all.disable_ipv6=1"], capture_output=True)

    # ------------------------------------------------------------------- use
    def prefix(self, host: str) -> list[str]:
        """What to put before a command to run it in ``host``'s namespace."""
        return ["ip", "netns", "exec", self.ns[host]]

    def client(self) -> MediumClient:
        return MediumClient(self.control)

    def partition(self, *hosts: str) -> None:
        self.client().call(cmd="partition", ports=list(hosts))

    def heal(self, *hosts: str) -> None:
        self.client().call(cmd="heal", ports=list(hosts))

    def set_link(self, link: Link, host: str = "*") -> None:
        self.client().call(cmd="set", port=host, link=link.to_dict())

    def rx_bytes(self, hosts=None) -> dict[str, int]:
        """Bytes received by each host's radio (its interface counter, read in its namespace)."""
        out = {}
        for h in hosts or self.hosts:
            p = subprocess.run([*self.prefix(h), "cat",
                                f"/sys/class/net/{RADIO}/statistics/rx_bytes"],
                               capture_output=True, text=True)
            out[h] = int(p.stdout.strip()) if p.returncode == 0 and p.stdout.strip() else -1
        return out

    @property
    def medium_alive(self) -> bool:
        return self.medium is not None and self.medium.running

    # ------------------------------------------------------------------- down
    def down(self) -> None:
        """Stop the medium (its TAPs go), delete every namespace made; idempotent."""
        from ..runner.ros_processes import stop_processes

        if self.medium is not None:
            stop_processes([self.medium], grace_s=2.0, term_s=1.0)
        for ns in list(self.made):
            _ip("netns", "del", ns, check=False)
            self.made.remove(ns)
        for tap in self.taps.values():       # only if the medium never moved them
            if Path(f"/sys/class/net/{tap}").exists():
                _ip("link", "del", tap, check=False)
        self.control.unlink(missing_ok=True)
        (REGISTRY / f"{self.run}.json").unlink(missing_ok=True)

    def manifest(self) -> dict:
        """What this run made (``hosts.json`` in the work folder; ``leftovers`` reads it)."""
        return {"run": self.run, "namespaces": dict(self.ns), "taps": dict(self.taps),
                "addresses": dict(self.addr), "inodes": dict(self.inodes),
                "medium_pid": self.medium.popen.pid if self.medium else None}

    def leftovers(self) -> list[str]:
        """What of this run still exists; [] after ``down``."""
        return leftovers(self.manifest())


def processes_in(inodes) -> list[int]:
    """The pids of the processes whose network namespace is one of ``inodes``."""
    want = {f"net:[{i}]" for i in inodes}
    pids = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if os.readlink(f"/proc/{pid}/ns/net") in want:
                pids.append(int(pid))
        except OSError:
            continue
    return pids


def leftovers(manifest: dict) -> list[str]:
    """What of a run (its ``manifest``) still exists: namespaces, TAPs, the medium, processes
    in its namespaces."""
    names = set(manifest["namespaces"].values())
    left = [f"namespace {n}" for n in list_namespaces() if n in names]
    left += [f"TAP {t}" for t in manifest["taps"].values() if Path(f"/sys/class/net/{t}").exists()]
    pid = manifest.get("medium_pid")
    try:
        if pid and b"hosts.medium" in Path(f"/proc/{pid}/cmdline").read_bytes():
            left.append(f"medium pid {pid}")
    except OSError:
        pass
    left += [f"process {p} in a run namespace" for p in processes_in(manifest["inodes"].values())]
    return left
