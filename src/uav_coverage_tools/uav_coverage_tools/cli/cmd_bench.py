"""``uav-coverage bench``: the benchmark suites (latency, perf, paper) of ``uav_coverage_tools.bench``."""
from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

from ..bench.leave_out import DEFAULT_EPOCHS
from .arg_types import _positive
from .arg_types import out_dir as _out_dir
from .errors import CliError

HELP = ("run a benchmark suite: latency, perf, the paper's experiments, the generalisation "
        "suite, public benchmark maps, the swarm across namespaces or flights against the "
        "vehicle model")

DESCRIPTION = """\
Run one benchmark suite.

  latency  the student's median decision time, ONNX Runtime against torch eager (one thread
           each, G=35, N=8, K=49) on models/student.onnx, or on an untrained export of the
           default config when none is shipped ("model": "untrained"), and the whole
           decision (plan update, distance field, encoding, network) at G=35, N=8 and G=64, N=12. --json
           prints one JSON object with onnx_ms, torch_ms, decision_ms and "large".
  perf     world steps per second, the student's decision time (ONNX vs torch) and the ROS
           round time for 1, 2, 4 and 8 policy nodes (when the workspace is built); a table
           in --out/REPORT.md, also printed.
  paper    the paper's Section IV: Table III (7 configurations x --starts starts: teacher,
           student, leave-N-out students, frontier greedy, partition+sweep, the area lower
           bound), Figs. 4, 5, 6c, 7, 8, 9 and a dynamic-obstacle density sweep, into
           --out/REPORT.md with PNGs and results.json. Missions that miss tau count at their
           step limit in means. Students come from --model (default models/student.onnx) and
           leave_out_N.onnx in --leave-out-dir (default: beside the model); missing
           files are skipped with a note. --train-leave-out DATA first trains the missing
           leave-N-out students (N = 2, 4, 5, 6: `uav-coverage train --exclude-uavs N`,
           --leave-out-epochs each, --workers at a time, resumable; runs under
           --out/leave_out_runs/N) and exports them there (about 20 min of the full suite's
           90 on this 2-core machine with 300 expert episodes).
           --quick: a reduced run (3 starts, fewer trials and densities), a few minutes.
  general  missions outside the Table II training draw: seven families (large grids, large
           teams, obstacle blocks and walls, dynamic obstacles, a failure, a join, long thin
           grids) x --missions fixed seeds (default 20), flown by the student, the teacher
           (the built-in expert) and frontier greedy on at most 2 worker processes; per
           family and overall the steps over the lower bound, the teacher and greedy, missed
           tau and violations, into --out/REPORT.md and results.json (default --out
           reports/general). --quick: 3 missions a family.
  maps     public MovingAI maps (maps/movingai: rooms, mazes, random obstacles, a
           warehouse, Paris streets at 2x2 map cells a cell, a game map), each flown by a
           team of 4-16 UAVs of mixed radii from one site (the free cells nearest [0, 0])
           and by one scattered, 600 steps allowed; per method (--methods, default
           greedy,expert,student; rollout too) and map family: missions that reached tau,
           steps over the lower bound, over greedy and over the expert (geometric means),
           violations; paths on a room map and on the warehouse as PNGs; REPORT.md and
           results.json in --out (default reports/maps). --maps LIST: only those maps.
           --quick: two 32x32 maps (or the --maps given), 200 steps.
  swarm    the swarm across network namespaces (one per drone, a radio medium; needs
           root): 4/8/12 drones x link (0 ms, 20+-5 ms, 20 ms + 5 % loss) x chaining x
           discovery (simple, server): round median/p95, rounds missing a UAV, bytes each
           drone's radio receives per round, steps to tau, equal to loopback, time to the
           first round; swarm.md, swarm.json, swarm_rounds.png in --out (default
           reports/swarm). --quick: 4 and 8 drones, 0 and 20+-5 ms, 40 steps.
  flight   the demo mission and 8 UAVs on 50x50 flown against the project's vehicle model
           (run --ros --mavlink sim --wait-for-arrival, 5 m cells, --speed m/s, default 5;
           the world follows the vehicles): flight time, largest position error, rounds
           waiting for vehicles, cells credited that no vehicle reached (must be 0),
           separation violations (must be 0); flight.md, flight.json in --out (default
           reports/flight), flight.png; in wind (--wind, default 0,2,5,8,12 m/s, gusts
           0.2 x) x GNSS noise (--gps-noise, default 0,1,2 m) x greedy and student
           (--policies). --quick: the demo at calm, 8 m/s + 2 m and 12 m/s + 2 m.

examples:
  uav-coverage bench --suite latency --json
  uav-coverage bench --suite perf --out reports/perf
  uav-coverage bench --suite paper --quick --out /tmp/paper-quick
  uav-coverage bench --suite paper --out reports/paper --model models/student.onnx
  uav-coverage bench --suite paper --out reports/paper --train-leave-out data/expert300
  uav-coverage bench --suite general --out reports/general
  uav-coverage bench --suite maps --methods greedy,expert --out reports/maps
  uav-coverage bench --suite swarm --quick --out reports/swarm
  uav-coverage bench --suite flight --out reports/flight
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", required=True, choices=("latency", "perf", "paper", "general",
                                                           "maps", "swarm", "flight"),
                        help="which suite to run")
    parser.add_argument("--out", metavar="DIR",
                        help="output folder for REPORT.md and figures (perf, paper; created)")
    parser.add_argument("--json", action="store_true",
                        help="latency: print only one JSON object on stdout")
    parser.add_argument("--quick", action="store_true",
                        help="a reduced run (paper: 3 starts and smaller sweeps; perf: fewer "
                             "steps and calls)")
    parser.add_argument("--coordination", action="store_true",
                        help="swarm: only onboard and ground coordination side by side (8 "
                             "drones, coloured order; plain links, the ground killed, a drone "
                             "cut off 10 s): coordination.md, coordination.json")
    parser.add_argument("--frames", action="store_true",
                        help="swarm: also count what uav0's radio receives by DDS topic and "
                             "RTPS submessage kind (hosts.frame_count), per round in the JSON")
    parser.add_argument("--starts", type=_positive, metavar="N",
                        help="paper: random starts per Table III row (default 20, --quick 3)")
    parser.add_argument("--model", metavar="PATH",
                        help="the student's ONNX file (default models/student.onnx)")
    parser.add_argument("--workers", type=_positive, default=2, metavar="N",
                        help="paper: worker processes (default %(default)s)")
    parser.add_argument("--runs", type=_positive, metavar="N",
                        help="latency: timed calls per measurement (default 300)")
    parser.add_argument("--no-ros", action="store_true",
                        help="perf: skip the ROS round benchmark (reported as not run)")
    parser.add_argument("--ros-steps", type=_positive, default=60, metavar="N",
                        help="perf: rounds per ROS size (default %(default)s)")
    parser.add_argument("--train-leave-out", metavar="DATA",
                        help="paper: train the missing leave-N-out students on this folder of "
                             "mission bags (as `uav-coverage train --data` takes) first")
    parser.add_argument("--leave-out-epochs", type=_positive, default=DEFAULT_EPOCHS,
                        metavar="E", help="paper: epochs per leave-N-out student (default "
                                          "%(default)s: four students take ~20 min)")
    parser.add_argument("--leave-out-dir", metavar="DIR",
                        help="paper: folder of leave_out_N.onnx, read and (with "
                             "--train-leave-out) written (default: the folder of --model)")
    parser.add_argument("--missions", type=_positive, metavar="N",
                        help="general: missions per family (default 20, --quick 3)")
    parser.add_argument("--methods", metavar="LIST",
                        help="maps: comma-separated methods to fly, of greedy, expert, rollout, "
                             "student (default greedy,expert,student)")
    parser.add_argument("--maps", metavar="LIST",
                        help="maps: comma-separated map names to fly (default all nine; "
                             "e.g. room-32-32-4,warehouse-10-20-10-2-1)")
    parser.add_argument("--speed", type=float, default=5.0, metavar="M_S",
                        help="flight: the vehicles' top speed [m/s] (default %(default)s)")
    parser.add_argument("--wind", metavar="W,W,...",
                        help="flight: steady winds [m/s] (default 0,2,5,8,12; --quick 0,8,12)")
    parser.add_argument("--gps-noise", metavar="N,N,...",
                        help="flight: GNSS noise [m] (default 0,1,2; --quick 0 calm, else 2)")
    parser.add_argument("--policies", metavar="P,P",
                        help="flight: policies flown (default greedy,student)")
    parser.add_argument("--scenarios", metavar="S,S",
                        help="flight: demo, flight50 (8 UAVs on 50x50) or both (default both; "
                             "--quick demo)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _out(args) -> Path:
    if not args.out:
        raise CliError(f"--suite {args.suite} needs --out DIR (the folder for REPORT.md)")
    return _out_dir(args.out)


def _model(args):
    if args.model is None:
        return None
    path = Path(args.model)
    if not path.is_file():
        raise CliError(f"--model {path} not found: give an exported .onnx file "
                       "(uav-coverage export RUN --out PATH)")
    return path


def _say(text: str) -> None:
    print(text, flush=True)


def _leave_out_options(args) -> dict:
    """The paper suite's leave-N-out options, checked."""
    given = [o for o, v in (("--train-leave-out", args.train_leave_out),
                            ("--leave-out-dir", args.leave_out_dir)) if v]
    if args.suite != "paper":
        if given:
            raise CliError(f"{given[0]} is for --suite paper only")
        return {}
    out = {"leave_out_epochs": args.leave_out_epochs}
    if args.train_leave_out:
        data = Path(args.train_leave_out)
        if not data.is_dir():
            raise CliError(f"--train-leave-out {data} is not a folder: give the folder of "
                           "mission bags (`uav-coverage collect --out DIR` writes one)")
        out["train_leave_out"] = data
    if args.leave_out_dir:
        lo = Path(args.leave_out_dir)
        if lo.exists() and not lo.is_dir():
            raise CliError(f"--leave-out-dir {lo} is a file; give a folder")
        out["leave_out_dir"] = lo
    return out


