"""``uav-coverage run --ros``: fly a mission through the ROS 2 nodes, as separate processes.

ROS-free itself (no rclpy): it starts, exactly as ``ros2 run`` would,
``<install>/lib/<pkg>/<exe> --ros-args [-r __ns:=/uavN] --params-file <share>/uav_coverage_bringup/params/
<file>.yaml -p name:=value ...`` for the recorder, one policy node per UAV (the scenario's and
those its events add, all up front: a node whose UAV is not flying yet waits idle) or, with
``--policy llm``, ONE teacher node (``llm_teacher_node teacher_node``) deciding for every UAV
and recording its own bag into ``teacher_bags/``, with ``--mavlink`` one MAVLink bridge per
UAV (``uav_mavlink_bridge bridge_node``, ``runner.mavlink_args``), and the simulator, each in
a process group of its own. It waits for the mission to end, stops every process (SIGINT to
the group, SIGTERM after ``grace_s``, SIGKILL last; also on Ctrl-C or SIGTERM of the runner,
and each child gets SIGTERM should the runner die), then reads the bag back and writes
``summary.json``, ``coverage.png`` and ``paths.png`` (``runner.ros_summary``).

ROS domain: ``ROS_DOMAIN_ID`` from the environment when the user set one; otherwise a free id
of 100..200 in a random order, held for the mission by a lock file in
``$TMPDIR/uav_coverage_domains/``, so two runs on one machine never share a domain.
``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to LOCALHOST (DDS traffic stays on this machine).

Processes and domains: ``runner.ros_processes``.
Progress: the simulator rewrites a small JSON status file every step (its ``status_file``
parameter); the runner polls it (step, C(t), done) for the progress line and the end.
Files in ``--out``: ``bag/`` (rosbag2, MCAP), ``logs/<node>.log``, ``scenario.yaml`` (the
scenario flown, overrides applied), ``status.json`` (``flight.json`` when the world follows
the vehicles), and the three outputs; with ``--policy
llm`` also ``teacher_bags/`` (the teacher node's bag: intents with every candidate's value and
reason, ``teacher_traces.jsonl``; its costs in summary.json's ``teacher`` section).

``--policy llm`` deadlines: ``teacher_deadlines``. With ``--mavlink`` the simulator does not
wait for the vehicles: the bridges stay up ``bridge_linger_s`` after the mission, for the
vehicles to fly the cells still queued; with ``--wait-for-arrival`` too it does (its
``wait_for_arrival``: a round lasts until every vehicle has reached its cell) and the world
follows the vehicles (its ``follow_vehicles``, ``world.flown``; figures in ``flight.json``).
"""
from __future__ import annotations

import json
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from uav_coverage_core.planners.waves import STRICT, rule_for
from .ros_onboard import OnboardMission
from uav_coverage_core import swarm_rules
from uav_coverage_core.swarm_rules import DEADLINE_RANGE_S, SIM_DEADLINE_S

# re-exported: callers (tests, the teacher and MAVLink runs) import these from here
from .ros_processes import (DOMAIN_IDS, LOCK_DIR, Domain, NodeProcess,  # noqa: F401
                            RosMissionError, node_command, pick_domain, ros_value, signals_raise,
                            stop_processes)

TEACHER_POLICY = "llm"
EXPERT_DEADLINE_S = 1.0        # [s] the simulator's round deadline, built-in expert teacher
NETWORK_DECISION_S = 60.0      # [s] per UAV and round, gemini / openai teachers
SIM_MAX_DEADLINE_S = DEADLINE_RANGE_S[1]   # [s] the top of sim_node's intent_deadline_s range
TEACHER_BAGS = "teacher_bags"


def teacher_deadlines(backend: str, n_uavs: int) -> tuple[float, float]:
    """``(simulator round deadline, teacher decision budget)`` [s] for ``n_uavs`` UAVs taught
    by one teacher node with ``backend``: ``EXPERT_DEADLINE_S`` for the built-in expert;
    ``NETWORK_DECISION_S`` per UAV for gemini/openai, capped at the simulator's largest
    ``SIM_MAX_DEADLINE_S``, with the budget of one UAV's decision (all tries) cut so that
    every UAV's decision fits in one round."""
    n = max(int(n_uavs), 1)
    if backend == "expert":
        return EXPERT_DEADLINE_S, EXPERT_DEADLINE_S
    deadline = min(NETWORK_DECISION_S * n, SIM_MAX_DEADLINE_S)
    return deadline, min(NETWORK_DECISION_S, round(0.9 * deadline / n, 3))


