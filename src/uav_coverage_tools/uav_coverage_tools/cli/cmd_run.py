"""``uav-coverage run``: fly one mission (headless by default, on ROS 2 with ``--ros``) and
write summary.json, coverage.png and paths.png."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uav_coverage_core.planners.registry import planner_names
from uav_coverage_core.world.order import ORDER_CHOICES
from ..runner.mission import (ARRIVAL_TIMEOUT_S, MissionInputError,  # noqa: F401 (re-exported)
                              load_mission_scenario, report_line, teacher_line)
from .hosts_args import HOSTS_HELP, add_host_arguments, check_host_arguments
from uav_coverage_core.swarm_rules import mission_uav_ids
from .arg_types import _deadline, _non_negative, _positive, _seconds, _step_period
from .arg_types import out_dir as _out_dir
from .errors import CliError

HELP = "fly one mission and write summary.json, coverage.png and paths.png"

DESCRIPTION = """\
Fly one coverage mission with a policy until the coverage reaches the scenario's threshold tau,
max_steps pass or no UAV is left, then write into --out:
  summary.json  steps to tau (null if not reached), coverage C(t) per step, violations
                (must all be 0), the area lower bound, trajectories, timings
  coverage.png  C(t) with the tau line and failure/join markers
  paths.png     the grid, obstacles, covered cells and every UAV's path

Headless runs decide on exactly the data a ROS policy node receives, so --ros flies the same
mission through the ROS 2 nodes.

examples:
  uav-coverage run --scenario scenarios/example.yaml --policy greedy --out runs/greedy
  uav-coverage run --scenario scenarios/example.yaml --policy random --seed 3 --out runs/r3
  uav-coverage run --scenario scenarios/example.yaml --policy expert --out runs/expert
  uav-coverage run --scenario scenarios/example.yaml --policy llm --llm-backend expert --out runs/t
  GEMINI_API_KEY=... uav-coverage run --scenario scenarios/example.yaml --policy llm \
      --llm-backend gemini --llm-cache ~/.cache/uav-teacher --out runs/gemini
  uav-coverage run --ros --scenario scenarios/example.yaml --policy llm --llm-backend expert \
      --out runs/ros-teacher
  uav-coverage run --ros --scenario scenarios/example.yaml --policy greedy \
      --mavlink udpout:127.0.0.1:14550 --mavlink-param autopilot=px4 --out runs/sitl
  uav-coverage run --ros --scenario scenarios/demo.yaml --policy greedy --mavlink sim \
      --wait-for-arrival --out runs/flight

--policy llm flies a mission taught live: every UAV's moves are scored by the teacher
(--llm-backend gemini: Google's API, key in GEMINI_API_KEY or GOOGLE_API_KEY; openai: any
OpenAI-compatible server at --llm-base-url; expert: the built-in expert answering the same
prompts, no network). Besides the outputs above it writes bag/ (the mission as a rosbag2 bag:
states, intents with every candidate's value and reason, status), teacher_traces.jsonl (one
line per decision: tries, errors, tokens, dollars, seconds) and a "teacher" section of
summary.json with the mission's sums. --policy expert runs the built-in expert directly.
With --ros, one teacher node decides for every UAV in the policy nodes' place and records
its own bag into teacher_bags/ (bag/ holds the whole mission as the recorder saw it).

