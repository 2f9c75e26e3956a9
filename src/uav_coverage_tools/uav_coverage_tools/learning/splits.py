"""The split of training episodes and what a set of them holds.

The split is by episode (no episode's rows in two splits), seeded (``split_episodes``);
``summarize`` counts the rows, candidates and dropped rows of some episodes per grid side,
team size and teacher source; ``model_summary`` is the short form kept in checkpoints and in
the ONNX metadata.
"""
from __future__ import annotations

import math
from collections import Counter
from typing import Sequence

import numpy as np

from uav_coverage_core.features.encoder import FEATURE_VERSION

from .dataset import DROP_REASONS, SPLITS, EncodedEpisode


def split_counts(n: int, val_fraction: float, test_fraction: float) -> tuple[int, int, int]:
    """(train, val, test) episode counts: rounded shares (20 at 0.2 / 0.15 -> 13, 4, 3), at
    least one training episode, and one for validation when there are two or more."""
    n_val = int(math.floor(n * val_fraction + 0.5))
    n_test = int(math.floor(n * test_fraction + 0.5))
    if n >= 2 and val_fraction > 0:
        n_val = max(n_val, 1)
    while n_val + n_test > n - 1 and (n_val or n_test):
        if n_test >= n_val and n_test > 0:
            n_test -= 1
        else:
            n_val -= 1
    return n - n_val - n_test, n_val, n_test


def split_episodes(ids: Sequence[str], val_fraction: float, test_fraction: float,
                   seed: int) -> dict[str, list[str]]:
    """``{"train", "val", "test": [episode id, ...]}``: a seeded permutation of the sorted ids
    cut by ``split_counts``; each id lands in exactly one split."""
    if len(ids) != len(set(ids)):
        raise ValueError("episode ids must be unique")
    ids = sorted(ids)
    _, n_val, n_test = split_counts(len(ids), val_fraction, test_fraction)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5B117]))
    perm = rng.permutation(len(ids))
    order = [ids[i] for i in perm]
    return {"val": sorted(order[:n_val]), "test": sorted(order[n_val:n_val + n_test]),
            "train": sorted(order[n_val + n_test:])}


def summarize(episodes: Sequence[EncodedEpisode]) -> dict:
    """What a set of episodes holds: rows (decisions), candidates, dropped rows per reason,
    rows and episodes per grid side G and per team size, rows per teacher source."""
    dropped = Counter({k: 0 for k in DROP_REASONS})
    per_grid: dict[str, dict] = {}
    per_team: dict[str, int] = {}
    sources: Counter = Counter()
    kinds: Counter = Counter()
    for ep in episodes:
        dropped.update(ep.meta.get("dropped", {}))
        kinds[ep.meta.get("kind", "teacher")] += 1
        if ep.rows:
            g = per_grid.setdefault(str(ep.grid), {"episodes": 0, "rows": 0})
            g["episodes"] += 1
            g["rows"] += ep.rows
            team = int(np.diff(ep.agent_off).max())
            per_team[str(team)] = per_team.get(str(team), 0) + 1
        for idx, count in zip(*np.unique(ep.source, return_counts=True)):
            sources[ep.sources[int(idx)]] += int(count)
    return {"episodes": len(episodes), "episodes_with_rows": sum(e.rows > 0 for e in episodes),
            "rows": int(sum(e.rows for e in episodes)),
            "candidates": int(sum(len(e.targets) for e in episodes)),
            "dropped": dict(dropped),
            "per_grid": dict(sorted(per_grid.items(), key=lambda kv: int(kv[0]))),
            "team_sizes": dict(sorted(per_team.items(), key=lambda kv: int(kv[0]))),
            "teacher_sources": dict(sorted(sources.items())), "kinds": dict(sorted(kinds.items())),
            "feature_version": FEATURE_VERSION}


def model_summary(data_summary: dict, dagger_eps: Sequence[EncodedEpisode], teacher: str,
                  rounds: int) -> dict:
    """The short training-data summary stored in checkpoints and in the ONNX metadata:
    ``data_summary`` (``{"data", "split", "train"/"val"/"test": summarize(...)}``) less the
    episode lists, plus the DAgger rounds and what they added."""
    keep = ("episodes", "rows", "candidates", "per_grid", "team_sizes", "teacher_sources",
            "dropped")
    out = {"data": data_summary["data"], "feature_version": FEATURE_VERSION,
           **{s: {k: data_summary[s][k] for k in keep} for s in SPLITS}}
    added = summarize(dagger_eps)
    out["dagger"] = {"rounds": rounds, "teacher": teacher, "episodes": added["episodes"],
                     "rows": added["rows"]}
    return out
