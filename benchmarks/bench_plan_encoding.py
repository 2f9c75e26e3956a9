"""One student's weights flown with ``plan_steps`` encodings side by side (issue 14).

``v2``: ``clip(J / 10, 0, 1)``, the plan cost J [steps] of each candidate (feature version 2;
it saturates at 1.0 for every candidate once the UAV is 10 steps or more off its plan).
``rel``: ``clip((J - min J) / 10, 0, 1)``, relative to the UAV's cheapest candidate (tried:
a UAV far from its goal then reads 0, "on the plan", and two Table III missions stalled).
``sN``: ``clip((J - max(min J - N, 0)) / 10, 0, 1)``: v2 while the cheapest candidate is at
most N steps off the plan, else shifted so that it reads N / 10 (never all 1.0; the
candidates of one UAV spread over at most 3 steps). ``tN``: as ``s1`` once the cheapest
candidate is N or more steps off, else v2. ``v3`` is ``t10``, feature version 3, and ``v4``
is ``s1``, feature version 4 of ``features.encoder`` (only the decisions v2 saw no plan in change; models/README.md has the
figures of each). The column is written here from the tracker's costs, so every encoding is flown whatever
``FEATURE_VERSION`` the encoder is at; the model is loaded from a temporary copy stamped with the encoder's version
(the weights are untouched).

Missions: Table III x ``--starts`` (seeds 0..starts-1) and the general suite's first
``--missions`` missions of ``--families`` (``bench.general``'s seeds), each flown by the
student under each encoding, the teacher (the expert) and greedy, headless, on ``--workers``
processes. Per suite and family, geometric means (a missed tau counts at ``max_steps``) of
the student's steps / the teacher's and / greedy's, missed tau and violations, per encoding;
``same_as_recorded`` counts the missions where the student took the steps that
``reports/{paper,general}/results.json`` recorded for the shipped student.

    nice -n 19 env PYTHONPATH=src/uav_coverage_core OMP_NUM_THREADS=1 \
        python benchmarks/bench_plan_encoding.py --table3 --starts 20 \
        --general --families large,blocks --missions 5 --workers 2 --json OUT.json

``--restamp IN OUT [NOTE]`` writes IN with the encoder's feature version and, in its
training-data metadata, ``restamped`` (the version it was trained on and NOTE): how a model
measured here under the new encoding is shipped without retraining.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from multiprocessing import Pool
from pathlib import Path

import numpy as np

PLAN_COL = 8          # ACTION_NAMES.index("plan_steps")
PLAN_NORM = 10.0      # [steps]
V3 = "t10"            # feature version 3
V4 = "s1"             # the encoder's feature version 4
ENCODINGS = ("v2", "rel", "v3", "v4")
BASELINES = ("teacher", "greedy")     # flown beside the student: every ratio from one code
_MODEL = None         # per worker: the stamped model path


def plan_column(steps: np.ndarray, encoding: str) -> np.ndarray:
    """The ``plan_steps`` column of one decision under ``encoding`` from the costs [steps]."""
    steps = np.asarray(steps, dtype=np.float64)
    encoding = {"v3": V3, "v4": V4}.get(encoding, encoding)
    if encoding == "rel" and len(steps):
        steps = steps - steps.min()
    if encoding.startswith("t") and len(steps) and steps.min() >= float(encoding[1:]):
        steps = steps - (steps.min() - 1.0)               # tN: as s1 once min J >= N only
    if encoding.startswith("s") and len(steps):          # sN: shifted from N steps
        steps = steps - max(steps.min() - float(encoding[1:]), 0.0)
    return np.clip(steps / PLAN_NORM, 0.0, 1.0)


def student(model: str, encoding: str):
    from uav_coverage_core.features.batch import collate
    from uav_coverage_core.features.encoder import encode
    from uav_coverage_core.planners.student import StudentPlanner

    class Encoded(StudentPlanner):
        name = f"student_{encoding}"

        def encode_inputs(self, snap, uav_id, claimed, plan=None):
            steps = plan.costs(snap, uav_id) if plan is not None else None
            f = encode(snap, uav_id, claimed, steps)
            if steps is not None:
                f.actions[:, PLAN_COL] = plan_column(steps, encoding)
            batch = collate([f])
            return batch.inputs(), batch.cells[0]

    return Encoded(model, watch=False)


def stamped_copy(model: Path, folder: Path) -> Path:
    """``model`` with its feature-version metadata set to the encoder's (weights untouched)."""
    import onnx

    from uav_coverage_core.features.encoder import FEATURE_VERSION
    from uav_coverage_core.features.onnx_io import META_FEATURE_VERSION
    from uav_coverage_tools.learning.export import set_metadata

    proto = onnx.load(str(model))
    set_metadata(proto, {META_FEATURE_VERSION: str(FEATURE_VERSION)})
    out = folder / "stamped.onnx"
    onnx.save(proto, str(out))
    return out