def handle(args: argparse.Namespace) -> int:
    for flag in ("methods", "maps"):
        if getattr(args, flag, None) and args.suite != "maps":
            raise CliError(f"--{flag} is for --suite maps only")
    model = _model(args)
    leave_out = _leave_out_options(args)
    if args.suite == "latency":
        return _latency(args, model)
    if args.suite == "perf":
        from ..bench.perf import run_perf

        run_perf(_out(args), model=str(model) if model else None, quick=args.quick,
                 ros=not args.no_ros, ros_steps=args.ros_steps, say=_say)
        return 0
    if args.suite == "general":
        return _general(args, model)
    if args.suite == "maps":
        return _maps(args, model)
    if args.suite == "swarm":
        return _swarm(args, _out_dir(args.out or "reports/swarm"))
    if args.suite == "flight":
        return _flight(args)
    from ..bench.paper import PaperConfig, run_paper

    changes = {"workers": args.workers, "model": model, **leave_out}
    if args.starts:
        changes["starts"] = args.starts
    cfg = PaperConfig.quick_config(**changes) if args.quick else PaperConfig(**changes)
    out = _out(args)
    try:
        run_paper(out, cfg, say=_say, progress=not args.quiet)
    except ValueError as e:
        raise CliError(str(e)) from None
    print(f"report: {out / 'REPORT.md'}")
    return 0


