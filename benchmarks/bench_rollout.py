"""The rollout teacher (``planners/rollout.py``) against the expert it improves on.

Flies, headless and on up to ``--workers`` processes (``bench.common.run_jobs``):
- ``--table3``: Table III x ``--starts`` random starts (seeds 0..starts-1), expert and rollout;
  per row the mean steps and at the end the geometric mean of steps / area lower bound
  (``World.lower_bound``) and rollout / expert;
- ``--general``: the generalisation suite (``bench.general``: its fixed seeds and families),
  the first ``--missions`` missions of each family, summarised per family as
  ``uav-coverage bench --suite general`` does (``bench.general.summarise``);
- ``--collect N``: the wall time of ``collect`` with the rollout teacher, measured on N
  episodes spread over the 300 of ``collect --episodes 300`` (``runner.collect.record_episode``,
  one at a time, the greedy comparison included) and scaled to 300 episodes on 2 workers.

Every rollout variant is ``rollout`` with ``--k`` candidates and ``--horizon`` steps (``0``: the
whole mission); several values fly several variants. The cost per decision [ms] is the team
decision time over the UAVs deciding (medians of the missions' medians).

    nice -n 19 .venv/bin/python benchmarks/bench_rollout.py --table3 --starts 20 \
        [--general --missions 5] [--collect 10] [--k 4] [--horizon 40] [--budget 0] [--json OUT]
"""
from __future__ import annotations

import argparse
import functools
import itertools
import json
import sys
import tempfile
import time

import numpy as np

from uav_coverage_tools.bench.common import Method, TEACHER, geomean, job, run_jobs
from uav_coverage_tools.bench.general import GeneralConfig, general_scenarios, summarise
from uav_coverage_core.planners.registry import PLANNERS, register
from uav_coverage_core.planners.rollout import (DEFAULT_BUDGET, DEFAULT_HORIZON, DEFAULT_K,
                                                DEFAULT_MIN_Q, DEFAULT_PLANS, RolloutPlanner)
from uav_coverage_core.scenario.table3 import TABLE3


def variants(ks: list[int], horizons: list[int], budgets: list[int],
             plans: tuple[bool, ...] = (False,), min_qs: tuple[float, ...] = (0.0,)
             ) -> list[Method]:
    """The teacher (expert) and one registered rollout planner per (k, horizon, budget,
    plans, min_q)."""
    out = [Method(TEACHER, "expert", label="expert")]
    for k, h, b, p, q in itertools.product(ks, horizons, budgets, plans, min_qs):
        name = (f"rollout_k{k}_h{h or 'all'}" + (f"_b{b}" if b else "")
                + ("_plans" if p else "") + (f"_q{q:g}" if q else ""))
        if name not in PLANNERS:   # registered before the pool forks
            register(name, functools.partial(RolloutPlanner, k=k, horizon=h or None,
                                             budget=b or None, plans=p, min_q=q))
        out.append(Method(name, name))
    return out


def per_decision_ms(results: list[dict], uavs: dict[str, int]) -> float:
    """Median over missions of (median team decision [ms] / UAVs at the start)."""
    return float(np.median([r["decision_ms"] / max(uavs[r["scenario"]], 1) for r in results]))


def table3(methods: list[Method], starts: int, workers: int) -> dict:
    missions = [(ri, sc) for ri, row in enumerate(TABLE3) for sc in
                (row.scenario(seed) for seed in range(starts))]
    uavs = {sc.name: len(sc.uavs) for _, sc in missions}
    row_of = {sc.name: ri for ri, sc in missions}
    jobs = [job(m, sc, "table3", row=ri) for ri, sc in missions for m in methods]
    t0 = time.perf_counter()
    results = run_jobs(jobs, workers=workers, desc="table3")
    wall = time.perf_counter() - t0
    by = {}
    for r in results:
        by.setdefault(r["scenario"], {})[r["method"]] = r
    out = {"starts": starts, "missions": len(missions), "wall_s": wall, "methods": {}}
    for m in methods:
        rs = [by[n][m.name] for n in by]
        out["methods"][m.name] = {
            "vs_lower_bound": geomean(r["steps_counted"] / max(r["lower_bound"], 1) for r in rs),
            "vs_expert": geomean(by[r["scenario"]][m.name]["steps_counted"]
                                 / by[r["scenario"]][TEACHER]["steps_counted"] for r in rs),
            "mean_steps": float(np.mean([r["steps_counted"] for r in rs])),
            "missed": sum(not r["reached"] for r in rs),
            "violations": sum(r["violations"] for r in rs),
            "worse_than_expert": sum(r["steps_counted"] > by[r["scenario"]][TEACHER]["steps_counted"]
                                     for r in rs),
            "decision_ms_per_uav": per_decision_ms(rs, uavs),
        }
    rows = {}
    for name, d in by.items():
        ri = row_of[name]
        for m, r in d.items():
            rows.setdefault(ri, {}).setdefault(m, []).append(r["steps_counted"])
    out["rows"] = {ri: {m: float(np.mean(v)) for m, v in d.items()} for ri, d in sorted(rows.items())}
    return out


def general(methods: list[Method], missions: int, workers: int, families=None) -> dict:
    cfg = GeneralConfig(missions=missions, **({"families": tuple(families)} if families else {}))
    scen = list(general_scenarios(cfg))
    uavs = {sc.name: len(sc.uavs) for _, _, sc in scen}
    jobs = [job(m, sc, "general", family=fam, index=i) for fam, i, sc in scen for m in methods]
    t0 = time.perf_counter()
    results = run_jobs(jobs, workers=workers, desc="general")
    summary = summarise(results, cfg.families)
    summary["wall_s"] = time.perf_counter() - t0
    summary["missions_per_family"] = missions
    summary["decision_ms_per_uav"] = {
        m.name: per_decision_ms([r for r in results if r["method"] == m.name], uavs) for m in methods}
    return summary


