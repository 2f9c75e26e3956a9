"""``uav-coverage bench --suite paper``: the paper's Section IV rerun headless, with baselines.

Experiments (all missions flown by ``common.run_jobs`` on a pool of worker processes):

- ``table3``: the seven Table III configurations x ``starts`` random starts (seeds
  0..starts-1): the teacher (the built-in expert), the student (``--model``, if the file
  exists), the leave-N-out student of the row's missing count (``leave_out_N.onnx`` in
  ``leave_out_dir``, by default beside the model, if it exists), the frontier greedy and the
  partition-and-sweep planners. With ``train_leave_out`` (a folder of bags) the suite first
  trains and exports the leave-N-out students it lacks (``bench.leave_out``: ``workers`` at a
  time, resumable, ``leave_out_epochs`` epochs each) into ``leave_out_dir``.
- ``fig4``: C(t) on three held-out random scenarios (Table II generator, seeds from
  ``HELDOUT_SEED``, far above the 31-bit seeds the collector draws).
- ``fig5``: grid and paths at three steps, teacher beside the student.
- ``fig6c``: 8 UAVs on 50x50; ``fig7``: UAV 2 fails at step 15 (lose_coverage);
  ``fig8``: a radius-2 UAV joins three others at step 10.
- ``fig9``: five random configurations (with >= 3 UAVs) x ``trials`` starts, 80-step limit.
- ``density``: moving obstacles at several densities (obstacles per cell) on 30x30, 4 UAVs.

Where no student model exists the figures fly the teacher in its place and say so. Missions
that miss tau count at their ``max_steps`` in every mean (and are counted as missed).
"""
from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

from uav_coverage_core.scenario.generator import random_scenario
from uav_coverage_core.scenario.model import DynamicObstacles, Event, Scenario, UavSpec
from uav_coverage_core.scenario.table3 import TABLE3
from .common import Method, baseline_methods, default_model, job, run_jobs
from .leave_out import DEFAULT_EPOCHS, RUNS_DIR, LeaveOutPlan, train_leave_out

HELDOUT_SEED = 3_000_000_000      # > 2**31: never drawn by the collector
FIG9_SEED = 3_100_000_000
LEAVE_OUT_COUNTS = (2, 4, 5, 6)


@dataclass
class PaperConfig:
    """Sizes of the suite. ``quick()`` is the reduced version (< 5 min on 2 cores)."""

    starts: int = 20
    heldout: int = 3
    fig9_configs: int = 5
    fig9_trials: int = 10
    fig9_limit: int = 80
    densities: tuple[float, ...] = (0.0, 0.005, 0.01, 0.02, 0.04)
    density_seeds: int = 10
    workers: int = 2
    quick: bool = False
    model: Optional[Path] = None
    train_leave_out: Optional[Path] = None     # bags to train the leave-N-out students on
    leave_out_epochs: int = DEFAULT_EPOCHS
    leave_out_dir: Optional[Path] = None       # default: the folder of ``model``

    def student_path(self) -> Path:
        return Path(self.model) if self.model is not None else default_model()

    def leave_out_folder(self) -> Path:
        """Where the leave-N-out students are read (and written when trained)."""
        return Path(self.leave_out_dir) if self.leave_out_dir else self.student_path().parent

    @classmethod
    def quick_config(cls, **changes) -> "PaperConfig":
        base = cls(starts=3, fig9_trials=4, densities=(0.0, 0.01, 0.03), density_seeds=2,
                   quick=True)
        return dataclasses.replace(base, **changes)


@dataclass
class Methods:
    """Who flies: the baselines always; the students where their files exist."""

    teacher: Method
    greedy: Method
    sweep: Method
    student: Optional[Method] = None
    leave_out: dict[int, Method] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def primary(self) -> Method:
        """The student, or the teacher standing in for it (labelled so)."""
        if self.student is not None:
            return self.student
        return dataclasses.replace(self.teacher, label="teacher (stand-in: no student model)")

    def compared(self) -> list[Method]:
        """Teacher, student (if any), greedy, sweep."""
        out = [self.teacher] + ([self.student] if self.student else [])
        return out + [self.greedy, self.sweep]


def _check_model(path: Path) -> Optional[str]:
    """None if ``path`` loads as a student model, else the reason."""
    try:
        from uav_coverage_core.planners.student import StudentPlanner

        StudentPlanner(path, watch=False)
    except Exception as e:  # StudentModelError, or onnxruntime missing
        return str(e)
    return None


