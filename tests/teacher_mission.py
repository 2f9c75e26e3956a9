"""The teacher node's missions as the tests fly them: a ROS domain held by a lock file, the
simulator and teacher node processes of one test (started as ``ros2 run`` would), a mission
flown to its end, and the check that a bag holds every step with every candidate's value."""
from __future__ import annotations

import contextlib
import json
import os
import signal
import time
from pathlib import Path

import pytest

SCENARIO = """\
name: {name}
seed: 5
grid: {{width: {w}, height: {h}}}
threshold: {tau}
max_steps: 150
uavs:
{uavs}"""


def scenario_file(folder: Path, name="teach", w=12, h=10, tau=0.95,
                  uavs=((0, 1, (0, 0)), (1, 2, (11, 9)), (2, 1, (6, 5)))) -> Path:
    lines = "".join(f"  - {{id: {i}, radius: {r}, start: [{s[0]}, {s[1]}]}}\n"
                    for i, r, s in uavs)
    path = folder / f"{name}.yaml"
    path.write_text(SCENARIO.format(name=name, w=w, h=h, tau=tau, uavs=lines))
    return path



DOMAINS = range(170, 180)


@contextlib.contextmanager
def ros_domain():
    """A domain id of 170..179 held by a lock file (the mission runner's ``pick_domain``)."""
    from uav_coverage_tools.runner.ros_processes import RosMissionError, pick_domain

    try:
        domain = pick_domain({}, ids=DOMAINS)
    except RosMissionError:
        pytest.skip("every ROS domain 170..179 is in use")
    try:
        yield domain.id
    finally:
        domain.release()


class Mission:
    """The simulator and teacher node processes of one test, all stopped at the end."""

    def __init__(self, folder: Path, domain: int, extra_env: dict | None = None):
        from uav_coverage_core.workspace import WorkspaceError, workspace_env

        try:
            env = workspace_env()
        except WorkspaceError as e:     # a broken install fails, it is never skipped
            pytest.fail(f"no built workspace: {e} (run make setup)")
        env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0", **(extra_env or {}))
        for k in ("GEMINI_API_KEY", "GOOGLE_API_KEY"):
            if k not in (extra_env or {}):
                env.pop(k, None)
        self.env, self.folder, self.procs = env, folder, []
        self.status_path = folder / "status.json"

    def start(self, name, pkg, exe, params):
        from uav_coverage_tools.runner.ros_mission import NodeProcess, node_command

        proc = NodeProcess(name, node_command(pkg, exe, env=self.env, params=params),
                           self.folder / f"{name}.log").start(self.env)
        self.procs.append(proc)
        return proc

    def teacher(self, name, **params):
        proc = self.start(name, "llm_teacher_node", "teacher_node", params)
        wait_for(lambda: "; ready" in proc.log.read_text() or not proc.running, 30, name)
        assert proc.running, proc.tail()
        return proc

    def sim(self, scenario, **params):
        # One teacher publishes for every UAV; wait_for_publishers is honoured by simulators
        # that have it, the others start after start_timeout_s.
        p = {"scenario": str(scenario), "status_file": str(self.status_path),
             "wait_for_subscribers": 1, "wait_for_publishers": 1, "start_timeout_s": 5.0,
             "linger_s": 0.5, **params}
        return self.start("sim", "uav_coverage_sim", "sim_node", p)

    def status(self):
        try:
            return json.loads(self.status_path.read_text())
        except (OSError, ValueError):
            return None

    def stop(self):
        from uav_coverage_tools.runner.ros_mission import stop_processes
        stop_processes(self.procs, grace_s=5.0)


def wait_for(predicate, timeout_s, what):
    end = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f"no {what} within {timeout_s} s")
        time.sleep(0.05)


def fly_taught(m: "Mission", scenario, teacher_params: dict, timeout_s: float = 60,
               **sim_params):
    """One teacher node, then the simulator on ``scenario``; the mission flown to its end,
    the teacher stopped by SIGTERM (its bag closed), every process of ``m`` stopped. Returns
    the teacher's process (its log stays)."""
    try:
        teacher = m.teacher("teacher", **teacher_params)
        sim = m.sim(scenario, **sim_params)
        assert sim.popen.wait(timeout=timeout_s) == 0, sim.tail()
        assert stop(teacher, signal.SIGTERM) == 0
    finally:
        m.stop()
    return teacher


def stop(proc, sig=signal.SIGINT, timeout_s=10):
    os.killpg(proc.popen.pid, sig)
    return proc.popen.wait(timeout=timeout_s)


def check_steps(rec, uavs: int, source: str, partial_ends: bool = False):
    """Every deciding step holds its state and one first intent per UAV with the value and
    reason of every candidate. ``partial_ends``: a bag cut by a kill, or started mid-mission
    (it records the states that came while the node was starting, which nobody decided on:
    the simulator reports those UAVs missing), holds fewer intents at its ends."""
    deciding = [s for s in rec.steps if s.snapshot.agents]
    if partial_ends:
        by_step = {s.step: s for s in rec.steps}
        while deciding and not deciding[0].intents:
            after = by_step.get(deciding.pop(0).step + 1)   # its round's status
            assert after is None or list(after.status.missing) == list(range(uavs))
        assert len(deciding) >= 3
    # ends: the first step, and the last two (the executor may take the next state before
    # the intents that came just before it, and the cut may fall between them)
    ends = (0, len(deciding) - 2, len(deciding) - 1) if partial_ends else ()
    for k, s in enumerate(deciding):
        first = [i for i in s.intents if i.attempt == 0]
        ids = sorted(i.uav_id for i in first)
        if k in ends:
            assert len(set(ids)) == len(ids) and set(ids) <= set(range(uavs)), s.step
        else:
            assert ids == list(range(uavs)), s.step
        cells = [a.cell for a in s.snapshot.agents]
        assert len(set(cells)) == len(cells)
        for i in first:
            v = i.values
            if k in ends and not v.cells:
                continue   # a cut bag may lose the values copy (/swarm/intent_values) at its ends
            assert v.cells == tuple(s.snapshot.actions(i.uav_id)) and i.cell in v.cells
            assert all(0 <= x <= 100 for x in v.scores) and all(v.reasons)
            assert i.source.startswith(source)
