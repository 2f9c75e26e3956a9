"""``uav-coverage bench --suite general``: how the student flies outside Table III.

Seven families of missions that the Table II training draw never produces
(``scenario.generator.FAMILIES``): large grids (40-60 cells a side), large teams (8-12 UAVs),
obstacle blocks and walls (5-20 % of the grid), dynamic obstacles, a failure, a join, long thin
grids. Each family has ``missions`` missions on fixed seeds (``GENERAL_SEED`` + 1000 x family
index + i, far above the 31-bit seeds the collector draws), flown headless by the student,
its teacher (the built-in expert) and the frontier greedy planner, on at most two worker
processes. Per family and overall (geometric means over missions; a mission that missed tau
counts at its ``max_steps``): the student's steps / the lower bound (max(area, travel)), / the teacher,
/ greedy, and the same for the teacher; missions that missed tau and rule violations per
method. Writes ``REPORT.md`` and ``results.json`` into ``out``.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

from uav_coverage_core.scenario.generator import FAMILIES, family_scenario
from .common import Method, TEACHER, default_model, fmt, geomean, job, markdown_table, run_jobs

GENERAL_SEED = 4_000_000_000     # > 2**31: never drawn by the collector
STUDENT = "student"
GREEDY = "greedy"
TARGETS = {"vs_teacher": 1.08, "family_vs_teacher": 1.2, "vs_greedy": 0.80}


@dataclass
class GeneralConfig:
    missions: int = 20                  # per family
    workers: int = 2
    families: tuple[str, ...] = tuple(FAMILIES)
    model: Optional[Path] = None        # default models/student.onnx
    seed: int = GENERAL_SEED

    def student_path(self) -> Path:
        return Path(self.model) if self.model is not None else default_model()


def general_scenarios(cfg: GeneralConfig):
    """``(family, index, scenario)`` for every mission of the suite, in a fixed order."""
    for fi, name in enumerate(FAMILIES):
        if name not in cfg.families:
            continue
        for i in range(cfg.missions):
            yield name, i, family_scenario(name, cfg.seed + 1000 * fi + i)


def methods(cfg: GeneralConfig) -> list[Method]:
    out = [Method(TEACHER, "expert", label="teacher (expert)"),
           Method(GREEDY, "greedy", label="frontier greedy")]
    path = cfg.student_path()
    if path.is_file():
        out.insert(0, Method(STUDENT, "onnx", str(path), label=f"student ({path.name})"))
    return out


def _ratios(per: dict[str, dict], who: str) -> dict:
    """Geometric means of ``who``'s steps over the lower bound, the teacher and greedy."""
    keys = [k for k, v in per.items() if who in v]
    return {
        "vs_lower_bound": geomean(per[k][who]["steps_counted"] / max(per[k][who]["lower_bound"], 1)
                                  for k in keys),
        "vs_teacher": geomean(per[k][who]["steps_counted"] / per[k][TEACHER]["steps_counted"]
                              for k in keys if TEACHER in per[k]),
        "vs_greedy": geomean(per[k][who]["steps_counted"] / per[k][GREEDY]["steps_counted"]
                             for k in keys if GREEDY in per[k]),
        "mean_steps": sum(per[k][who]["steps_counted"] for k in keys) / max(len(keys), 1),
        "missed": sum(not per[k][who]["reached"] for k in keys),
        "violations": sum(per[k][who]["violations"] for k in keys),
        "missions": len(keys),
    }


def summarise(results: list[dict], families: tuple[str, ...]) -> dict:
    """Per family and overall, per method: the ratios of ``_ratios``."""
    per: dict[tuple, dict] = {}
    for r in results:
        per.setdefault((r["family"], r["index"]), {})[r["method"]] = r
    names = sorted({r["method"] for r in results})
    out: dict = {"families": {}, "overall": {}}
    for fam in families:
        sub = {k: v for k, v in per.items() if k[0] == fam}
        if sub:
            out["families"][fam] = {m: _ratios(sub, m) for m in names}
    out["overall"] = {m: _ratios(per, m) for m in names}
    return out


def targets_met(summary: dict, who: str = STUDENT) -> dict:
    """The issue's targets for ``who`` on this suite: overall <= 1.08x the teacher, no family
    above 1.2x, <= 0.80x greedy."""
    if who not in summary["overall"]:
        return {}
    o = summary["overall"][who]
    worst = max(f[who]["vs_teacher"] for f in summary["families"].values())
    return {"vs_teacher": o["vs_teacher"] <= TARGETS["vs_teacher"],
            "worst_family_vs_teacher": worst <= TARGETS["family_vs_teacher"],
            "worst_family_vs_teacher_value": worst,
            "vs_greedy": o["vs_greedy"] <= TARGETS["vs_greedy"]}