def collect_estimate(teacher: str, sample: int, episodes: int = 300, jobs: int = 2) -> dict:
    """Wall time of ``sample`` episodes spread over ``episodes``, flown one at a time, scaled
    to all of them on ``jobs`` workers (no contention between the workers assumed)."""
    from uav_coverage_tools.runner.collect import CollectConfig, record_episode

    cfg = CollectConfig(teacher=teacher)
    idx = sorted({int(i) for i in np.linspace(0, episodes - 1, sample)})
    walls, cpus, decisions = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in idx:
            c0 = time.process_time()
            data = record_episode(cfg, i, tmp)
            cpus.append(time.process_time() - c0)     # this process's own CPU [s]
            walls.append(data["wall_s"])
            decisions.append(data["decisions"])
            print(f"  episode {i}: {data['uavs']} UAVs, {data['steps_run']} steps, "
                  f"{data['decisions']} decisions, {data['wall_s']:.1f} s wall, "
                  f"{cpus[-1]:.1f} s CPU", file=sys.stderr)
    mean, mean_cpu = float(np.mean(walls)), float(np.mean(cpus))
    return {"teacher": teacher, "episodes_measured": idx, "wall_s": walls, "cpu_s": cpus,
            "decisions": decisions, "mean_episode_s": mean, "mean_episode_cpu_s": mean_cpu,
            "ms_per_decision": 1e3 * sum(walls) / max(sum(decisions), 1),
            "cpu_ms_per_decision": 1e3 * sum(cpus) / max(sum(decisions), 1),
            "estimate_s": mean * episodes / jobs, "estimate_cpu_s": mean_cpu * episodes / jobs,
            "episodes": episodes, "jobs": jobs}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[1:]))
    ap.add_argument("--table3", action="store_true", help="fly Table III x --starts")
    ap.add_argument("--starts", type=int, default=20, help="random starts per Table III row")
    ap.add_argument("--general", action="store_true", help="fly the generalisation suite")
    ap.add_argument("--missions", type=int, default=5, help="general: missions per family")
    ap.add_argument("--families", nargs="+", help="general: only these families")
    ap.add_argument("--collect", type=int, default=0, metavar="N",
                    help="estimate collect --episodes 300 --jobs 2 from N episodes")
    ap.add_argument("--k", type=int, nargs="+", default=[DEFAULT_K], help="candidates rolled out")
    ap.add_argument("--horizon", type=int, nargs="+", default=[DEFAULT_HORIZON],
                    help="rollout horizon [steps]; 0: the whole mission")
    ap.add_argument("--budget", type=int, nargs="+", default=[DEFAULT_BUDGET or 0],
                    help="UAV decisions a rollout may take (horizon <= budget // UAVs); 0: none")
    ap.add_argument("--min-q", type=float, nargs="+", default=[DEFAULT_MIN_Q],
                    help="roll out only candidates the expert scores at least this Q (its "
                         "own pick always)")
    ap.add_argument("--plans", choices=("off", "on", "both"),
                    default="on" if DEFAULT_PLANS else "off",
                    help="compare the partition settings' whole flights at the first decision")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", metavar="OUT", help="write every figure to this JSON file")
    args = ap.parse_args(argv)
    if not (args.table3 or args.general or args.collect):
        ap.error("nothing to do: give --table3, --general and/or --collect N")
    methods = variants(args.k, args.horizon, args.budget,
                       {"off": (False,), "on": (True,), "both": (False, True)}[args.plans],
                       tuple(args.min_q))
    out: dict = {"k": args.k, "horizon": args.horizon, "budget": args.budget}
    if args.table3:
        out["table3"] = t = table3(methods, args.starts, args.workers)
        for ri, d in t["rows"].items():
            print(f"row {ri}: " + "  ".join(f"{m} {v:.2f}" for m, v in d.items()))
        for m, d in t["methods"].items():
            print(f"table3 x{args.starts} {m}: {d['vs_lower_bound']:.3f}x bound, "
                  f"{d['vs_expert']:.3f}x expert, worse than expert on {d['worse_than_expert']}, "
                  f"missed {d['missed']}, violations {d['violations']}, "
                  f"{d['decision_ms_per_uav']:.1f} ms a decision")
        print(f"table3: {t['wall_s']:.0f} s")
    if args.general:
        out["general"] = g = general(methods, args.missions, args.workers, args.families)
        for fam, d in list(g["families"].items()) + [("overall", g["overall"])]:
            print(f"{fam:>8}: " + "  ".join(
                f"{m} {v['vs_lower_bound']:.3f}x bound {v['vs_teacher']:.3f}x expert "
                f"(missed {v['missed']}, viol {v['violations']})" for m, v in d.items()))
        print("ms a decision: " + ", ".join(f"{m} {v:.1f}" for m, v in g["decision_ms_per_uav"].items()))
        print(f"general ({args.missions} a family): {g['wall_s']:.0f} s")
    if args.collect:
        name = methods[-1].name
        out["collect"] = c = collect_estimate(name, args.collect)
        print(f"collect {name}: {c['mean_episode_s']:.1f} s wall / {c['mean_episode_cpu_s']:.1f} s "
              f"CPU an episode (mean of {len(c['wall_s'])}), {c['ms_per_decision']:.0f} ms wall / "
              f"{c['cpu_ms_per_decision']:.0f} ms CPU a decision (greedy's flight included); "
              f"300 episodes on 2 jobs ~ {c['estimate_s'] / 60:.0f} min wall here, "
              f"{c['estimate_cpu_s'] / 60:.0f} min on two free cores")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1, default=str)
    return 0


if __name__ == "__main__":
    sys.exit(main())
