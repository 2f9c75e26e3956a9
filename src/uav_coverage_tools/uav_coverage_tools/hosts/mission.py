"""A ROS mission over network namespaces: the ``RosMission`` of ``runner.ros_mission``, with
every node started in its host's namespace (``ip netns exec NS <the ros2 run command>``): the
simulator, the recorder and, with ``discovery_server``, a Fast DDS discovery server in
``ground``; each UAV's policy node (and MAVLink bridge) in ``uavN``. The hosts reach each other
only through the radio medium (``netns.Hosts``).

DDS there: ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (simple discovery over multicast on the
radio; LOCALHOST would keep every host alone), ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` (Fast DDS
would otherwise take shared memory between processes of one machine and skip the radio), and
with ``discovery_server`` ``ROS_DISCOVERY_SERVER=<ground>:11811``; with ``dds`` ``radio`` (or
``auto`` on a lossy link or with a partition fault) the profile of ``hosts.dds``: fast
heartbeats, so a lost frame is resent within a round (they cost bytes: see that module).

Faults (``faults.FaultScript``) run from the status polls; a dead medium stops the mission
with an error; ``stop`` also takes the namespaces down.
"""
from __future__ import annotations

import dataclasses
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from ..runner.ros_mission import RosMission
from ..runner.ros_processes import NodeProcess, RosMissionError, stop_processes
from .faults import FaultScript
from .link import Link
from .netns import Hosts

DISCOVERY_PORT = 11811
STATE_TIMEOUT_S = 3.0     # [s] the policy nodes' watchdog (their state_timeout_s)
GROUND = "ground"


def host_of(node: str) -> str:
    """The host a node runs on: ``uavN`` / ``bridgeN`` on ``uavN``, the rest on the ground."""
    for prefix in ("uav", "bridge"):
        if node.startswith(prefix) and node[len(prefix):].isdigit():
            return f"uav{node[len(prefix):]}"
    return GROUND


