"""``uav-coverage run``: fly one mission (headless by default, on ROS 2 with ``--ros``) and
write summary.json, coverage.png and paths.png."""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from ..planners.registry import planner_names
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
"""


def _non_negative(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _positive(text: str) -> int:
    value = _non_negative(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be >= 1, got 0")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True, metavar="FILE",
                        help="scenario YAML file (grid, obstacles, UAVs, events, threshold)")
    parser.add_argument("--policy", default="greedy", choices=planner_names(),
                        help="who decides the moves (default: %(default)s)")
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


def load(args: argparse.Namespace):
    """The scenario of ``args.scenario`` with the --seed and --max-steps overrides applied."""
    path = Path(args.scenario)
    if not path.is_file():
        raise CliError(f"scenario file not found: {path} (--scenario needs an existing YAML file)")
    try:
        from ..scenario.loader import load_scenario
    except ImportError as e:
        raise CliError(f"the scenario loader is unavailable: {e}") from None
    try:
        scenario = load_scenario(path)
    except ValueError as e:  # ScenarioError names the field and the reason
        raise CliError(str(e)) from None
    changes = {}
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.max_steps is not None:
        changes["max_steps"] = args.max_steps
    return dataclasses.replace(scenario, **changes) if changes else scenario


def _out_dir(text: str) -> Path:
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out} is a file; give a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"cannot create the output folder {out}: {e.strerror or e}") from None
    return out


def handle(args: argparse.Namespace) -> int:
    scenario = load(args)
    if args.ros:
        try:
            from ..runner.ros_mission import run_ros_mission
        except ModuleNotFoundError as e:
            if e.name == "uav_coverage_core.runner.ros_mission":
                raise CliError("--ros needs uav_coverage_core.runner.ros_mission, which this "
                               "build does not have; run without --ros for a headless mission"
                               ) from None
            raise CliError(f"--ros cannot start: missing module {e.name!r} "
                           "(is the ROS environment installed? try `make setup`)") from None
        _out_dir(args.out)
        args.loaded_scenario = scenario  # validated, with --seed / --max-steps applied
        status = run_ros_mission(args)
        return status if isinstance(status, int) else 0
    out = _out_dir(args.out)

    from ..planners.registry import make_planner
    from ..runner.headless import run_mission, summary, write_outputs

    try:
        planner = make_planner(args.policy)
    except ValueError as e:
        raise CliError(str(e)) from None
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
        result = run_mission(scenario, planner, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    data = summary(result)
    paths = write_outputs(data, out)
    print(report_line(data))
    print("outputs: " + ", ".join(str(p) for p in paths.values()))
    return 0


def report_line(data: dict) -> str:
    """One line: who flew what, steps to tau against the lower bound, violations."""
    bad = sum(data["violations"].values())
    head = f"{data['policy']} on {data['scenario']} (seed {data['seed']}, {data['uavs']} UAVs): "
    if data["reached"]:
        head += (f"reached tau={data['threshold']:g} in {data['steps']} steps "
                 f"(lower bound {data['lower_bound']})")
    else:
        head += (f"did not reach tau={data['threshold']:g} in {data['steps_run']} steps "
                 f"(final coverage {data['final_coverage']:.3f}, "
                 f"lower bound {data['lower_bound']})")
    return head + f", {bad} violations"