def resolve_methods(model: Optional[Path], leave_out_dir: Optional[Path] = None) -> Methods:
    """The methods of the suite for the student model ``model`` (default: models/student.onnx)
    and the leave-N-out students in ``leave_out_dir`` (default: beside the model)."""
    teacher, greedy, sweep = baseline_methods()
    m = Methods(teacher, greedy, sweep)
    path = Path(model) if model is not None else default_model()
    lo_dir = Path(leave_out_dir) if leave_out_dir is not None else path.parent
    if path.is_file():
        bad = _check_model(path)
        if bad is None:
            m.student = Method("student", "onnx", str(path), label="student")
        else:
            m.notes.append(f"student model {path} could not be used: {bad}; student columns "
                           "are skipped")
    else:
        m.notes.append(f"no student model at {path} (none is shipped yet): the student columns "
                       "are skipped and the figures fly the teacher in its place, labelled so")
    for n in LEAVE_OUT_COUNTS:
        lo = lo_dir / f"leave_out_{n}.onnx"
        if not lo.is_file():
            continue
        bad = _check_model(lo)
        if bad is None:
            m.leave_out[n] = Method(f"leave_out_{n}", "onnx", str(lo), label=f"leave-{n}-out")
        else:
            m.notes.append(f"leave-{n}-out student {lo} could not be used: {bad}")
    missing = [n for n in LEAVE_OUT_COUNTS if n not in m.leave_out]
    if missing:
        m.notes.append("no leave-N-out students for N = " + ", ".join(map(str, missing)) +
                       f" (looked for {lo_dir}/leave_out_N.onnx; `--train-leave-out DATA` "
                       "trains them): those cells are skipped")
    return m


# ------------------------------------------------------------------- the scenarios
def heldout_scenarios(count: int, min_uavs: int = 2, base: int = HELDOUT_SEED,
                      max_steps: int = 300) -> list[Scenario]:
    """``count`` Table II random scenarios with at least ``min_uavs`` UAVs (seeds from
    ``base`` on, in order; those with fewer UAVs are passed over)."""
    out, seed = [], base
    while len(out) < count:
        sc = random_scenario(seed, max_steps=max_steps, name=f"heldout-{seed - base}")
        if len(sc.uavs) >= min_uavs:
            out.append(sc)
        seed += 1
    return out


def fig6c_scenario() -> Scenario:
    radii = (1, 2, 3, 1, 2, 3, 2, 1)
    return Scenario("fig6c-50x50-8uavs", 6, 50, 50, tuple(UavSpec(i, r) for i, r in enumerate(radii)))


def fig7_scenario() -> Scenario:
    """35x35, four UAVs; UAV 2 fails at the start of step 15 and its own cells are lost."""
    uavs = tuple(UavSpec(i, r) for i, r in enumerate((1, 2, 1, 2)))
    return Scenario("fig7-failure", 7, 35, 35, uavs, on_failure="lose_coverage",
                    events=(Event(step=15, fail=2),))


def fig8_scenario() -> Scenario:
    """35x35, three UAVs; a radius-2 UAV joins at step 10 in the far corner."""
    uavs = tuple(UavSpec(i, r) for i, r in enumerate((1, 1, 2)))
    return Scenario("fig8-join", 8, 35, 35, uavs,
                    events=(Event(step=10, join=UavSpec(3, 2, (34, 34))),))


def density_scenario(density: float, seed: int) -> Scenario:
    """30x30, radii 1, 2, 2, 3; ``round(density * 900)`` obstacles moving with p = 0.3."""
    count = int(round(density * 900))
    dyn = DynamicObstacles(count=count, move_prob=0.3) if count else DynamicObstacles()
    uavs = tuple(UavSpec(i, r) for i, r in enumerate((1, 2, 2, 3)))
    return Scenario(f"density-{density:g}-s{seed}", seed, 30, 30, uavs, dynamic=dyn)