def _swarm(args, out: Path) -> int:
    """``bench --suite swarm``: one line and exit 2 where namespaces cannot be made."""
    from ..bench.swarm import SwarmConfig, run_swarm
    from ..hosts.netns import namespaces_unavailable

    why = namespaces_unavailable()
    if why:
        raise CliError(f"--suite swarm needs network namespaces: {why}")
    if getattr(args, "coordination", False):   # onboard and ground side by side (issue 23)
        from ..bench.swarm_coordination import run_coordination
        run_coordination(out, SwarmConfig(frames=args.frames), say=_say, quick=args.quick)
        _say(f"report: {out / 'coordination.md'}, {out / 'coordination.json'}")
        return 0
    cfg = SwarmConfig.quick() if args.quick else SwarmConfig()
    cfg.frames = args.frames
    run_swarm(out, cfg, say=_say)
    _say(f"report: {out / 'swarm.md'}, {out / 'swarm.json'}, {out / 'swarm_rounds.png'}")
    return 0


def _floats(text, flag: str, lo: float, hi: float, unit: str):
    """A comma-separated list of numbers in lo..hi, or None when not given."""
    if text is None:
        return None
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        vals = []
    if not vals or any(not lo <= v <= hi for v in vals):
        raise CliError(f"{flag} {text!r}: write comma-separated numbers in {lo:g}..{hi:g} {unit}")
    return vals