def restamp(model: Path, out: Path, note: str) -> None:
    import onnx

    from uav_coverage_core.features.encoder import FEATURE_VERSION
    from uav_coverage_core.features.onnx_io import META_FEATURE_VERSION, META_TRAINING_DATA
    from uav_coverage_tools.learning.export import set_metadata

    proto = onnx.load(str(model))
    meta = {p.key: p.value for p in proto.metadata_props}
    data = json.loads(meta.get(META_TRAINING_DATA) or "{}")
    data["restamped"] = {"trained_on_feature_version": data.get("feature_version"),
                         "flown_on_feature_version": FEATURE_VERSION, "note": note}
    set_metadata(proto, {META_FEATURE_VERSION: str(FEATURE_VERSION),
                         META_TRAINING_DATA: json.dumps(data, sort_keys=True)})
    onnx.save(proto, str(out))


def scenario(suite: str, key):
    if suite == "table3":
        from uav_coverage_core.scenario.table3 import TABLE3
        row, seed = key
        return TABLE3[row].scenario(seed)
    from uav_coverage_tools.bench.general import GENERAL_SEED
    from uav_coverage_core.scenario.generator import FAMILIES, family_scenario
    family, i = key
    return family_scenario(family, GENERAL_SEED + 1000 * list(FAMILIES).index(family) + i)


def _init(model: str) -> None:
    global _MODEL
    _MODEL = model


def planner(method: str):
    if method == "teacher":
        from uav_coverage_core.planners.expert import ExpertPlanner
        return ExpertPlanner()
    if method == "greedy":
        from uav_coverage_core.planners.greedy import GreedyPlanner
        return GreedyPlanner()
    return student(_MODEL, method)


def fly(job):
    from uav_coverage_tools.runner.headless import audit, run_mission
    suite, key, encoding = job
    sc = scenario(suite, key)
    result = run_mission(sc, planner(encoding))
    steps = result.world.steps_to_threshold()
    return {"suite": suite, "key": list(key), "encoding": encoding,
            "steps": steps if steps is not None else sc.max_steps, "reached": steps is not None,
            "violations": int(sum(audit(result).values()))}


def recorded(paper: Path, general: Path) -> dict:
    """``(suite, key) -> steps`` of the shipped student in the reports (absent: {})."""
    ref: dict = {}
    if paper.is_file():
        for r in json.loads(paper.read_text())["runs"]:
            if r.get("group") == "table3" and r["method"] == "student":
                ref[("table3", (r["row"], r["seed"]))] = r["steps_counted"]
    if general.is_file():
        for r in json.loads(general.read_text())["runs"]:
            if r["method"] == "student":
                ref[("general", (r["family"], r["index"]))] = r["steps_counted"]
    return ref


def geomean(values) -> float:
    return float(math.exp(np.mean(np.log(values)))) if len(values) else float("nan")


def summarise(results: list[dict], ref: dict) -> dict:
    base = {(r["suite"], tuple(r["key"]), r["encoding"]): r["steps"] for r in results
            if r["encoding"] in BASELINES}
    groups: dict = {}
    for r in results:
        if r["encoding"] in BASELINES:
            continue
        key = tuple(r["key"])
        group = "table3" if r["suite"] == "table3" else f"general/{key[0]}"
        groups.setdefault(group, []).append(r)
        if r["suite"] == "general":
            groups.setdefault("general", []).append(r)
    out = {}
    for g, rows in sorted(groups.items()):
        out[g] = {}
        for enc in sorted({r["encoding"] for r in rows}):
            sel = [r for r in rows if r["encoding"] == enc]
            line = {"missions": len(sel)}
            for b in BASELINES:
                pairs = [(r["steps"], base.get((r["suite"], tuple(r["key"]), b))) for r in sel]
                line[f"vs_{b}"] = geomean([s / t for s, t in pairs if t])
            line.update(missed=sum(not r["reached"] for r in sel),
                        violations=sum(r["violations"] for r in sel),
                        same_as_recorded=sum(r["steps"] == ref.get((r["suite"], tuple(r["key"])))
                                             for r in sel))
            out[g][enc] = line
    return out


