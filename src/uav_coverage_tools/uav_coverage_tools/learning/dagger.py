"""DAgger rounds: the student flies fresh scenarios, the teacher labels every state it visited.

Round k (``collect_round``): the best model of round k-1 (torch, eval mode, the same encoder
and Q mapping as ``planners.student.StudentPlanner``) flies ``args.dagger_episodes`` random
Table II scenarios (``scenario.generator.random_scenario``, ``rollout_scenarios``) whose
seeds come from (``args.dagger_seed``, k, i) and are never a training episode's seed. At
every step each UAV decides in the chain as on board; the teacher (``make_planner(teacher)``,
reset with the scenario's seed) scores the same snapshot with the same earlier claims (the
student's), and the step is recorded with ``runner.collect.EpisodeRecorder`` in the format
``collect`` writes: the intents carry the teacher's values and the cell the student took, so
``bags.reader.iter_decisions`` gives the student's states with the teacher's targets. Layout::

    RUN/dagger/round_XX/episodes/ep_YYYYY/   a bag and episode.json (written last: done)
    RUN/dagger/round_XX/round.json           the round's totals (written last: round done)

An interrupted round resumes: finished episodes are kept, a partial one is flown again.
"""
from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path
from typing import Iterable

import numpy as np
import torch

from uav_coverage_core.features.onnx_io import Q_SCALE
from uav_coverage_core.planners.base import ActionValues, Decision, Planner
from uav_coverage_core.planners.plan_tracker import PlanTracker
from uav_coverage_core.planners.student import StudentPlanner
from uav_coverage_core.world.grid import Cell
from uav_coverage_core.world.snapshot import Snapshot
from . import dataset as ds
from .config import TrainArgs
from .model import StudentNet

DAGGER_DIR = "dagger"
ROUND_FILE = "round.json"
EPISODE_FILE = "episode.json"
MAX_REDRAWS = 1000      # draws per DAgger episode before the team-size filter gives up


