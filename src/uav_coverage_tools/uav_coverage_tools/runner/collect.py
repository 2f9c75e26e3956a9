"""Collect training episodes headless: random Table II scenarios flown by a teacher, one mission
bag per episode, in the bag format the ROS recorder writes (``bags.writer``).

Each episode runs ``runner.headless.run_mission`` (the same decision loop as ``uav-coverage
run``: every UAV decides on the Snapshot a ROS policy node would rebuild) and records, per
step, ``/swarm/state``, ``/swarm/status`` and one ``/swarm/intents`` per UAV with the values of
every candidate; at the end the final state (empty decision order) and a ``done`` status.
The frontier greedy planner flies the same scenario too (no bag) for the summary's comparison.

Layout of ``out``::

    collect_config.json        the settings; a resumed run must use the same ones
    collect_summary.json       totals over every finished episode
    episodes/ep_00042/         a rosbag2 bag (metadata.yaml, ep_00042.mcap) and episode.json

An episode is done only once its bag is closed and ``episode.json`` (written last, atomically)
is there; a folder without it is deleted and flown again, so an interrupted collection resumes
where it stopped and gives the same bags it would have given in one go.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, fields
from multiprocessing import get_context
from pathlib import Path
from typing import Optional

import numpy as np

from uav_coverage_core.planners.base import ActionValues, Decision, Planner
from uav_coverage_core.scenario.generator import (MAP_FAMILIES, TABLE2_RADII, TABLE2_SIDES, TABLE2_UAVS,
                                  family_scenario, random_scenario, team_range)
from uav_coverage_core.scenario.model import Scenario
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.snapshot import Snapshot
from uav_coverage_core.world.world import World

CONFIG_FILE = "collect_config.json"
SUMMARY_FILE = "collect_summary.json"
EPISODE_FILE = "episode.json"
EPISODES_DIR = "episodes"
# low-discrepancy sequences pick which episodes get what: shares hold closely at any count
_PHI = (math.sqrt(5) - 1) / 2
_SHARE_STEPS = {"dynamic": _PHI, "events": math.sqrt(2) - 1, "static": math.sqrt(3) - 1,
                "maps": math.sqrt(5) - 2}


MAP_FAMILY_NAMES = tuple(MAP_FAMILIES)


@dataclass(frozen=True)
class CollectConfig:
    """What a collection flies. Shares are fractions [0, 1] of the episodes.

    teacher:       planner name (``planners.registry``) that decides and scores.
    seed:          collection seed; episode i's scenario seed is drawn from (seed, i).
    dynamic_share: episodes with dynamic obstacles.
    events_share:  episodes with a UAV failure, a join, or both.
    static_share:  episodes with a few static obstacle walls.
    map_share:     episodes drawn from the map families instead (``generator.MAP_FAMILIES``:
                   rooms, mazes, aisles, random obstacles, launched from one site or
                   scattered; the other shares apply to the rest).
    sides, radii, uavs, max_steps: the scenario ranges (Table II by default).
    compare_greedy: also fly the greedy planner on each scenario (for the summary).
    """

    teacher: str = "expert"
    seed: int = 0
    dynamic_share: float = 0.3
    events_share: float = 0.3
    static_share: float = 0.2
    map_share: float = 0.0
    sides: tuple[int, ...] = TABLE2_SIDES
    radii: tuple[int, ...] = TABLE2_RADII
    uavs: tuple[int, int] = TABLE2_UAVS
    max_steps: int = 300
    compare_greedy: bool = True

    def __post_init__(self):
        for name in ("dynamic_share", "events_share", "static_share", "map_share"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be a fraction in [0, 1], got {v}")
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")
        if self.max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {self.max_steps}")
        object.__setattr__(self, "uavs", team_range(self.uavs))

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict) -> "CollectConfig":
        names = {f.name for f in fields(cls)}
        return cls(**{k: tuple(v) if isinstance(v, list) else v
                      for k, v in data.items() if k in names})


def _share(index: int, share: float, kind: str) -> bool:
    return ((index + 0.5) * _SHARE_STEPS[kind]) % 1.0 < share


def episode_scenario(cfg: CollectConfig, index: int) -> Scenario:
    """Episode ``index``'s scenario: a pure function of the config and the index."""
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, index, 0xC011]))
    scenario_seed = int(rng.integers(2**31 - 1))
    if _share(index, cfg.map_share, "maps"):
        family = MAP_FAMILY_NAMES[int(rng.integers(len(MAP_FAMILY_NAMES)))]
        return family_scenario(family, scenario_seed, name=f"collect-{cfg.seed}-ep{index:05d}")
    events = _share(index, cfg.events_share, "events")
    kind = int(rng.integers(3)) if events else -1       # 0 fail, 1 join, 2 both
    return random_scenario(scenario_seed, static=_share(index, cfg.static_share, "static"),
                           dynamic=_share(index, cfg.dynamic_share, "dynamic"),
                           fail=kind in (0, 2), join=kind in (1, 2), sides=cfg.sides,
                           radii=cfg.radii, uavs=cfg.uavs, max_steps=cfg.max_steps,
                           name=f"collect-{cfg.seed}-ep{index:05d}")