def _flight(args) -> int:
    from ..bench.flight import run_flight
    if not 0.1 <= args.speed <= 50.0:
        raise CliError(f"--speed {args.speed:g}: give the vehicles' top speed in 0.1..50 m/s")
    winds = _floats(args.wind, "--wind", 0.0, 30.0, "m/s")
    noises = _floats(args.gps_noise, "--gps-noise", 0.0, 20.0, "m")
    policies = None
    if args.policies:
        policies = [p.strip() for p in args.policies.split(",") if p.strip()]
        bad = [p for p in policies if p not in ("greedy", "student")]
        if bad or not policies:
            raise CliError(f"--policies {args.policies!r}: write greedy, student or both")
    names = None
    if args.scenarios:
        names = [n.strip() for n in args.scenarios.split(",") if n.strip()]
        if not names or any(n not in ("demo", "flight50") for n in names):
            raise CliError(f"--scenarios {args.scenarios!r}: write demo, flight50 or both")
    out = _out_dir(args.out or "reports/flight")
    results = run_flight(out, quick=args.quick, speed=args.speed, say=_say, winds=winds,
                         noises=noises, policies=policies, names=names)
    print((out / "flight.md").read_text())
    print(f"report: {out / 'flight.md'}, {out / 'flight.json'}, {out / 'flight.png'}")
    return 1 if any("error" in m for m in results) else 0


def _latency(args, model) -> int:
    try:
        from ..bench.latency import latency_suite
    except ImportError as e:
        raise CliError(f"the latency suite needs torch and onnxruntime: {e}") from None
    runs = args.runs or (60 if args.quick else 300)
    # the exporter and the runtimes may print; with --json stdout holds only the JSON object
    with contextlib.redirect_stdout(sys.stderr):
        data = latency_suite(model, runs=runs, warmup=max(5, runs // 10))
    if args.json:
        print(json.dumps(data))
    else:
        print(f"student decision at G={data['grid']}, N={data['agents']}, K={data['actions']} "
              f"({data['model']}): ONNX Runtime {data['onnx_ms']:.3f} ms, torch eager "
              f"{data['torch_ms']:.3f} ms ({data['speedup']:.2f}x); encoding "
              f"{data['encode_ms']:.3f} ms; plan update {data['plan_update_ms']:.3f} ms; "
              f"whole decision {data['decision_ms']:.3f} ms (prepared ahead "
              f"{data['prepare_ms']:.3f} ms, then {data['after_prepare_ms']:.3f} ms); "
              f"model {data['model_bytes'] / 1e6:.2f} MB")
        big = data.get("large")
        if big:
            print(f"at G={big['grid']}, N={big['agents']}, K={big['actions']}: ONNX Runtime "
                  f"{big['onnx_ms']:.3f} ms; encoding {big['encode_ms']:.3f} ms; plan update "
                  f"{big['plan_update_ms']:.3f} ms; whole decision {big['decision_ms']:.3f} "
                  f"ms (prepared ahead {big['prepare_ms']:.3f} ms, then "
                  f"{big['after_prepare_ms']:.3f} ms); a fresh lane plan {big['plan_ms']:.1f} ms")
        if data.get("note"):
            print("note: " + data["note"])
    return 0


def _general(args, model) -> int:
    from ..bench.general import GeneralConfig, run_general

    missions = args.missions or (3 if args.quick else 20)
    cfg = GeneralConfig(missions=missions, workers=min(args.workers, 2), model=model)
    out = _out_dir(args.out or "reports/general")
    run_general(out, cfg, say=_say, progress=not args.quiet)
    print(f"report: {out / 'REPORT.md'}")
    return 0


def _maps(args, model) -> int:
    from ..bench.maps import MAPS, METHOD_CHOICES, MapsConfig, run_maps

    changes: dict = {"workers": min(args.workers, 2), "model": model}
    if args.methods:
        names = tuple(m.strip() for m in args.methods.split(",") if m.strip())
        bad = [m for m in names if m not in METHOD_CHOICES]
        if bad or not names:
            raise CliError(f"--methods {args.methods!r}: give a comma-separated list of "
                           f"{', '.join(METHOD_CHOICES)}")
        changes["methods"] = names
    if args.maps:
        known = [m.name for m in MAPS]
        names = tuple(m.strip() for m in args.maps.split(",") if m.strip())
        bad = [m for m in names if m not in known]
        if bad or not names:
            raise CliError(f"--maps {args.maps!r}: give a comma-separated list of "
                           f"{', '.join(known)}")
        changes["maps"] = names
    cfg = MapsConfig.quick_config(**changes) if args.quick else MapsConfig(**changes)
    out = _out_dir(args.out or "reports/maps")
    run_maps(out, cfg, say=_say, progress=not args.quiet)
    print(f"report: {out / 'REPORT.md'}")
    return 0