@dataclass
class RosMission(OnboardMission):
    """The processes of one mission over ROS. Use as a context manager (stops everything)."""

    scenario_path: Path
    out_dir: Path
    policy: str = "greedy"
    uav_ids: tuple[int, ...] = ()          # policy nodes to start up front
    deadline_s: float = SIM_DEADLINE_S     # the simulator's intent deadline [s]
    chain_wait_s: Optional[float] = None   # the policy nodes' wait [s]; None: half deadline_s
    max_retries: int = 2
    step_period_s: float = 0.0
    linger_s: float = -1.0
    record: bool = True
    record_values: bool = False            # policy nodes publish /swarm/intent_values (training)
    sim_params: dict = field(default_factory=dict)
    policy_params: dict = field(default_factory=dict)
    teacher_params: Optional[dict] = None  # set: one teacher node instead of the policy nodes
    mavlink: Optional[str] = None          # set: one MAVLink bridge per UAV on this connection
    mavlink_params: dict = field(default_factory=dict)   # more parameters for every bridge
    bridge_linger_s: float = 0.0           # [s] bridges kept up after the mission
    bridges: list = field(default_factory=list)   # [(uav_id, argv)], made by start()
    grace_s: float = 5.0
    env: Optional[dict] = None
    domain: Optional[Domain] = None
    procs: dict[str, NodeProcess] = field(default_factory=dict)
    killed: set = field(default_factory=set)   # nodes stopped on purpose (``kill``)
    warned: set = field(default_factory=set)
    recorder_restarts: list = field(default_factory=list)   # ``ros_recorder``: [{step, ...}]
    logs_cleared: bool = False             # ``clear_logs`` ran for this run
    coordination: str = "ground"           # onboard: the drones apply the rounds (consensus)
    warned_t: dict = field(default_factory=dict)   # monotonic [s] a condition was first seen

    @property
    def bag_dir(self) -> Path:
        return self.out_dir / "bag"

    @property
    def teacher_bag_dir(self) -> Path:
        return self.out_dir / TEACHER_BAGS

    @property
    def status_path(self) -> Path:
        return self.out_dir / "status.json"

    @property
    def flight_path(self) -> Path:
        """The simulator's ``flight_file`` when the world follows the vehicles."""
        return self.out_dir / "flight.json"

    def follow_params(self) -> dict:
        """With bridges and ``wait_for_arrival``: the world follows the vehicles (the cell
        edge [m] the bridges fly), unless the caller set ``follow_vehicles`` itself."""
        if not (self.mavlink and self.sim_params.get("wait_for_arrival")):
            return {}
        return {"follow_vehicles": True, "flight_file": str(self.flight_path),
                "cell_size_m": float(self.mavlink_params.get("cell_size_m", 5.0))}

    def child_env(self) -> dict:
        from uav_coverage_core.workspace import workspace_env

        env = workspace_env()
        env["ROS_DOMAIN_ID"] = str(self.domain.id)
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
        env["PYTHONUNBUFFERED"] = "1"
        return env

    def __enter__(self) -> "RosMission":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def clear_logs(self) -> None:
        """Remove the logs an earlier run left in ``--out/logs``, once a run (the folder's
        lock keeps other runs out): a subclass that starts a process before ``start`` (the
        netns discovery server) clears them first, so its log is kept."""
        if not self.logs_cleared:
            for old in (self.out_dir / "logs").glob("*.log"):
                old.unlink()
            self.logs_cleared = True

    def start(self) -> "RosMission":
        """Start recorder, policy nodes (or the teacher), bridges, then the simulator."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        if self.domain is None:
            self.domain = pick_domain()
        if self.env is None:
            self.env = self.child_env()
        self.status_path.unlink(missing_ok=True)
        for uid in self.uav_ids:
            self.drone_status_path(uid).unlink(missing_ok=True)
        self.flight_path.unlink(missing_ok=True)
        self.clear_logs()
        if self.mavlink == "sim":                    # --mavlink sim: our vehicle model per UAV
            from .mavlink_args import start_sim_vehicles
            start_sim_vehicles(self)
        if self.mavlink:
            self.bridges = self.bridge_commands()   # a bad --mavlink fails before any node
        if self.record:
            if self.bag_dir.exists():
                raise RosMissionError(f"{self.bag_dir} exists already: give a new --out folder "
                                      "or remove it (a bag is never overwritten)")
            self._start("recorder", "uav_coverage_sim", "recorder_node",
                        params={"bag_path": str(self.bag_dir)})
        if self.teacher_params is not None:
            self.start_teacher()
            # the teacher subscribes /swarm/state to decide, and once more to record
            n_subs, n_pubs = 1 + (1 if self.teacher_params.get("bag_dir") else 0), 1
        else:
            for uid in self.uav_ids:
                self.start_policy(uid)
            # 0: one per UAV flying at step 0; onboard no drone subscribes the ground's state
            n_subs = 0 if self.coordination == "onboard" else len(self.uav_ids)
            n_pubs = 0
        for uid, argv in self.bridges:
            self._start_cmd(f"bridge{uid}", argv)
        n_subs += len(self.bridges) + (1 if self.record else 0)
        self.sim_waits = (n_subs, n_pubs)
        self.start_sim()
        return self

    def start_sim(self) -> NodeProcess:
        """(Re)start the simulator (onboard: the ground observer) with the run's parameters."""
        n_subs, n_pubs = self.sim_waits
        sim = {**self.chain_params(), "coordination": self.coordination,
               "scenario": str(self.scenario_path), "intent_deadline_s": float(self.deadline_s),
               "max_retries": int(self.max_retries), "step_period_s": float(self.step_period_s),
               "linger_s": float(self.linger_s), "status_file": str(self.status_path),
               "wait_for_subscribers": n_subs, "wait_for_publishers": n_pubs,
               **self.follow_params(), **self.sim_params}
        self.killed.discard("sim")
        return self._start("sim", "uav_coverage_sim", "sim_node", params=sim)

    def _start(self, name: str, pkg: str, exe: str, namespace: str = "",
               params: Optional[dict] = None) -> NodeProcess:
        return self._start_cmd(name, node_command(pkg, exe, env=self.env, namespace=namespace,
                                                  params=params))

    def _start_cmd(self, name: str, cmd: list[str]) -> NodeProcess:
        if name in self.procs and self.procs[name].running:
            raise RosMissionError(f"node {name} is running already")
        proc = NodeProcess(name, cmd, self.out_dir / "logs" / f"{name}.log").start(self.env)
        self.procs[name] = proc
        return proc

    def bridge_commands(self) -> list[tuple[int, list[str]]]:
        """``[(uav_id, argv)]`` of the MAVLink bridges (``mavlink_args.bridge_commands``)."""
        from .mavlink_args import MavlinkArgsError, bridge_commands

        try:
            return bridge_commands(self.mavlink, self.uav_ids, self.mavlink_params, env=self.env)
        except MavlinkArgsError as e:
            raise RosMissionError(str(e)) from None

    def linger_bridges(self, say=None) -> None:
        """After the mission: keep the MAVLink bridges up ``bridge_linger_s`` [s] (or until
        they all exit) so the vehicles fly the cells still queued; Ctrl-C ends it early."""
        live = [self.procs[f"bridge{u}"] for u, _ in self.bridges]
        if not live or self.bridge_linger_s <= 0:
            return
        if say:
            say(f"mission over: the {len(live)} MAVLink bridge(s) stay up "
                f"{self.bridge_linger_s:g} s for the vehicles to fly their last cells "
                "(Ctrl-C stops them now)")
        end = time.monotonic() + self.bridge_linger_s
        try:
            while time.monotonic() < end and any(p.running for p in live):
                time.sleep(0.1)
        except KeyboardInterrupt:
            pass

    def start_teacher(self) -> NodeProcess:
        """The one teacher node, deciding for every UAV (``teacher_params``: backend, ...)."""
        wait = (self.chain_wait_s if self.chain_wait_s is not None
                else swarm_rules.chain_wait_s(self.deadline_s))
        params = {"intent_deadline_s": float(wait), "min_separation": self.min_separation(),
                  **(self.teacher_params or {})}
        self.killed.discard("teacher")
        return self._start("teacher", "llm_teacher_node", "teacher_node", params=params)

    def min_separation(self) -> float:
        """[cells] the separation rule the simulator applies (its ``min_separation`` or the
        scenario's), for the deciders to plan with."""
        sep = float(self.sim_params.get("min_separation", -1.0))
        if sep < 0:
            from uav_coverage_core.scenario.loader import load_scenario
            try:
                sep = float(load_scenario(self.scenario_path).min_separation)
            except (OSError, ValueError):
                return -1.0       # the simulator reports the bad file
        return sep

    def chain_params(self) -> dict:
        """The simulator's chaining and wave rule: decision waves with the narrowest reach
        rule the deciders need (planners.waves), unless ``sim_params`` names them."""
        rule = rule_for([self.policy if self.teacher_params is None else "llm"])
        out = {"chaining": "strict" if rule == STRICT else "waves", "wave_rule": rule}
        out.update({k: self.sim_params[k] for k in out if k in self.sim_params})
        return out

    def start_policy(self, uid: int) -> NodeProcess:
        """(Re)start the policy node of UAV ``uid`` in namespace ``/uav<uid>``."""
        wait = (self.chain_wait_s if self.chain_wait_s is not None
                else swarm_rules.chain_wait_s(self.deadline_s))
        # its intents must reach every policy node, the simulator and the recorder first
        hearers = len(set(self.uav_ids) | {int(uid)}) + 1 + (1 if self.record else 0)
        params = {"uav_id": int(uid), "backend": self.policy, "intent_deadline_s": float(wait),
                  "wait_for_subscribers": hearers, "publish_values": bool(self.record_values),
                  "min_separation": self.min_separation(),
                  # every node shares this host's cores: no work ahead of the UAV whose turn
                  # it is (policy_node's prepare_while_waiting)
                  "prepare_while_waiting": False, **self.onboard_params(uid),
                  **self.policy_params}
        self.killed.discard(f"uav{uid}")
        return self._start(f"uav{uid}", "uav_policy_node", "policy_node",
                           namespace=f"/uav{uid}", params=params)

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        """Send ``sig`` to node ``name``'s group and reap it."""
        p = self.procs[name]
        self.killed.add(name)
        p.signal(sig)
        if p.popen is not None:
            p.popen.wait(timeout=10)

    def status(self) -> Optional[dict]:
        """The simulator's latest status (None before its first step)."""
        try:
            status = json.loads(self.status_path.read_text())
        except (OSError, ValueError):
            status = None
        if self.coordination == "onboard":   # the drones lead; the ground may lag or be gone
            statuses = self.read_drone_statuses()
            drones = self.drones_status(statuses)
            if drones is not None and (status is None or "sim" in self.killed
                                       or drones["step"] > status["step"]):
                status = {**(status or {}), **drones, "done": self._ground_caught_up(
                    drones, status, statuses)}
        return status

    def check_nodes(self, status: Optional[dict]) -> None:
        """RosMissionError when the simulator, the recorder, the teacher or a policy node
        exited (a bad parameter, a backend that cannot load, a crash), unless it was stopped
        on purpose (``kill``): a policy node is required, as the launch file's
        ``on_exit=Shutdown()`` makes it under ``ros2 launch``; the error stops the mission
        (the context manager stops the simulator and every other node). A MAVLink bridge
        that died before the first round was over (a bad connection) is fatal too; one lost
        later only gets a warning: the simulator flies on without its vehicle."""
        for name, p in self.procs.items():
            if name in self.killed or p.popen is None or p.popen.poll() is None:
                continue
            rc = p.popen.returncode
            if name == "sim" and rc == 0:
                continue
            if name == "recorder" and self.record:   # telemetry: fly on, record anew
                from .ros_recorder import restart_recorder
                restart_recorder(self, rc, status)
                continue
            # a bridge's status 2 is a refusal (its vehicle's failsafe would do nothing): fatal
            lossy = name.startswith("bridge") and rc != 2
            if lossy and status is not None and status.get("step", 0) > 0:
                if name not in self.warned:
                    self.warned.add(name)
                    print(f"warning: node {name} exited with status {rc} at step "
                          f"{status['step']}; the mission goes on without it (log: {p.log})",
                          file=sys.stderr)
                continue
            raise RosMissionError(f"node {name} exited with status {rc} (log: {p.log}):\n"
                                  f"{p.tail()}")

    def wait_until(self, predicate, timeout_s: float, what: str, progress=None) -> dict:
        """Poll the status until ``predicate(status)``; RosMissionError after ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while True:
            st = self.status()
            if st is not None:
                if progress is not None:
                    progress(st)
                if predicate(st):
                    return st
            self.check_nodes(st)
            if time.monotonic() > end:
                raise RosMissionError(f"no {what} within {timeout_s:g} s (last status: {st}); "
                                      f"simulator log:\n{self.procs['sim'].tail()}")
            time.sleep(0.05)

    def wait_done(self, timeout_s: float, progress=None) -> dict:
        return self.wait_until(lambda s: s.get("done"), timeout_s, "end of mission", progress)

    def stop(self) -> None:
        """Stop the nodes, the recorder last (it gets the final messages), free the domain.
        A second Ctrl-C while stopping is ignored, so the stop always completes."""
        import threading

        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            nodes = [p for n, p in self.procs.items() if n != "recorder"]
            stop_processes(nodes, self.grace_s)
            if "recorder" in self.procs:
                stop_processes([self.procs["recorder"]], self.grace_s)
        finally:
            if self.domain is not None:
                self.domain.release()
            if main:
                signal.signal(signal.SIGINT, old)


def mission_timeout_s(max_steps: int, deadline_s: float, max_retries: int,
                      step_period_s: float, start_s: float = 60.0,
                      arrival_timeout_s: float = 0.0) -> float:
    """An upper bound [s] on a mission's wall time: every round at its longest (with the
    simulator's ``wait_for_arrival``: at least its ``arrival_timeout_s`` [s])."""
    rounds = max(deadline_s * (1 + max_retries), step_period_s, arrival_timeout_s)
    return start_s + max_steps * (rounds + 0.2)