class TimedPlanner(Planner):
    """Wraps a planner and keeps each UAV's last ``score`` wall time [ms]."""

    def __init__(self, inner: Planner):
        self.inner = inner
        self.name = inner.name
        self.last_ms: dict[int, float] = {}

    def reset(self, seed: int = 0) -> None:
        self.inner.reset(seed)

    def score(self, snap: Snapshot, uav_id: int, claimed) -> ActionValues:
        t0 = time.perf_counter()
        values = self.inner.score(snap, uav_id, claimed)
        self.last_ms[uav_id] = (time.perf_counter() - t0) * 1e3
        return values


def dead_agents(world: World) -> list[dict]:
    """The failed UAVs as AgentStates entries (``msg_codec.states_fields``'s ``all_agents``)."""
    w = world.width
    return [{"id": u.id, "x": u.cell[0], "y": u.cell[1], "radius": u.radius, "alive": False,
             "path": [c[1] * w + c[0] for c in u.path]} for u in world.uavs.values() if not u.alive]


class EpisodeRecorder:
    """Writes a headless mission into a bag: pass ``on_decide`` to ``run_mission``, then call
    ``finish(world)``."""

    def __init__(self, bag, timer: TimedPlanner):
        self.bag, self.timer = bag, timer
        self.decisions = 0
        self.rows = 0
        self._prev: dict[int, tuple] = {}
        self._round_t = time.perf_counter()

    def _round(self, world: World) -> tuple[list[int], float]:
        rejected = [uid for uid, cell in self._prev.items()
                    if uid in world.uavs and world.uavs[uid].path[-1] != cell]
        now = time.perf_counter()
        ms, self._round_t = (now - self._round_t) * 1e3, now
        return rejected, ms

    def _status(self, world: World, done: bool) -> None:
        rejected, ms = self._round(world)
        self.bag.write_status(world.step, world.coverage_history[-1], world.threshold,
                              steps_to_threshold=world.steps_to_threshold(),
                              reached=world.reached, done=done, alive=world.alive_ids(),
                              rejected=rejected, round_time_ms=ms)

    def on_decide(self, world: World, snap: Snapshot, decisions: dict[int, Decision]) -> None:
        self.bag.write_states(snap, dead=dead_agents(world))
        self._status(world, done=False)
        for uid, d in decisions.items():            # decision order = arrival order
            self.bag.write_intent(snap.step, d.values, d.cell,
                                  decision_time_ms=self.timer.last_ms.get(uid, 0.0))
            self.rows += len(d.values.cells)
        self.decisions += len(decisions)
        self._prev = {uid: d.cell for uid, d in decisions.items()}

    def finish(self, world: World) -> None:
        self.bag.write_states(snapshot_roundtrip(world.snapshot()), dead=dead_agents(world),
                              deciding=False)
        self._status(world, done=True)


_PLANNERS: dict[str, Planner] = {}   # one planner per name per process (models load once)


def _planner(name: str) -> Planner:
    from uav_coverage_core.planners.registry import make_planner

    if name not in _PLANNERS:
        _PLANNERS[name] = make_planner(name)
    return _PLANNERS[name]


def _steps_or_run(data: dict) -> int:
    return data["steps"] if data["steps"] is not None else data["steps_run"]


def episode_dir(out: Path, index: int) -> Path:
    return Path(out) / EPISODES_DIR / f"ep_{index:05d}"


def load_episode(folder: Path, index: int) -> Optional[dict]:
    """The episode's ``episode.json`` if the episode is done (marker valid, bag closed)."""
    try:
        data = json.loads((folder / EPISODE_FILE).read_text())
    except (OSError, ValueError):
        return None
    ok = isinstance(data, dict) and data.get("index") == index
    return data if ok and (folder / "metadata.yaml").is_file() else None