class TorchStudentPlanner(Planner):
    """The student network in torch (eval mode): ``StudentPlanner``'s inputs and Q mapping
    (scaled output clipped to [0, 1], times ``Q_SCALE``) without an ONNX export."""

    name = "student"

    def __init__(self, model: StudentNet, device: str = "cpu"):
        self.model = model.eval()
        self.device = device
        self.plan = PlanTracker(model.config.plan_kind)
        self.uses_plan = "plan_steps" not in model.config.dropped_actions

    def reset(self, seed: int = 0) -> None:
        self.plan.reset()

    def score(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> ActionValues:
        inputs, cells = StudentPlanner.encode_inputs(snap, uav_id, claimed,
                                                     self.plan if self.uses_plan else None)
        with torch.no_grad():
            q = self.model(**{k: torch.from_numpy(v).to(self.device)
                              for k, v in inputs.items()})[0, :len(cells)].cpu().numpy()
        scores = np.clip(np.nan_to_num(q.astype(np.float64), nan=0.0), 0.0, 1.0) * Q_SCALE
        return ActionValues(uav_id, tuple(cells), tuple(float(s) for s in scores),
                            ("",) * len(cells), self.name)


def round_dir(run: str | Path, k: int) -> Path:
    return Path(run) / DAGGER_DIR / f"round_{k:02d}"


def used_scenario_seeds(episodes: Iterable[ds.EncodedEpisode]) -> set[int]:
    """The scenario seeds of episodes whose bags name their scenario."""
    return {int(e.meta["scenario_seed"]) for e in episodes
            if e.meta.get("scenario_seed") is not None}


def rollout_scenarios(args: TrainArgs, k: int, used: set[int]) -> list:
    """Round ``k``'s scenarios: episode i's seed and kind drawn from (dagger_seed, k, i); the
    seeds distinct and none in ``used``; one that starts with a team size in ``exclude_uavs``
    is drawn again from the same stream (without exclusions the first draw is kept). With
    ``dagger_mix`` the episodes get dynamic obstacles, static walls and failures/joins at
    ``collect``'s default shares; ``dagger_map_share`` of them are drawn from the map
    families instead (``generator.MAP_FAMILIES``)."""
    from ..runner.collect import MAP_FAMILY_NAMES, CollectConfig
    from uav_coverage_core.scenario.generator import family_scenario, random_scenario

    shares = CollectConfig()
    out, taken = [], set(used)
    leave = set(args.exclude_uavs)
    for i in range(args.dagger_episodes):
        rng = np.random.default_rng(np.random.SeedSequence([args.dagger_seed, k, i, 0xDA66]))
        for _ in range(MAX_REDRAWS):
            s = int(rng.integers(2**31 - 1))
            while s in taken:
                s = (s + 1) % (2**31 - 1)
            u = rng.random(6)
            mix = args.dagger_mix
            events = mix and u[2] < shares.events_share
            kind = int(u[3] * 3) if events else -1                 # 0 fail, 1 join, 2 both
            if u[4] < args.dagger_map_share:
                family = MAP_FAMILY_NAMES[int(u[5] * len(MAP_FAMILY_NAMES))]
                sc = family_scenario(family, s, name=f"dagger-r{k:02d}-ep{i:05d}")
            else:
                sc = random_scenario(s, static=mix and u[0] < shares.static_share,
                                     dynamic=mix and u[1] < shares.dynamic_share,
                                     fail=kind in (0, 2), join=kind in (1, 2),
                                     sides=args.dagger_sides, uavs=args.dagger_uavs,
                                     max_steps=args.dagger_max_steps,
                                     name=f"dagger-r{k:02d}-ep{i:05d}")
            if len(sc.uavs) not in leave:        # a left-out team size: draw again
                break
        else:
            raise ValueError(f"no DAgger scenario without {sorted(leave)} UAVs in "
                             f"{MAX_REDRAWS} draws: exclude fewer team sizes")
        taken.add(s)
        out.append(sc)
    return out


def label_with_teacher(teacher: Planner, snap: Snapshot,
                       decisions: dict[int, Decision]) -> dict[int, Decision]:
    """The student's decisions with the teacher's values of the same snapshot and claims:
    UAV i's values are ``teacher.score(snap, i, cells the UAVs before i took)``."""
    claimed: dict[int, Cell] = {}
    out: dict[int, Decision] = {}
    for uid, d in decisions.items():                 # decision order
        out[uid] = Decision(uid, d.cell, teacher.score(snap, uid, dict(claimed)))
        claimed[uid] = d.cell
    return out


def fly_and_label(scenario, student: Planner, teacher: Planner, folder: Path,
                  custom: dict[str, str]) -> dict:
    """Fly ``scenario`` with ``student``, label every decision with ``teacher``, record the
    bag in ``folder`` (replaced if present); returns the episode's totals (episode.json)."""
    from uav_coverage_core.bags.writer import MissionBagWriter
    from ..runner.collect import EpisodeRecorder, TimedPlanner
    from ..runner.headless import run_mission, summary

    if folder.exists():
        shutil.rmtree(folder)
    timer = TimedPlanner(teacher)
    timer.reset(scenario.seed)
    with MissionBagWriter(folder, custom_data=custom) as bag:
        rec = EpisodeRecorder(bag, timer)
        result = run_mission(scenario, student, on_decide=lambda world, snap, decisions:
                             rec.on_decide(world, snap, label_with_teacher(timer, snap,
                                                                           decisions)))
        rec.finish(result.world)
    s = summary(result)
    return {"scenario": scenario.name, "scenario_seed": scenario.seed,
            "grid": [scenario.width, scenario.height], "uavs": len(scenario.uavs),
            "student_steps": s["steps"], "steps_run": s["steps_run"], "reached": s["reached"],
            "final_coverage": s["final_coverage"], "lower_bound": s["lower_bound"],
            "violations": int(sum(s["violations"].values())), "decisions": rec.decisions}


def collect_round(run: str | Path, k: int, model: StudentNet, args: TrainArgs,
                  used_seeds: set[int]) -> dict:
    """Fly and label DAgger round ``k`` (skipping what is done already); returns round.json's
    data: episodes, rows, how the student did (reached tau, mean steps)."""
    from uav_coverage_core.planners.registry import make_planner

    out = round_dir(run, k)
    done_file = out / ROUND_FILE
    if done_file.is_file():
        return json.loads(done_file.read_text())
    teacher = make_planner(args.teacher)
    student = TorchStudentPlanner(model, args.device)
    scenarios = rollout_scenarios(args, k, used_seeds)
    eps = []
    from tqdm import tqdm
    bar = tqdm(scenarios, desc=f"DAgger round {k}", unit="ep", file=sys.stderr,
               dynamic_ncols=True, disable=not args.progress)
    for i, scenario in enumerate(bar):
        folder = out / "episodes" / f"ep_{i:05d}"
        marker = folder / EPISODE_FILE
        if marker.is_file() and (folder / "metadata.yaml").is_file():
            eps.append(json.loads(marker.read_text()))
            continue
        custom = {"kind": "dagger", "round": str(k), "episode": str(i),
                  "teacher": args.teacher, "student": "best.pt of round %d" % (k - 1),
                  "scenario": json.dumps(scenario.to_dict(), separators=(",", ":"))}
        data = {"index": i, **fly_and_label(scenario, student, teacher, folder, custom)}
        ds.write_json(marker, data)
        eps.append(data)
    steps = [e["student_steps"] if e["reached"] else e["steps_run"] for e in eps]
    info = {"round": k, "teacher": args.teacher, "episodes": len(eps),
            "rows": sum(e["decisions"] for e in eps),
            "reached": sum(bool(e["reached"]) for e in eps),
            "student_steps_mean": float(np.mean(steps)) if steps else None,
            "violations": sum(e["violations"] for e in eps),
            "seeds": [sc.seed for sc in scenarios]}
    ds.write_json(done_file, info)
    return info


def load_round(run: str | Path, k: int, args: TrainArgs) -> list[ds.EncodedEpisode]:
    """Round ``k``'s episodes, encoded (cached under the round's folder); ids are prefixed
    ``dagger/round_XX/`` so they never clash with the training data's."""
    folder = round_dir(run, k)
    if not (folder / ROUND_FILE).is_file():
        raise FileNotFoundError(f"DAgger round {k} of {run} is not complete ({folder / ROUND_FILE}"
                                " missing)")
    eps = ds.load_episodes(folder, folder / ds.DEFAULT_CACHE, progress=False,
                           plan_kind=args.plan_kind)
    for e in eps:
        e.episode_id = f"{DAGGER_DIR}/{folder.name}/{e.episode_id}"
    return eps