def report(summary: dict, cfg: GeneralConfig, wall_s: float, ms: list[Method]) -> str:
    header = ["family", "missions"]
    cols = [m for m in (STUDENT, TEACHER) if m in summary["overall"]]
    for m in cols:
        header += [f"{m} ÷ bound", f"{m} ÷ teacher", f"{m} ÷ greedy"] if m == STUDENT else \
                  [f"{m} ÷ bound", f"{m} ÷ greedy"]
    header += ["greedy ÷ bound", "missed τ (" + "/".join(m.name for m in ms) + ")",
               "violations"]

    def row(name: str, d: dict) -> list[str]:
        cells = [name, str(d[TEACHER]["missions"])]
        for m in cols:
            cells += [fmt(d[m]["vs_lower_bound"], 3)]
            if m == STUDENT:
                cells += [fmt(d[m]["vs_teacher"], 3)]
            cells += [fmt(d[m]["vs_greedy"], 3)]
        cells += [fmt(d[GREEDY]["vs_lower_bound"], 3),
                  "/".join(str(d[m.name]["missed"]) for m in ms),
                  str(sum(d[m.name]["violations"] for m in ms))]
        return cells

    rows = [row(f, d) for f, d in summary["families"].items()]
    rows.append(row("**overall**", summary["overall"]))
    lines = [
        "# Generalisation suite (`uav-coverage bench --suite general`)", "",
        f"{cfg.missions} missions per family on fixed seeds ({cfg.seed} + 1000 x family + i), "
        "outside the Table II training draw; geometric means over missions of the steps to "
        "τ = 0.99 (a miss counts at the step limit) over the lower bound (max(area, travel)), over the teacher "
        "(the built-in expert) and over frontier greedy. Methods: "
        + ", ".join(m.title for m in ms) + ".", "",
        markdown_table(header, rows), "",
        "Families: " + "; ".join(
            f"`{f.name}` sides {f.sides[0]}-{f.sides[1]}"
            + (f" x {f.short[0]}-{f.short[1]}" if f.short else "")
            + f", {f.uavs[0]}-{f.uavs[1]} UAVs"
            + (f", blocks {int(100 * f.blocks[0])}-{int(100 * f.blocks[1])} %" if f.blocks else "")
            + (", dynamic obstacles" if f.dynamic else "") + (", a failure" if f.fail else "")
            + (", a join" if f.join else "")
            for f in FAMILIES.values() if f.name in cfg.families) + ".", "",
    ]
    met = targets_met(summary)
    if met:
        lines += [f"Targets (student): ≤ {TARGETS['vs_teacher']}× the teacher "
                  f"({'met' if met['vs_teacher'] else 'missed'}), no family above "
                  f"{TARGETS['family_vs_teacher']}× (worst {met['worst_family_vs_teacher_value']:.3f}: "
                  f"{'met' if met['worst_family_vs_teacher'] else 'missed'}), ≤ "
                  f"{TARGETS['vs_greedy']}× greedy ({'met' if met['vs_greedy'] else 'missed'}).", ""]
    lines += [f"{sum(d['missions'] for d in summary['overall'].values())} missions in "
              f"{wall_s:.0f} s on {cfg.workers} worker process(es)."]
    return "\n".join(lines) + "\n"


def run_general(out_dir: str | Path, cfg: GeneralConfig,
                say: Callable[[str], None] = print, progress: bool = True) -> dict:
    """Fly the suite, write ``REPORT.md`` and ``results.json`` into ``out_dir``; returns the
    summary (with ``targets_met``)."""
    for f in cfg.families:
        if f not in FAMILIES:
            raise ValueError(f"unknown family {f!r}; choose from {', '.join(FAMILIES)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ms = methods(cfg)
    if not any(m.name == STUDENT for m in ms):
        say(f"note: no student model at {cfg.student_path()}; flying the teacher and greedy only")
    jobs = [job(m, sc, "general", family=fam, index=i)
            for fam, i, sc in general_scenarios(cfg) for m in ms]
    t0 = time.perf_counter()
    results = run_jobs(jobs, workers=min(2, max(1, cfg.workers)), desc="general",
                       progress=progress)
    wall = time.perf_counter() - t0
    summary = summarise(results, cfg.families)
    summary["targets"] = TARGETS
    summary["targets_met"] = targets_met(summary)
    summary["missions_per_family"] = cfg.missions
    summary["model"] = str(cfg.student_path()) if any(m.name == STUDENT for m in ms) else None
    summary["wall_s"] = wall
    text = report(summary, cfg, wall, ms)
    (out / "REPORT.md").write_text(text)
    slim = [{k: r[k] for k in ("family", "index", "method", "scenario", "seed", "steps",
                               "reached", "steps_counted", "max_steps", "lower_bound",
                               "violations", "decision_ms")} for r in results]
    (out / "results.json").write_text(json.dumps({"summary": summary, "runs": slim},
                                                 indent=1) + "\n")
    say(text)
    return summary