def record_episode(cfg: CollectConfig, index: int, out: str | Path) -> dict:
    """Fly and record episode ``index`` into ``out/episodes/ep_<index>``; returns (and writes,
    last) its ``episode.json`` data. A leftover partial folder is replaced."""
    from uav_coverage_core.bags.writer import MissionBagWriter
    from .headless import run_mission, summary

    t0 = time.perf_counter()
    folder = episode_dir(Path(out), index)
    if folder.exists():
        shutil.rmtree(folder)
    scenario = episode_scenario(cfg, index)
    timer = TimedPlanner(_planner(cfg.teacher))
    custom = {"episode": str(index), "teacher": cfg.teacher, "collect_seed": str(cfg.seed),
              "scenario": json.dumps(scenario.to_dict(), separators=(",", ":"))}
    with MissionBagWriter(folder, custom_data=custom) as bag:
        rec = EpisodeRecorder(bag, timer)
        result = run_mission(scenario, timer, on_decide=rec.on_decide)
        rec.finish(result.world)
        counts = dict(bag.counts)
    teacher = summary(result)
    if cfg.compare_greedy and cfg.teacher != "greedy":
        greedy = summary(run_mission(scenario, _planner("greedy")))
    elif cfg.teacher == "greedy":
        greedy = teacher
    else:
        greedy = None                           # --no-greedy: not flown, nothing to compare
    data = {
        "index": index, "scenario": scenario.name, "scenario_seed": scenario.seed,
        "grid": [scenario.width, scenario.height], "uavs": len(scenario.uavs),
        "radii": [u.radius for u in scenario.uavs],
        "dynamic": scenario.dynamic.active, "static": bool(scenario.static_obstacles),
        "events_planned": len(scenario.events),
        "events": [dict(e) for e in teacher["events_log"]], "teacher": cfg.teacher,
        "steps": teacher["steps"], "steps_run": teacher["steps_run"],
        "reached": teacher["reached"], "final_coverage": teacher["final_coverage"],
        "lower_bound": teacher["lower_bound"],
        "violations": int(sum(teacher["violations"].values())),
        "greedy": None if greedy is None else {
            "steps": greedy["steps"], "steps_run": greedy["steps_run"],
            "reached": greedy["reached"]},
        "decisions": rec.decisions, "rows": rec.rows, "messages": counts,
        "wall_s": round(time.perf_counter() - t0, 3),
    }
    tmp = folder / (EPISODE_FILE + ".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    os.replace(tmp, folder / EPISODE_FILE)       # the done marker appears whole or not at all
    return data


def _job(cfg_dict: dict, index: int, out: str) -> dict:
    return record_episode(CollectConfig.from_dict(cfg_dict), index, out)


def _check_config(out: Path, cfg: CollectConfig) -> None:
    path = out / CONFIG_FILE
    if path.exists():
        try:
            have = json.loads(path.read_text())
        except ValueError as e:
            raise ValueError(f"{path} is not valid JSON ({e}); delete it or use a new --out")
        diff = {k: (have.get(k), v) for k, v in cfg.to_dict().items() if have.get(k) != v}
        if diff:
            said = ", ".join(f"{k}: {a!r} there, {b!r} now" for k, (a, b) in diff.items())
            raise ValueError(f"{out} was collected with other settings ({said}); resume with "
                             "the same settings or give a new --out")
    else:
        out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(cfg.to_dict(), indent=1) + "\n")


def collect(out: str | Path, cfg: CollectConfig, episodes: int, *, jobs: int = 1,
            progress: bool = True) -> dict:
    """Record episodes ``0..episodes-1`` into ``out`` (skipping those already done) with
    ``jobs`` worker processes; write and return the summary (``summarize``) plus ``ran``:
    the indices flown by this call."""
    if episodes < 1 or jobs < 1:
        raise ValueError(f"episodes and jobs must be >= 1, got {episodes} and {jobs}")
    out = Path(out)
    _check_config(out, cfg)
    _planner(cfg.teacher)          # fail here, not in every worker, when it cannot be made
    pending = [i for i in range(episodes) if load_episode(episode_dir(out, i), i) is None]
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=episodes, initial=episodes - len(pending), unit="ep",
                   desc=f"collect {cfg.teacher}", file=sys.stderr, dynamic_ncols=True)
    ran: list[int] = []

    def done(data: dict) -> None:
        ran.append(data["index"])
        if bar is not None:
            bar.update(1)
            bar.set_postfix(rows=data["rows"], steps=_steps_or_run(data), refresh=False)

    try:
        if jobs == 1 or len(pending) <= 1:
            for i in pending:
                done(record_episode(cfg, i, out))
        else:
            with ProcessPoolExecutor(max_workers=min(jobs, len(pending)),
                                     mp_context=get_context("spawn")) as pool:
                futures = {pool.submit(_job, cfg.to_dict(), i, str(out)): i for i in pending}
                try:
                    for fut in as_completed(futures):
                        try:
                            done(fut.result())
                        except Exception as e:
                            raise RuntimeError(f"episode {futures[fut]} failed: {e}") from e
                except BaseException:
                    pool.shutdown(wait=True, cancel_futures=True)
                    raise
    finally:
        if bar is not None:
            bar.close()
    data = summarize(out, episodes)
    data["ran"] = sorted(ran)
    data["run_wall_s"] = round(time.perf_counter() - t0, 3)
    return data


