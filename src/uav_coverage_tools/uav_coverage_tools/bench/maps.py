"""``uav-coverage bench --suite maps``: coverage on public benchmark maps.

The MovingAI maps in ``maps/movingai`` (rooms, mazes, random obstacles, a warehouse, city
streets, a game map; ``MAPS``), read by ``scenario.maps`` as a user's scenario reads them. Each
map is flown twice: a team launched from one site (the free cells nearest the map's corner [0,
0], ``launch: {site: [0, 0]}``) and a team scattered by the world's seed; teams of 4-16 UAVs
(by the map's size, ``team_sizes``) of radii drawn from {1, 2, 3} (at least two different),
fixed per map and launch (``MAPS_SEED``), tau = 0.99, ``MAX_STEPS`` steps allowed. Per method
(``--methods``: greedy, expert, rollout, student) and map family: missions that reached tau,
and geometric means over missions of the steps (a miss counts at the step limit) over the lower
bound, over greedy and over the expert; violations. ``REPORT.md``, ``results.json`` and the
paths of one method on a room map and on the warehouse (``paths_<map>.png``) go into ``out``.

The city map (Paris_1_256) is 256 x 256; it is flown at ``cell_size: 2`` (a coverage cell is 2 x
2 map cells, blocked when one of them is), 128 x 128 cells, which keeps the suite to minutes.
Every map is read with ``pieces: largest``: free cells cut off from the map's largest
8-connected piece (Paris: 39 cells at that size, courtyards) are blocked, as no UAV can enter
them; the other maps are one piece.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from uav_coverage_core.scenario.loader import scenario_from_dict
from uav_coverage_core.scenario.model import Scenario
from .common import Method, default_model, fmt, geomean, job, markdown_table, repo_root, run_jobs

MAPS_SEED = 5_100_000_000        # > 2**31: never drawn by the collector
MAX_STEPS = 600
LAUNCHES = ("site", "scattered")
METHOD_CHOICES = ("greedy", "expert", "rollout", "student")
PLOT_MAPS = ("room-32-32-4", "warehouse-10-20-10-2-1")


@dataclass(frozen=True)
class MapSpec:
    """A public map: its file stem in ``maps/movingai``, family and cell size [map cells]."""

    name: str
    family: str
    cell_size: int = 1
    pieces: str = "largest"     # free cells cut off from the largest piece: blocked


MAPS = (
    MapSpec("room-32-32-4", "room"), MapSpec("room-64-64-8", "room"),
    MapSpec("maze-32-32-2", "maze"), MapSpec("maze-32-32-4", "maze"),
    MapSpec("random-32-32-20", "random"), MapSpec("random-64-64-20", "random"),
    MapSpec("warehouse-10-20-10-2-1", "warehouse"),
    MapSpec("Paris_1_256", "city", 2),
    MapSpec("den312d", "game"),
)
QUICK_MAPS = ("room-32-32-4", "maze-32-32-4")


@dataclass
class MapsConfig:
    methods: tuple[str, ...] = ("greedy", "expert", "student")
    maps: tuple[str, ...] = tuple(m.name for m in MAPS)
    launches: tuple[str, ...] = LAUNCHES
    workers: int = 2
    model: Optional[Path] = None          # default models/student.onnx
    map_dir: Path = field(default_factory=lambda: repo_root() / "maps" / "movingai")
    max_steps: int = MAX_STEPS

    @classmethod
    def quick_config(cls, **changes) -> "MapsConfig":
        """Two 32 x 32 maps (a room map from one site, a maze scattered), 200 steps."""
        return cls(**{"maps": QUICK_MAPS, "max_steps": 200, **changes})


def team_sizes(free_cells: int) -> tuple[int, int]:
    """The team sizes drawn for a map with ``free_cells`` free cells: 4-8 UAVs on the 32 x 32
    maps, 6-12 up to 4096 cells, 10-16 on the larger ones (a big team on a small map is
    done in a few steps whatever it does)."""
    return (4, 8) if free_cells <= 1024 else (6, 12) if free_cells <= 4096 else (10, 16)


def team(spec_index: int, launch_index: int, free_cells: int) -> list[int]:
    """The radii of the team flown on map ``spec_index`` with launch ``launch_index``."""
    rng = np.random.default_rng(np.random.SeedSequence([MAPS_SEED, spec_index, launch_index]))
    lo, hi = team_sizes(free_cells)
    radii = [int(r) for r in rng.choice((1, 2, 3), size=int(rng.integers(lo, hi + 1)))]
    if len(set(radii)) == 1:
        radii[-1] = 1 + radii[-1] % 3
    return radii


def map_scenario(spec: MapSpec, launch: str, map_dir: Path, max_steps: int = MAX_STEPS
                 ) -> Scenario:
    """The mission of ``spec`` with ``launch`` (``site`` or ``scattered``), as a scenario
    file would give it."""
    si, li = [m.name for m in MAPS].index(spec.name), LAUNCHES.index(launch)
    d = {"name": f"{spec.name}-{launch}", "seed": MAPS_SEED + 10 * si + li,
         "map": {"file": str(Path(map_dir) / f"{spec.name}.map"), "cell_size": spec.cell_size,
                 "pieces": spec.pieces},
         "uavs": [{"id": 0, "radius": 1}], "max_steps": int(max_steps)}
    free = scenario_from_dict(d, source=f"bench maps {spec.name}")     # the map alone
    free_cells = free.width * free.height - len(free.static_obstacles)
    d["uavs"] = [{"id": i, "radius": r} for i, r in enumerate(team(si, li, free_cells))]
    if launch == "site":
        d["launch"] = {"site": [0, 0]}
    return scenario_from_dict(d, source=f"bench maps {spec.name}")


def methods(cfg: MapsConfig) -> tuple[list[Method], list[str]]:
    """The methods to fly and notes (a student that is not there is skipped)."""
    out, notes = [], []
    for name in cfg.methods:
        if name not in METHOD_CHOICES:
            raise ValueError(f"unknown method {name!r}; choose from {', '.join(METHOD_CHOICES)}")
        if name == "student":
            path = Path(cfg.model) if cfg.model is not None else default_model()
            if not path.is_file():
                notes.append(f"no student model at {path}: the student is not flown")
                continue
            try:        # a model of another feature version is refused here, not mid-suite
                from uav_coverage_core.planners.student import StudentPlanner
                StudentPlanner(str(path), intra_op_threads=1, watch=False)
            except Exception as e:                 # noqa: BLE001  (named in the note)
                notes.append(f"the student {path} could not be used ({type(e).__name__}: "
                             f"{e}); it is not flown")
                continue
            out.append(Method("student", "onnx", str(path), label=f"student ({path.name})"))
        else:
            out.append(Method(name, name))
    if not out:
        raise ValueError("no method to fly")
    return out, notes


def _ratios(per: dict, who: str) -> dict:
    keys = [k for k, v in per.items() if who in v]

    def vs(other: str) -> float:
        return geomean(per[k][who]["steps_counted"] / per[k][other]["steps_counted"]
                       for k in keys if other in per[k])

    return {"missions": len(keys), "reached": sum(per[k][who]["reached"] for k in keys),
            "vs_lower_bound": geomean(per[k][who]["steps_counted"] / max(per[k][who]["bound"], 1)
                                      for k in keys),
            "vs_greedy": vs("greedy"), "vs_expert": vs("expert"),
            "violations": sum(per[k][who]["violations"] for k in keys)}


def summarise(results: list[dict]) -> dict:
    per: dict = {}
    for r in results:
        per.setdefault((r["family"], r["map"], r["launch"]), {})[r["method"]] = r
    names = list(dict.fromkeys(r["method"] for r in results))
    families = list(dict.fromkeys(k[0] for k in per))
    return {"families": {f: {m: _ratios({k: v for k, v in per.items() if k[0] == f}, m)
                             for m in names} for f in families},
            "overall": {m: _ratios(per, m) for m in names}}


def report(summary: dict, results: list[dict], cfg: MapsConfig, ms: list[Method],
           notes: list[str], pngs: list[str], wall_s: float) -> str:
    header = ["family", "method", "reached τ", "÷ bound", "÷ greedy", "÷ expert", "violations"]
    rows = []
    for fam, d in list(summary["families"].items()) + [("**overall**", summary["overall"])]:
        for m in ms:
            v = d[m.name]
            rows.append([fam, m.name, f"{v['reached']}/{v['missions']}",
                         fmt(v["vs_lower_bound"], 3), fmt(v["vs_greedy"], 3),
                         fmt(v["vs_expert"], 3), str(v["violations"])])
    per_header = ["map", "launch", "cells", "UAVs (radii)", "bound"] + [m.name for m in ms]
    per_rows, seen = [], {}
    for r in results:
        seen.setdefault((r["map"], r["launch"]), {})[r["method"]] = r
    for (name, launch), by in seen.items():
        any_r = next(iter(by.values()))
        per_rows.append([name, launch, f"{any_r['grid'][0]}x{any_r['grid'][1]}",
                         f"{len(any_r['radii'])} ({''.join(map(str, any_r['radii']))})",
                         str(any_r["bound"])]
                        + [(str(by[m.name]["steps"]) if by[m.name]["reached"] else
                            f"misses ({100 * by[m.name]['final_coverage']:.1f} %)")
                           if m.name in by else "-" for m in ms])
    lines = ["# Maps suite (`uav-coverage bench --suite maps`)", "",
             f"Public MovingAI maps ({', '.join(cfg.maps)}), each flown from one site (the free "
             "cells nearest [0, 0]) and scattered, τ = 0.99, "
             f"{cfg.max_steps} steps allowed; geometric means over missions (a miss counts at "
             "the step limit) of the steps over the lower bound (max(area, travel)), over "
             "greedy and over the expert.", "",
             markdown_table(header, rows), "", "Per mission (steps to τ):", "",
             markdown_table(per_header, per_rows), ""]
    lines += [f"![paths]({p})" for p in pngs] + ([""] if pngs else [])
    lines += [f"note: {n}" for n in notes] + ([""] if notes else [])
    lines.append(f"{len(results)} missions in {wall_s:.0f} s on {cfg.workers} worker process(es).")
    return "\n".join(lines) + "\n"


def _plot(r: dict, out: Path) -> str:
    from ..runner.plots import plot_paths

    w, h = r["grid"]
    cells = lambda m: [[int(x), int(y)] for y, x in zip(*np.nonzero(m))]   # noqa: E731
    name = f"paths_{r['map']}_{r['launch']}_{r['method']}.png"
    plot_paths(w, h, r["trajectories"], out / name, static_obstacles=cells(r["static"]),
               uncovered_free=cells(~r["obstacles"] & ~r["covered_final"]),
               end_step=r["steps_run"],
               title=f"{r['map']} ({r['launch']}), {r['method']}: "
                     + (f"τ at step {r['steps']}" if r["reached"] else "misses τ"))
    return name


def run_maps(out_dir: str | Path, cfg: MapsConfig, say: Callable[[str], None] = print,
             progress: bool = True) -> dict:
    """Fly the suite, write ``REPORT.md``, ``results.json`` and the path figures."""
    specs = {m.name: m for m in MAPS}
    unknown = [m for m in cfg.maps if m not in specs]
    if unknown:
        raise ValueError(f"unknown map {unknown[0]!r}; choose from {', '.join(specs)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ms, notes = methods(cfg)
    plotter = next((m.name for m in ms if m.name == "expert"), ms[0].name)
    jobs, bounds = [], {}
    for name in cfg.maps:
        spec = specs[name]
        for launch in cfg.launches:
            sc = map_scenario(spec, launch, cfg.map_dir, cfg.max_steps)
            for m in ms:
                jobs.append(job(m, sc, "maps", keep_paths=(name in PLOT_MAPS
                                                           and m.name == plotter),
                                map=name, family=spec.family, launch=launch))
            bounds[sc.name] = sc
    t0 = time.perf_counter()
    results = run_jobs(jobs, workers=max(1, cfg.workers), desc="maps", progress=progress)
    wall = time.perf_counter() - t0
    for r in results:       # lower_bound: max(area, travel) (``World.lower_bound``)
        sc = bounds[r["scenario"]]
        r.update(bound=r["lower_bound"], grid=[sc.width, sc.height],
                 radii=[u.radius for u in sc.uavs])
    pngs = [_plot(r, out) for r in results if "trajectories" in r]
    summary = summarise(results)
    summary.update(max_steps=cfg.max_steps, maps=list(cfg.maps), wall_s=wall,
                   methods=[m.name for m in ms])
    text = report(summary, results, cfg, ms, notes, pngs, wall)
    (out / "REPORT.md").write_text(text)
    keys = ("map", "family", "launch", "method", "scenario", "seed", "grid", "radii", "steps",
            "reached", "steps_counted", "max_steps", "bound", "area_bound", "final_coverage",
            "violations", "decision_ms")
    (out / "results.json").write_text(json.dumps(
        {"summary": summary, "runs": [{k: r[k] for k in keys} for r in results]}, indent=1) + "\n")
    say(text)
    return summary
