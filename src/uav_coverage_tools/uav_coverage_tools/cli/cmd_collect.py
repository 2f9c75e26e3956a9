"""``uav-coverage collect``: record training episodes headless, one mission bag per episode."""
from __future__ import annotations

import argparse

from .arg_types import _non_negative, _positive
from .errors import CliError

HELP = "record teacher episodes headless into mission bags (training data)"
WORKER_MB = 100   # [MB] resident memory of one worker process (12 workers measured 1.08 GB)

DESCRIPTION = """\
Fly random Table II scenarios (grid sides 20-35 cells, 1-7 UAVs, radii 1-3, tau 0.99; a share
with dynamic obstacles, a share with UAV failures and joins, a share with static walls), and a
share of missions around walls (rooms, mazes, aisles, random obstacles: --map-share) with a
teacher, and record each episode as a rosbag2 bag (MCAP) in the format the ROS recorder
writes: /swarm/state, /swarm/intents (every candidate's value and reason), /swarm/status.
The greedy planner flies the same scenarios too, for comparison. Into --out:
  episodes/ep_00042/     one bag per episode, with episode.json once it is complete
  collect_config.json    the settings (a resumed run must use the same ones)
  collect_summary.json   episodes, rows (decisions x candidates), teacher steps per episode
                         against greedy on the same scenarios, and their ratio

Interrupted (Ctrl-C, a kill), run the same command again: finished episodes are kept, partial
ones are flown again. A larger --episodes extends a finished collection.

examples:
  uav-coverage collect --teacher expert --episodes 300 --jobs 2 --out data/expert
  uav-coverage collect --teacher greedy --episodes 5 --sides 10,12 --max-steps 80 --out /tmp/c
  uav-coverage collect --episodes 300 --uavs 1,12 --out data/teams   # larger teams too
"""


def _share(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a fraction in [0, 1], got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a fraction in [0, 1], got {value}")
    return value


def _int_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got "
                                         f"{text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected numbers >= 1, got {text!r}")
    return values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from uav_coverage_core.planners.registry import planner_names

    parser.add_argument("--teacher", default="expert", choices=planner_names(),
                        help="who decides and scores every candidate (default: %(default)s)")
    parser.add_argument("--episodes", type=_positive, default=300, metavar="N",
                        help="episodes 0..N-1 to have recorded (default: %(default)s)")
    parser.add_argument("--jobs", default=None, metavar="N",   # checked in handle: one line
                        help="worker processes, at most one per core and one per %d MB of "
                             "available memory (default: 2, or fewer where the host has "
                             "less)" % WORKER_MB)
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output folder; an existing collection there is resumed")
    parser.add_argument("--seed", type=_non_negative, default=0, metavar="S",
                        help="collection seed: episode i's scenario comes from (S, i) "
                             "(default: %(default)s)")
    parser.add_argument("--dynamic-share", type=_share, default=0.3, metavar="F",
                        help="fraction of episodes with dynamic obstacles (default: %(default)s)")
    parser.add_argument("--events-share", type=_share, default=0.3, metavar="F",
                        help="fraction of episodes with a UAV failure and/or join "
                             "(default: %(default)s)")
    parser.add_argument("--static-share", type=_share, default=0.2, metavar="F",
                        help="fraction of episodes with static obstacle walls "
                             "(default: %(default)s)")
    parser.add_argument("--map-share", type=_share, default=0.0, metavar="F",
                        help="fraction of episodes drawn from the map families instead: rooms, "
                             "mazes, warehouse aisles, random obstacles, 4-16 UAVs from one "
                             "site or scattered (default: %(default)s)")
    parser.add_argument("--sides", type=_int_list, metavar="A,B,..",
                        help="grid side choices [cells] (default: Table II's 20,25,30,35)")
    parser.add_argument("--uavs", type=_int_list, metavar="LO,HI",
                        help="smallest and largest team of the random scenarios (default: "
                             "Table II's 1,7; the map families keep their 4-16)")
    parser.add_argument("--max-steps", type=_positive, default=300, metavar="N",
                        help="stop an episode after N steps (default: %(default)s)")
    parser.add_argument("--no-greedy", action="store_true",
                        help="do not fly greedy on the same scenarios (no comparison)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def jobs_cap() -> tuple[int, str]:
    """``(most worker processes, why)``: this process's cores, and the available memory
    over ``WORKER_MB``."""
    import os

    from .run_checks import mem_available_mb

    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    cap, why = max(cores, 1), f"{cores} cores"
    mem = mem_available_mb()
    if mem is not None:
        by_mem = max(int(mem // WORKER_MB), 1)
        why += f" and {mem / 1024:.1f} GB of available memory (about {WORKER_MB} MB a worker)"
        cap = min(cap, by_mem)
    return cap, why


def _jobs(text, cap: int) -> int:
    """``--jobs`` as a whole number >= 1, else one CliError line (no usage block)."""
    try:
        jobs = int(str(text).strip())
    except ValueError:
        raise CliError(f"--jobs {text!r}: give a whole number of workers, 1..{cap}") from None
    if jobs < 1:
        raise CliError(f"--jobs {jobs}: at least 1 worker is needed (this host carries up to "
                       f"{cap})")
    return jobs


def handle(args: argparse.Namespace) -> int:
    from ..runner.collect import CollectConfig, collect, report

    cap, why = jobs_cap()
    if args.jobs is None:
        args.jobs = min(2, cap)
    else:
        args.jobs = _jobs(args.jobs, cap)
    if args.jobs > cap:
        raise CliError(f"--jobs {args.jobs} is more than this host carries ({why}): "
                       f"use --jobs {cap} or fewer")

    kwargs = dict(teacher=args.teacher, seed=args.seed, dynamic_share=args.dynamic_share,
                  events_share=args.events_share, static_share=args.static_share,
                  map_share=args.map_share,
                  max_steps=args.max_steps, compare_greedy=not args.no_greedy)
    if args.sides:
        kwargs["sides"] = args.sides
    if args.uavs:
        kwargs["uavs"] = args.uavs
    try:
        cfg = CollectConfig(**kwargs)
    except ValueError as e:
        raise CliError(str(e)) from None
    try:
        data = collect(args.out, cfg, args.episodes, jobs=args.jobs, progress=not args.quiet)
    except (ValueError, FileExistsError, NotADirectoryError) as e:
        raise CliError(str(e)) from None
    print(report(data))
    print(f"summary: {args.out}/collect_summary.json")
    return 0 if not data["missing"] else 1
