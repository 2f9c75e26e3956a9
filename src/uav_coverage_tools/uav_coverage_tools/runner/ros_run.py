"""The ``uav-coverage run --ros`` flow: the ``RosMission`` of the run's options, flown under
the ``--out`` folder's lock, its bag read back into ``summary.json`` and the pictures.

``runner.ros_mission`` owns the processes of one mission; this module turns the typed
options (``runner.ros_options.RosRunOptions``, which the CLI builds) into one (``mission_of``),
runs it with a progress bar (``run_ros_mission``) and writes the outputs. The CLI
(``cli/run_ros.py``) calls ``run_ros_mission`` and nothing else.
"""
from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

from uav_coverage_core.swarm_rules import mission_uav_ids

from .ros_options import RosRunOptions, TeacherOptions
from .ros_mission import (TEACHER_BAGS, TEACHER_POLICY, RosMission, RosMissionError,
                          mission_timeout_s, signals_raise, teacher_deadlines)


def _replace_bag(bag: Path) -> None:
    """--out replaces the bag (or the teacher's bags) an earlier run left there."""
    if bag.is_dir() and ((bag / "metadata.yaml").exists() or any(bag.glob("*.mcap"))
                         or any(bag.glob("*/metadata.yaml")) or any(bag.glob("*/*.mcap"))):
        shutil.rmtree(bag)


def mission_of(opts: RosRunOptions, flown: Path, out: Path,
               ids: tuple[int, ...]) -> RosMission:
    """The ``RosMission`` of ``opts``: policy nodes, or the teacher node for ``--policy llm``
    (backend, model, URL, cache, deadlines), and the MAVLink bridges."""
    extra: dict = {}
    if opts.policy == TEACHER_POLICY:
        t = opts.teacher or TeacherOptions()
        deadline, budget = teacher_deadlines(t.backend, len(ids))
        teacher = {"backend": t.backend, "bag_dir": str(out / TEACHER_BAGS),
                   "decision_budget_s": float(budget)}
        if t.model:
            teacher["model"] = str(t.model)
        if t.base_url:
            teacher["base_url"] = str(t.base_url)
        if t.cache_dir:
            teacher["cache_dir"] = str(Path(t.cache_dir).expanduser().resolve())
        extra = {"teacher_params": teacher, "deadline_s": deadline}
    if opts.intent_deadline_s is not None:   # run --intent-deadline S
        extra["deadline_s"] = float(opts.intent_deadline_s)
        if "teacher_params" in extra:     # every UAV's decision still fits in one round
            budget = round(0.9 * extra["deadline_s"] / max(len(ids), 1), 3)
            extra["teacher_params"]["decision_budget_s"] = float(
                min(extra["teacher_params"]["decision_budget_s"], max(budget, 0.1)))
    if opts.step_period_s is not None:      # run --step-period S
        extra["step_period_s"] = float(opts.step_period_s)
    if opts.mavlink:
        extra.update(mavlink=opts.mavlink, mavlink_params=dict(opts.mavlink_params),
                     bridge_linger_s=float(opts.mavlink_linger_s))
        if opts.wait_for_arrival:
            from .mission import ARRIVAL_TIMEOUT_S
            extra.setdefault("sim_params", {}).update(wait_for_arrival=True,
                                                      arrival_timeout_s=ARRIVAL_TIMEOUT_S)
    if opts.student_model:   # the file run_checks.check_student loaded
        extra["policy_params"] = {"model_path": str(opts.student_model)}
    if opts.chaining:      # run --chaining strict|waves
        extra.setdefault("sim_params", {})["chaining"] = str(opts.chaining)
    if opts.coordination:  # run --coordination onboard|ground
        extra["coordination"] = str(opts.coordination)
    return RosMission(flown, out, policy=opts.policy, uav_ids=ids,
                      record_values=bool(opts.record_values), **extra)


def run_ros_mission(opts: RosRunOptions, wrap=None) -> int:
    """``_fly(opts, wrap)`` holding the ``--out`` folder's lock (``ros_guard.OutLock``): a second
    run into the same folder is refused with one line, exit 2."""
    from .ros_guard import OutLock, OutLockBusy
    try:
        lock = OutLock(Path(opts.out)).acquire()
    except OutLockBusy as e:
        print(f"uav-coverage run --ros: error: {e}", file=sys.stderr)
        return 2
    with lock:
        return _fly(opts, wrap)