@dataclass
class NetnsMission(RosMission):
    link: Link = field(default_factory=Link)
    discovery_server: bool = False
    dds: str = "auto"                # radio | defaults | auto (``hosts.dds.wants_profile``)
    dds_profile: Optional[Path] = None
    dds_heartbeats: bool = False     # the profile has the radio heartbeats (``hosts.dds``)
    faults: list = field(default_factory=list)      # [faults.Fault]
    say: object = None
    hosts: Optional[Hosts] = None
    script: Optional[FaultScript] = None
    server: Optional[NodeProcess] = None
    started_t: float = 0.0
    first_state_t: Optional[float] = None   # monotonic [s] when the first status came
    capture: tuple = ()              # hosts whose radio frames are counted (``frame_count``)
    captures: dict = field(default_factory=dict)   # host -> NodeProcess of its counter

    def host_names(self) -> list[str]:
        return [GROUND] + [f"uav{u}" for u in self.uav_ids]

    def child_env(self) -> dict:
        return self.netns_env(super().child_env())

    def netns_env(self, env: dict) -> dict:
        """``env`` with the DDS settings of the namespaces (see the module's text)."""
        env = dict(env)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
        env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
        env.pop("ROS_STATIC_PEERS", None)
        if self.dds_profile is not None and not env.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
            env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(self.dds_profile)
        if self.discovery_server:
            env["ROS_DISCOVERY_SERVER"] = f"{self.hosts.addr[GROUND]}:{DISCOVERY_PORT}"
        else:
            env.pop("ROS_DISCOVERY_SERVER", None)
        return env

    def start(self) -> "NetnsMission":
        self.started_t = time.monotonic()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        from uav_coverage_core.workspace import workspace_env

        base = workspace_env()
        self.hosts = Hosts(self.host_names(), self.link, workdir=self.out_dir / "hosts",
                           env=base)
        self.hosts.up()
        for h in self.capture:         # before any node: their endpoint announcements too
            self._start_capture(h)
        from .dds import heartbeats, wants_profile, write_profile
        if wants_profile(self.dds, self.link, self.faults):
            self.dds_heartbeats = heartbeats(self.dds, self.link, self.faults)
            self.dds_profile = write_profile(self.hosts.workdir, self.link, self.dds_heartbeats)
        say = self.say or (lambda text: print(text, file=sys.stderr))
        self.script = FaultScript(list(self.faults), say=say)
        if self.domain is None:
            from ..runner.ros_processes import pick_domain
            self.domain = pick_domain()
        self.env = self.child_env() if self.env is None else self.netns_env(self.env)
        if self.discovery_server:
            self.clear_logs()          # before the server's log is opened, not after
            self._start_server()
        return super().start()

    def frames_path(self, host: str) -> Path:
        return self.out_dir / "hosts" / f"frames_{host}.json"

    def frames(self, host: str) -> dict:
        """The latest totals of ``host``'s frame counter (``hosts.frame_count``)."""
        from .frame_count import read_counts
        return read_counts(self.frames_path(host))

    def _start_capture(self, host: str) -> None:
        from .netns import RADIO
        cmd = [*self.hosts.prefix(host), sys.executable, "-m",
               "uav_coverage_tools.hosts.frame_count", "--iface", RADIO,
               "--out", str(self.frames_path(host))]
        self.captures[host] = NodeProcess(f"frames_{host}", cmd, self.out_dir / "logs"
                                          / f"frames_{host}.log").start(dict(os.environ))

    def _start_server(self) -> None:
        exe = Path(self.env.get("VIRTUAL_ENV", sys.prefix)) / "bin" / "fast-discovery-server"
        if not exe.exists():
            import shutil
            found = shutil.which("fast-discovery-server", path=self.env.get("PATH"))
            if not found:
                raise RosMissionError("--discovery-server needs `fast-discovery-server` "
                                      "(the Fast DDS wheels ship it in .venv/bin)")
            exe = Path(found)
        cmd = [*self.hosts.prefix(GROUND), str(exe), "-i", "0", "-l", self.hosts.addr[GROUND],
               "-p", str(DISCOVERY_PORT)]
        server_env = {k: v for k, v in self.env.items() if k != "ROS_DISCOVERY_SERVER"}
        self.server = NodeProcess("discovery_server", cmd,
                                  self.out_dir / "logs" / "discovery_server.log").start(server_env)
        time.sleep(0.3)
        if not self.server.running:
            raise RosMissionError(f"the discovery server exited at start: {self.server.tail(5)}")

    def _start_cmd(self, name: str, cmd: list[str]) -> NodeProcess:
        prefix = self.hosts.prefix(host_of(name))
        if name == "recorder" and self.discovery_server:
            # a discovery-server client only learns of the topics it matches; the recorder
            # looks for every /uavN/rejection, so it asks the server for all (super client)
            prefix += ["env", "ROS_SUPER_CLIENT=TRUE"]
        return super()._start_cmd(name, [*prefix, *cmd])

    def start_policy(self, uid: int) -> NodeProcess:
        self.policy_params.setdefault("state_timeout_s", STATE_TIMEOUT_S)
        return super().start_policy(uid)

    # ----------------------------------------------------------------- running
    def check_nodes(self, status: Optional[dict]) -> None:
        if self.hosts is not None and self.hosts.medium is not None and not self.hosts.medium_alive:
            raise RosMissionError(f"the radio medium exited (status "
                                  f"{self.hosts.medium.popen.returncode}); stopping the mission "
                                  f"(log: {self.hosts.medium.log})")
        if self.server is not None and not self.server.running:
            raise RosMissionError(f"the discovery server exited: {self.server.tail(5)}")
        if status is not None and self.first_state_t is None:
            self.first_state_t = time.monotonic()
        if self.script is not None:
            self.script.poll(status, self)
        super().check_nodes(status)

    def wait_done(self, timeout_s: float, progress=None) -> dict:
        """Until the mission is done, or (``kill-sim``) the policy nodes' watchdog had time to
        speak after the simulator was killed: then the last status (not done)."""
        def over(s: dict) -> bool:
            t = self.script.sim_killed_t if self.script else None
            if self.coordination == "onboard":   # the drones fly on without the ground
                t = None
            return bool(s.get("done")) or (t is not None
                                           and time.monotonic() - t > STATE_TIMEOUT_S + 2.0)
        return self.wait_until(over, timeout_s, "end of mission", progress)

    @property
    def sim_killed(self) -> bool:
        return self.script is not None and self.script.sim_killed_t is not None

    def report(self) -> dict:
        """What summary.json's ``ros.hosts`` holds: namespaces, addresses, link, faults."""
        h = self.hosts
        return {"hosts": {"namespaces": dict(h.ns) if h else {},
                          "addresses": dict(h.addr) if h else {},
                          "link": self.link.to_dict(), "discovery_server": self.discovery_server,
                          "dds_profile": str(self.env.get("FASTRTPS_DEFAULT_PROFILES_FILE", "")
                                             if self.env else ""),
                          "faults": list(self.script.log) if self.script else [],
                          "sim_killed": self.sim_killed}}

    def stop(self) -> None:
        """Stop the nodes (``RosMission.stop``), the discovery server, then the medium and the
        namespaces; the namespaces go even if stopping a node fails."""
        try:
            super().stop()
        finally:
            try:
                procs = [p for p in [self.server, *self.captures.values()] if p is not None]
                if procs:
                    stop_processes(procs, grace_s=1.0, term_s=1.0)
            finally:
                if self.hosts is not None:
                    self.hosts.down()


def on_hosts(mission: RosMission, link: Link, discovery_server: bool = False,
             faults=(), say=None, dds: str = "auto") -> NetnsMission:
    """``mission`` (not started) as a NetnsMission with the same settings."""
    fields = {f.name: getattr(mission, f.name) for f in dataclasses.fields(RosMission)}
    return NetnsMission(**fields, link=link, discovery_server=discovery_server,
                        faults=list(faults), say=say, dds=dds)