--mavlink (with --ros) also flies every UAV through a MAVLink autopilot (ArduPilot GUIDED or
PX4 OFFBOARD, e.g. SITL): one uav_mavlink_bridge bridge_node per UAV, started next to the
policy nodes; the grid's place on Earth, the autopilot and the altitude come from the
bridge's config/bridge.yaml, or --mavlink-param NAME=VALUE. The simulator does not wait for
the vehicles unless --wait-for-arrival is given: then every round lasts until each vehicle
has reached its cell. --mavlink sim starts the project's own vehicle model (vehicle_sim,
ArduPilot-like by default) for every UAV on 127.0.0.1, so the whole loop runs with no
hardware; --mavlink-param sim_speed=5 (sim_accel, sim_wind=N,E, sim_gust, sim_gps_noise,
sim_drop) sets the vehicles.
"""

DESCRIPTION += "\n" + HOSTS_HELP

LLM_POLICY = "llm"
MAVLINK_LINGER_S = 10


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True, metavar="FILE",
                        help="scenario YAML file (grid, obstacles, UAVs, events, threshold)")
    parser.add_argument("--policy", default="greedy",
                        choices=sorted(set(planner_names()) | {LLM_POLICY}),
                        help="who decides the moves (default: %(default)s); llm: the live "
                             "teacher (see --llm-backend)")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output folder, created if missing; existing files are replaced")
    parser.add_argument("--seed", type=_non_negative, metavar="N",
                        help="seed for UAV starts, dynamic obstacles and seeded policies; "
                             "overrides the scenario's seed")
    parser.add_argument("--max-steps", type=_positive, metavar="N",
                        help="stop after N steps if tau is not reached; overrides the "
                             "scenario's max_steps")
    parser.add_argument("--ros", action="store_true",
                        help="fly on ROS 2 (simulator and policy nodes) instead of headless")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--model", metavar="FILE", default=None,
                        help="--policy student: the .onnx student to fly (default "
                             "$UAV_COVERAGE_STUDENT_MODEL, else models/student.onnx), e.g. "
                             "models/student_paper_features.onnx; summary.json names it")
    parser.add_argument("--intent-deadline", type=_deadline, default=None, metavar="S",
                        help="--ros: seconds a round waits for the UAVs' intents before the "
                             "late ones stay (the simulator's intent_deadline_s, 0.01..60; "
                             "default 1, or the teacher's for --policy llm); summary.json "
                             "warns when rounds ran into it")
    parser.add_argument("--step-period", type=_step_period, default=None, metavar="S",
                        help="--ros: least seconds between two states (the simulator's "
                             "step_period_s, 0..60; default 0: as fast as the rounds go), to "
                             "watch a mission in RViz or Foxglove as it flies")
    from uav_coverage_core.teacher.factory import TEACHER_BACKENDS

    parser.add_argument("--record-values", action="store_true",
                        help="with --ros: the policy nodes also publish every candidate's value "
                             "(/swarm/intent_values) so the bag can train a student; off, the "
                             "drones' intents carry only their cell (less radio)")
    parser.add_argument("--decision-order", choices=ORDER_CHOICES, default=None,
                        help="who decides first each step (overrides the scenario's "
                             "decision_order): id, ascending ids (the default); waves, UAVs "
                             "coloured so that those that interact decide in different "
                             "waves (fewer sequential radio hops a round over --ros)")
    parser.add_argument("--chaining", choices=("strict", "waves"), default=None,
                        help="--ros: strict, every UAV waits for the intents of all before "
                             "it; waves (the default but for --policy llm), only for those "
                             "whose claims can change its decision: the same moves")
    parser.add_argument("--coordination", choices=("ground", "onboard"), default=None,
                        help="--ros: ground (the default), the simulator node runs every "
                             "round; onboard, every policy node keeps a replica of the world "
                             "and applies the rounds itself, the ground node only observes "
                             "(docs/onboard.md)")
    llm = parser.add_argument_group("the live teacher (--policy llm)")
    llm.add_argument("--llm-backend", choices=TEACHER_BACKENDS, default=None,
                     help="who teaches: gemini (default), openai (an OpenAI-compatible "
                          "server) or expert (built in, no network)")
    llm.add_argument("--llm-model", metavar="NAME", default=None,
                     help="model name (gemini: default gemini-2.5-flash; openai: required, "
                          "the name the server serves)")
    llm.add_argument("--llm-base-url", metavar="URL", default=None,
                     help="server URL (gemini: default Google's or $GOOGLE_GEMINI_BASE_URL; "
                          "openai: e.g. http://localhost:8000/v1 or $OPENAI_BASE_URL)")
    llm.add_argument("--llm-cache", metavar="DIR", default=None,
                     help="answer identical prompts from this on-disk cache (a rerun costs "
                          "nothing)")
    mav = parser.add_argument_group("real autopilots over MAVLink (--ros --mavlink)")
    mav.add_argument("--mavlink", metavar="CONNECTION", default=None,
                     help="fly the UAVs through MAVLink autopilots too, one bridge_node per UAV: "
                          "KIND:HOST:PORT gives UAV i PORT + i (udpout:127.0.0.1:14550: UAV 0 "
                          "on 14550, UAV 1 on 14551; KIND udpout, udpin, udp, tcp or tcpin), or "
                          "list one connection per UAV, comma-separated, in id order "
                          "(/dev/ttyUSB0,57600,/dev/ttyUSB1,57600); sim: the project's vehicle "
                          "model, one per UAV; needs --ros")
    mav.add_argument("--mavlink-param", metavar="NAME=VALUE", action="append", default=None,
                     help="a bridge parameter for every UAV, e.g. autopilot=px4, "
                          "origin_lat=47.3977, origin_lon=8.5456, cell_size_m=5.0, "
                          "altitude_m=10.0, heading_deg=90.0 (repeat the flag for more; "
                          "default: the bridge's config/bridge.yaml)")
    mav.add_argument("--mavlink-linger", metavar="S", type=_seconds, default=None,
                     help="seconds the bridges stay up after the mission, for the vehicles "
                          "to fly the cells still queued (default: %d; Ctrl-C ends it "
                          "early)" % MAVLINK_LINGER_S)
    mav.add_argument("--wait-for-arrival", action="store_true", default=None,
                     help="the simulator waits each round until every UAV's vehicle has "
                          "reached its cell (within the bridges' arrival_tolerance_m; at most "
                          "%g s a round, then a warning names the late ones), so the swarm "
                          "advances at the vehicles' speed; guided mode only "
                          "(default: it does not wait)" % ARRIVAL_TIMEOUT_S)
    add_host_arguments(parser)


def load(args: argparse.Namespace):
    """The scenario of ``args.scenario`` with the --seed, --max-steps and --decision-order
    overrides applied (``runner.mission.load_mission_scenario``); CliError naming the file or
    the field."""
    try:
        return load_mission_scenario(args.scenario, args.seed, args.max_steps,
                                     getattr(args, "decision_order", None))
    except MissionInputError as e:
        raise CliError(str(e)) from None


def make_llm_teacher(args: argparse.Namespace):
    """The ``LLMPlanner`` of ``--policy llm`` (None for another policy); CliError, naming the
    flag or variable to set, when it cannot be made."""
    given = [f for f in ("llm_backend", "llm_model", "llm_base_url", "llm_cache")
             if getattr(args, f, None) is not None]
    if args.policy != LLM_POLICY:
        if given:
            raise CliError(f"--{given[0].replace('_', '-')} is for --policy llm only "
                           f"(the policy is {args.policy})")
        return None
    from uav_coverage_core.teacher.backends import BackendError
    from uav_coverage_core.teacher.factory import check_teacher_options, make_teacher

    backend = args.llm_backend or "gemini"
    if backend == "expert" and args.llm_cache:
        raise CliError("--llm-cache is for the gemini and openai backends (the expert's "
                       "answers depend on the whole mission and are never cached)")
    for flag, given_value in (("--llm-base-url", {"base_url": args.llm_base_url or ""}),
                              ("--llm-cache", {"cache_dir": args.llm_cache})):
        try:   # before any folder, client or node
            check_teacher_options(backend, **given_value)
        except ValueError as e:
            raise CliError(f"{flag}: {e}") from None
    try:
        return make_teacher(backend, model=args.llm_model or "",
                            base_url=args.llm_base_url or "", cache_dir=args.llm_cache)
    except BackendError as e:
        raise CliError(f"--llm-backend {backend}: {e.message}") from None
    except ValueError as e:
        raise CliError(f"--llm-backend {backend}: {e}") from None


class _TeacherRecording:
    """A headless mission taught live, recorded as the teacher node records it: ``bag/``
    (``runner.collect.EpisodeRecorder``) and ``teacher_traces.jsonl``."""

    def __init__(self, out: Path, planner, scenario):
        self.out, self.planner, self.scenario = out, planner, scenario
        self.paths: dict[str, Path] = {}

    def run(self, run_mission, progress):
        import json
        import shutil

        from uav_coverage_core.bags.writer import MissionBagWriter
        from ..runner.collect import EpisodeRecorder, TimedPlanner
        from uav_coverage_core.teacher.factory import write_traces

        bag_dir = self.out / "bag"
        if bag_dir.is_dir() and ((bag_dir / "metadata.yaml").exists()
                                 or any(bag_dir.glob("*.mcap"))):
            shutil.rmtree(bag_dir)         # --out replaces the bag an earlier run left
        timer = TimedPlanner(self.planner)
        custom = {"teacher": json.dumps(self.planner.backend.describe()),
                  "scenario": json.dumps(self.scenario.to_dict(), separators=(",", ":"))}
        with MissionBagWriter(bag_dir, custom_data=custom) as bag:
            rec = EpisodeRecorder(bag, timer)
            result = run_mission(self.scenario, timer, progress=progress,
                                 on_decide=rec.on_decide)
            rec.finish(result.world)
            bag.set_custom_data("teacher_costs", json.dumps(self.report()))
        self.paths["bag"] = bag_dir
        self.paths["traces"] = write_traces(self.planner, self.out / "teacher_traces.jsonl")
        return result

    def report(self) -> dict:
        from uav_coverage_core.teacher.factory import teacher_report
        return teacher_report(self.planner)


def check_mavlink(args: argparse.Namespace, scenario) -> None:
    """Check the --mavlink flags against the scenario's UAVs (every UAV gets a connection)
    and set ``args.mavlink_params`` ({name: value text}: the flags', then the scenario's
    ``ground``: a GeoJSON area's origin, heading and cell size) and ``args.mavlink_linger``."""
    extra = [f for f, v in (("--mavlink-param", args.mavlink_param),
                            ("--mavlink-linger", args.mavlink_linger),
                            ("--wait-for-arrival", args.wait_for_arrival)) if v is not None]
    if args.mavlink is None:
        if extra:
            raise CliError(f"{extra[0]} is for --mavlink only (give --ros --mavlink CONNECTION)")
        return
    if not args.ros:
        raise CliError("--mavlink needs --ros: the MAVLink bridges fly the moves of the ROS "
                       "simulator (add --ros)")
    from ..runner.mavlink_args import MavlinkArgsError, connections

    params: dict[str, str] = {}
    for item in args.mavlink_param or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise CliError(f"--mavlink-param {item!r}: write NAME=VALUE, e.g. autopilot=px4")
        if name.strip() in ("uav_id", "connection"):
            raise CliError(f"--mavlink-param {name.strip()}: it is set per UAV from --mavlink")
        params[name.strip()] = value.strip()
    if scenario.ground is not None:     # the map's place on the ground; --mavlink-param wins
        for name, value in scenario.ground.params().items():
            params.setdefault(name, repr(value))
    if args.wait_for_arrival and params.get("mode") == "mission":
        raise CliError("--wait-for-arrival needs the bridges in guided mode: in mission mode "
                       "the path is flown after the mission (drop --mavlink-param mode=mission "
                       "or --wait-for-arrival)")
    ids = mission_uav_ids(scenario)
    try:
        connections(args.mavlink, ids)
    except MavlinkArgsError as e:
        raise CliError(str(e)) from None
    args.mavlink_params = params
    args.mavlink_linger = MAVLINK_LINGER_S if args.mavlink_linger is None else args.mavlink_linger


def handle(args: argparse.Namespace) -> int:
    from . import run_checks

    run_checks.check_out_text(args.out)
    scenario = load(args)
    for flag in ("mavlink", "mavlink_param", "mavlink_linger", "wait_for_arrival"):
        if not hasattr(args, flag):
            setattr(args, flag, None)   # a Namespace made without these flags
    check_mavlink(args, scenario)
    check_host_arguments(args, scenario)   # --hosts netns: flags, root, namespaces
    # before any folder or process; over ROS the policy nodes load the same file
    args.student_model = run_checks.check_student(args.policy, getattr(args, "model", None))
    if getattr(args, "intent_deadline", None) is not None and not args.ros:
        raise CliError("--intent-deadline is for --ros runs (the simulator's round deadline)")
    if getattr(args, "step_period", None) is not None and not args.ros:
        raise CliError("--step-period is for --ros runs (the simulator's step_period_s)")
    if getattr(args, "chaining", None) is not None and not args.ros:
        raise CliError("--chaining is for --ros runs (headless, the UAVs decide in order)")
    if getattr(args, "coordination", None) is not None and not args.ros:
        raise CliError("--coordination is for --ros runs (headless, one process runs the world)")
    if getattr(args, "chaining", None) == "waves" and args.policy == LLM_POLICY:
        raise CliError("--chaining waves: the live teacher's prompt lists every move chosen "
                       "before it, so --policy llm needs strict chaining (drop the flag)")
    if args.ros:
        from .run_ros import fly_ros

        return fly_ros(args, scenario)
    from uav_coverage_core.planners.registry import make_planner

    teacher = make_llm_teacher(args)
    try:
        model = {"model_path": args.student_model} if args.student_model else {}
        planner = teacher if teacher is not None else make_planner(args.policy, **model)
    except ValueError as e:
        raise CliError(str(e)) from None
    out = _out_dir(args.out)
    with run_checks.out_lock(out):   # a second run into this folder is refused meanwhile
        return _fly_headless(args, scenario, planner, teacher, out)


def _fly_headless(args: argparse.Namespace, scenario, planner, teacher, out: Path) -> int:
    from ..runner.headless import run_mission, summary, write_outputs

    recorder = _TeacherRecording(out, planner, scenario) if teacher is not None else None
    bar = None
    progress = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=scenario.max_steps, unit="step", desc=f"{args.policy} {scenario.name}",
                   file=sys.stderr, leave=True, dynamic_ncols=True)

        def progress(step: int, coverage: float) -> None:
            bar.update(step - bar.n)
            bar.set_postfix(coverage=f"{coverage:.3f}", refresh=False)
    try:
        if recorder is None:
            result = run_mission(scenario, planner, progress=progress)
        else:
            result = recorder.run(run_mission, progress)
    finally:
        if bar is not None:
            bar.close()
    data = summary(result)
    if args.student_model:
        data["model"] = args.student_model
    if recorder is not None:
        data["teacher"] = recorder.report()
    paths = write_outputs(data, out)
    if recorder is not None:
        paths.update(recorder.paths)
    print(report_line(data))
    if recorder is not None:
        print(teacher_line(data["teacher"]))
    print("outputs: " + ", ".join(str(p) for p in paths.values()))
    return 0