def _fly(opts: RosRunOptions, wrap=None) -> int:
    """The ``uav-coverage run --ros`` handler (``wrap(mission, say)``, if given, returns the
    mission to fly instead: the CLI's --hosts netns). Returns the exit status: 0
    when the mission ran (whether or not it reached tau), 1 when it could not run."""
    from .mission import report_line, teacher_line
    from uav_coverage_core.scenario.loader import save_scenario
    from uav_coverage_core.workspace import WorkspaceError
    from .headless import write_outputs
    from .ros_summary import summary_from_bag

    scenario = opts.scenario
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    for old_bag in (out / "bag", out / TEACHER_BAGS):
        _replace_bag(old_bag)
    flown = save_scenario(scenario, out / "scenario.yaml")
    ids = mission_uav_ids(scenario)
    mission = mission_of(opts, Path(flown).resolve(), out.resolve(), tuple(ids))
    bar = None
    if not opts.quiet:
        from tqdm import tqdm

        bar = tqdm(total=scenario.max_steps, unit="step", desc=f"ros {opts.policy} "
                   f"{scenario.name}", file=sys.stderr, dynamic_ncols=True)

    def progress(st: dict) -> None:
        if bar is not None:
            bar.update(int(st["step"]) - bar.n)
            bar.set_postfix(coverage=f"{st['coverage']:.3f}", alive=len(st["alive"]),
                            missing=len(st["missing"]), refresh=False)

    def say(text: str) -> None:
        (bar.write if bar is not None else print)(text, file=sys.stderr)

    if wrap is not None:      # the CLI's --hosts netns: the mission across namespaces
        mission = wrap(mission, say)
    t0 = time.monotonic()
    try:
        with signals_raise(), mission:
            mission.start()
            if bar is not None:
                bar.set_postfix_str(f"domain {mission.domain.id}: starting nodes")
            arrival = mission.sim_params.get("arrival_timeout_s", 0.0)
            mission.wait_done(mission_timeout_s(scenario.max_steps, mission.deadline_s,
                                                mission.max_retries, mission.step_period_s,
                                                arrival_timeout_s=arrival), progress)
            time.sleep(0.5)   # the recorder takes the final state and status
            wall_s = time.monotonic() - t0
            mission.linger_bridges(say)
    except (RosMissionError, WorkspaceError) as e:
        print(f"uav-coverage run --ros: error: {e}", file=sys.stderr)
        return 1
    finally:
        if bar is not None:
            bar.close()
    from .ros_recorder import merge_parts
    recorder = merge_parts(mission)        # parts of a restarted recorder -> one bag
    try:
        data = summary_from_bag(mission.bag_dir, scenario, opts.policy, wall_s=wall_s)
    except ValueError as e:        # a bag with no state to read (one line, not a traceback)
        from .ros_onboard import summary_from_drones
        data = summary_from_drones(mission, scenario, opts.policy, wall_s)   # onboard only
        if data is None:
            print(f"uav-coverage run --ros: error: {e} (logs: {out / 'logs'})", file=sys.stderr)
            return 1
        data.setdefault("warnings", []).append(f"{e}: summary from the drones' replicas")
    else:
        data = _drones_if_ground_fell_behind(mission, scenario, opts.policy, wall_s, data)
    from .ros_summary import add_flight
    tracks = add_flight(data, mission.flight_path)   # the world followed the vehicles
    if recorder is not None:
        recorder["lost_steps"] = data["ros"]["state_gaps"]
        data["ros"]["recorder"] = recorder
        data.setdefault("warnings", []).append(
            f"the recorder was restarted {len(recorder['restarts'])} time(s); the states of "
            f"steps {recorder['lost_steps']} were not recorded (their moves are not audited)")
    data["ros"] = {"domain_id": mission.domain.id, "bag": str(mission.bag_dir),
                   "logs": str(out / "logs"), **data.get("ros", {})}
    data["ros"].update(getattr(mission, "report", dict)())   # --hosts: namespaces, faults
    data["ros"]["coordination"] = mission.coordination
    if mission.coordination == "onboard":
        from .ros_onboard import onboard_report
        data["ros"]["onboard"] = onboard_report(mission)
    from .ros_guard import deadline_warning
    late = deadline_warning(data, mission.deadline_s)
    data["ros"]["intent_deadline_s"] = float(mission.deadline_s)
    if late:
        data.setdefault("warnings", []).append(late)
        print(f"warning: {late}", file=sys.stderr)
    if mission.bridges:
        data["ros"]["mavlink"] = {str(u): next(a[12:] for a in argv if a.startswith(
            "connection:=")) for u, argv in mission.bridges}
    if mission.teacher_params is not None:
        data["teacher"] = _teacher_costs(mission.teacher_bag_dir)
    if opts.student_model:
        data["model"] = opts.student_model       # every policy node loaded this file
    paths = write_outputs(data, out, flown=tracks)
    print(report_line(data))
    if data.get("flight"):
        from .ros_summary import flight_line
        print(flight_line(data["flight"]))
    if data.get("teacher"):
        print(teacher_line(data["teacher"]))
    print(f"bag: {mission.bag_dir}")
    if mission.teacher_params is not None:
        print(f"teacher bag: {mission.teacher_bag_dir}")
    print("outputs: " + ", ".join(str(p) for p in paths.values()))
    return 0


def _drones_if_ground_fell_behind(mission, scenario, policy: str, wall_s: float,
                                  data: dict) -> dict:
    """Onboard coordination: the drones' replicas are the mission, the ground's bag only what
    the observer saw. When the bag stops short of the drones' end (the ground killed, or
    fallen behind and resynced, leaving steps out) or holds other moves, the summary is the
    drones' (``summary_from_drones``), with a warning; else the bag's."""
    from .ros_onboard import summary_from_drones

    drones = summary_from_drones(mission, scenario, policy, wall_s)
    if drones is None:
        return data
    same = (drones["trajectories"] == data.get("trajectories")
            and drones["steps_run"] == data.get("steps_run"))
    if same:
        return data
    drones.setdefault("warnings", []).append(
        f"the ground's bag holds steps 0-{data.get('steps_run')} and differs from the drones' "
        f"mission (to step {drones['steps_run']}): the summary is the drones' replicas'")
    drones["ros"] = {**data.get("ros", {}), **drones.get("ros", {})}
    return drones


def _teacher_costs(bag_dir: Path) -> dict:
    """The teacher node's sums (``teacher_costs`` of its bag's custom data); {} if unread."""
    from uav_coverage_core.bags.reader import read_mission
    try:
        return json.loads(read_mission(bag_dir).custom_data.get("teacher_costs", "{}"))
    except (OSError, ValueError) as e:
        print(f"warning: no teacher costs in {bag_dir}: {e}", file=sys.stderr)
        return {}