# ------------------------------------------------------------------------ the jobs
def build_jobs(cfg: PaperConfig, m: Methods) -> list[dict]:
    jobs: list[dict] = []
    for ri, row in enumerate(TABLE3):
        methods = [m.teacher] + ([m.student] if m.student else [])
        if row.missing in m.leave_out:
            methods.append(m.leave_out[row.missing])
        methods += [m.greedy, m.sweep]
        for seed in range(cfg.starts):
            sc = row.scenario(seed)
            jobs += [job(meth, sc, "table3", row=ri) for meth in methods]
    for k, sc in enumerate(heldout_scenarios(cfg.heldout)):
        jobs += [job(meth, sc, "fig4", episode=k) for meth in m.compared()]
    fig5_sc = heldout_scenarios(1, min_uavs=3, base=HELDOUT_SEED + 500)[0]
    second = m.student or m.sweep
    jobs += [job(meth, fig5_sc, "fig5", keep_maps=True) for meth in (m.teacher, second)]
    for group, sc in (("fig6c", fig6c_scenario()), ("fig7", fig7_scenario()),
                      ("fig8", fig8_scenario())):
        jobs += [job(meth, sc, group, keep_paths=meth.name == m.primary.name)
                 for meth in m.compared()]
    fig9_methods = [m.primary] + ([m.teacher] if m.student else []) + [m.greedy, m.sweep]
    for k, base in enumerate(heldout_scenarios(cfg.fig9_configs, min_uavs=3, base=FIG9_SEED)):
        for t in range(cfg.fig9_trials):
            sc = dataclasses.replace(base, seed=FIG9_SEED + 100 * k + t, max_steps=cfg.fig9_limit,
                                     name=f"fig9-config{k + 1}-trial{t}")
            jobs += [job(meth, sc, "fig9", config=k) for meth in fig9_methods]
    for d in cfg.densities:
        for s in range(cfg.density_seeds):
            jobs += [job(meth, density_scenario(d, s), "density", density=d)
                     for meth in m.compared()]
    return jobs


def _plan_kind(model) -> str:
    """The lane plan the suite's student was trained on (its ``model_config``; ``auto`` when
    the file is not there): the leave-N-out students are trained on the same."""
    from uav_coverage_core.planners.student import StudentPlanner, StudentModelError

    try:
        return StudentPlanner(model, watch=False).plan.plan_kind
    except (StudentModelError, ValueError):
        return "auto"


def run_paper(out_dir: str | Path, cfg: PaperConfig,
              say: Callable[[str], None] = print, progress: bool = True) -> dict:
    """Run the suite into ``out_dir``: REPORT.md, the PNGs and results.json. Returns the
    report's data (``paper_report.summarize``)."""
    from .paper_plots import draw_all
    from .paper_report import report_markdown, summarize

    if cfg.starts < 1:
        raise ValueError(f"--starts must be >= 1, got {cfg.starts}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    training = None
    if cfg.train_leave_out is not None:
        plan = LeaveOutPlan(data=Path(cfg.train_leave_out).resolve(), runs_dir=out / RUNS_DIR,
                            model_dir=cfg.leave_out_folder(), counts=LEAVE_OUT_COUNTS,
                            epochs=cfg.leave_out_epochs, jobs=cfg.workers,
                            plan_kind=_plan_kind(cfg.student_path()))
        training = train_leave_out(plan, say=say, progress=progress)
    t0 = time.perf_counter()
    methods = resolve_methods(cfg.model, cfg.leave_out_folder())
    for note in methods.notes:
        say("note: " + note)
    jobs = build_jobs(cfg, methods)
    say(f"{len(jobs)} missions on {cfg.workers} worker(s)")
    results = run_jobs(jobs, workers=cfg.workers, desc="paper suite", progress=progress)
    figures = draw_all(out, results, methods, cfg)
    data = summarize(results, methods, cfg)
    data["wall_s"] = time.perf_counter() - t0
    data["missions"] = len(results)
    data["leave_out_training"] = training
    data["figures"] = {k: str(Path(v).name) for k, v in figures.items()}
    text = report_markdown(data, methods, cfg)
    (out / "REPORT.md").write_text(text)
    slim = [{k: v for k, v in r.items() if k in _KEEP} for r in results]
    (out / "results.json").write_text(json.dumps({"summary": data, "runs": slim}, indent=1) + "\n")
    say(text)
    return data


_KEEP = ("group", "method", "scenario", "seed", "row", "episode", "config", "density", "steps",
         "reached", "steps_counted", "max_steps", "lower_bound", "final_coverage", "violations",
         "decision_ms")