def main(argv=None) -> int:
    from uav_coverage_core.scenario.generator import FAMILIES
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="models/student.onnx", type=Path)
    ap.add_argument("--encodings", default="v2,v3")
    ap.add_argument("--table3", action="store_true", help="fly Table III x --starts")
    ap.add_argument("--starts", type=int, default=20)
    ap.add_argument("--general", action="store_true", help="fly the general suite's missions")
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--missions", type=int, default=20, help="per family (first N)")
    ap.add_argument("--first", type=int, default=0, help="skip the first N missions a family")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-baselines", action="store_true", help="fly the student only")
    ap.add_argument("--reuse", type=Path, help="take the runs of this earlier --json (same "
                    "code and model) instead of flying them again")
    ap.add_argument("--paper-results", type=Path, default=Path("reports/paper/results.json"))
    ap.add_argument("--general-results", type=Path, default=Path("reports/general/results.json"))
    ap.add_argument("--json", type=Path, help="write the runs and the summary here")
    ap.add_argument("--restamp", nargs="+", metavar="IN OUT [NOTE]",
                    help="only restamp model IN into OUT (see above)")
    args = ap.parse_args(argv)
    if args.restamp:
        if len(args.restamp) not in (2, 3) or not Path(args.restamp[0]).is_file():
            ap.error("--restamp takes IN OUT [NOTE], IN an .onnx file")
        restamp(Path(args.restamp[0]), Path(args.restamp[1]),
                args.restamp[2] if len(args.restamp) == 3 else "")
        return 0
    encodings = args.encodings.split(",")
    bad = [e for e in encodings if e not in ENCODINGS and not e[1:].isdigit()]
    fams = args.families.split(",")
    if bad or any(f not in FAMILIES for f in fams) or not (args.table3 or args.general):
        ap.error(f"--encodings from {ENCODINGS}, --families from {tuple(FAMILIES)}, and give "
                 "--table3 and/or --general")
    if not args.model.is_file():
        ap.error(f"--model {args.model} is not a file")
    if not args.no_baselines:
        encodings = encodings + list(BASELINES)
    jobs = []
    if args.table3:
        from uav_coverage_core.scenario.table3 import TABLE3
        jobs += [("table3", (row, s), e) for s in range(args.starts)
                 for row in range(len(TABLE3)) for e in encodings]
    if args.general:     # mission-major: a partial run covers every family
        jobs += [("general", (f, i), e) for i in range(args.first, args.first + args.missions)
                 for f in fams for e in encodings]
    ref = recorded(args.paper_results, args.general_results)
    results = []
    if args.reuse:
        old = {(r["suite"], tuple(r["key"]), r["encoding"]): r
               for r in json.loads(args.reuse.read_text())["runs"]}
        results = [old[(s, k, e)] for s, k, e in jobs if (s, k, e) in old]
        jobs = [(s, k, e) for s, k, e in jobs if (s, k, e) not in old]
    with tempfile.TemporaryDirectory() as tmp:
        model = str(stamped_copy(args.model, Path(tmp)))
        with Pool(args.workers, initializer=_init, initargs=(model,)) as pool:
            for r in pool.imap_unordered(fly, jobs):
                results.append(r)
                print(f"{r['suite']} {r['key']} {r['encoding']}: {r['steps']} (recorded "
                      f"student {ref.get((r['suite'], tuple(r['key'])))})", flush=True)
                if args.json:
                    args.json.write_text(json.dumps({"runs": results}, indent=0))
    summary = summarise(results, ref)
    for g, encs in summary.items():
        print(g + ": " + "; ".join(
            f"{e} {v['vs_teacher']:.3f}x teacher {v['vs_greedy']:.3f}x greedy "
            f"missed {v['missed']} (n={v['missions']})" for e, v in encs.items()))
    if args.json:
        args.json.write_text(json.dumps({"summary": summary, "runs": results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