def _mean(xs) -> Optional[float]:
    xs = list(xs)
    return float(np.mean(xs)) if xs else None


def summarize(out: str | Path, episodes: int) -> dict:
    """Totals over the finished episodes among ``0..episodes-1``; written to
    ``collect_summary.json``. Steps are steps to tau, or the steps flown when tau was not
    reached; ``ratio`` = mean teacher steps / mean greedy steps on the same scenarios."""
    out = Path(out)
    cfg = json.loads((out / CONFIG_FILE).read_text())
    eps = [d for i in range(episodes) if (d := load_episode(episode_dir(out, i), i))]
    teacher = [_steps_or_run(d) for d in eps]
    compared = [d for d in eps if d.get("greedy")]     # episodes collected with --no-greedy lack it
    pairs = [(_steps_or_run(d), _steps_or_run(d["greedy"])) for d in compared]
    ratios = [t / g for t, g in pairs if t > 0 and g > 0]
    mt, mg = _mean(teacher), _mean(g for _, g in pairs)
    mc = _mean(t for t, _ in pairs)
    data = {
        "config": cfg, "episodes": len(eps), "episodes_requested": episodes,
        "missing": [i for i in range(episodes) if not any(d["index"] == i for d in eps)],
        "decisions": sum(d["decisions"] for d in eps), "rows": sum(d["rows"] for d in eps),
        "teacher_steps_mean": mt, "greedy_steps_mean": mg,
        "greedy_compared": len(compared),
        "ratio": (mc / mg) if mc and mg else None,
        "ratio_geomean": float(np.exp(np.mean(np.log(ratios)))) if ratios else None,
        "teacher_reached": sum(bool(d["reached"]) for d in eps),
        "greedy_reached": sum(bool(d["greedy"]["reached"]) for d in compared),
        "violations": sum(d["violations"] for d in eps),
        "with_dynamic": sum(bool(d["dynamic"]) for d in eps),
        "with_static": sum(bool(d["static"]) for d in eps),
        "with_events": sum(bool(d["events_planned"]) for d in eps),
        "events_happened": sum(len(d["events"]) for d in eps),
        "episode_wall_s_mean": _mean(d["wall_s"] for d in eps),
    }
    (out / SUMMARY_FILE).write_text(json.dumps(data, indent=1) + "\n")
    return data


def report(data: dict) -> str:
    """The printed summary."""
    def f(v, fmt="{:.1f}"):
        return "n/a" if v is None else fmt.format(v)

    cfg = data["config"]
    lines = [
        f"episodes: {data['episodes']}/{data['episodes_requested']} done"
        + (f" ({len(data['ran'])} flown now)" if "ran" in data else ""),
        f"rows: {data['rows']} (decisions x candidates; {data['decisions']} decisions)",
        f"teacher {cfg['teacher']}: {f(data['teacher_steps_mean'])} steps/episode "
        f"(reached tau in {data['teacher_reached']}); "
        + (f"greedy: {f(data['greedy_steps_mean'])} (reached {data['greedy_reached']} of "
           f"{data.get('greedy_compared', data['episodes'])} flown); "
           f"ratio {f(data['ratio'], '{:.3f}')} "
           f"(geometric mean {f(data['ratio_geomean'], '{:.3f}')})"
           if data['greedy_steps_mean'] is not None else "greedy: not flown (--no-greedy)"),
        f"with dynamic obstacles: {data['with_dynamic']}, static: {data['with_static']}, "
        f"failures/joins: {data['with_events']}; violations: {data['violations']}",
    ]
    return "\n".join(lines)
