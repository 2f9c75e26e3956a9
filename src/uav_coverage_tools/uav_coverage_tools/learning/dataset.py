"""Training data: mission bags -> decision rows -> encoded samples with the teacher's targets.

Numpy only (no torch). Episodes and which bag of each is read: ``learning.episodes``.
An episode's rows (``iter_decisions``: snapshot, UAV,
earlier claims, the teacher's ``ActionValues``, the chosen cell) are encoded with the one
encoder (``features.encode``, as the policy node does) and their targets aligned to the
encoder's candidate order (the rows of an episode are encoded in order, with one
``PlanTracker`` replaying the mission's lane plan, as the flying student keeps it):

- the teacher's cells in the same order: taken as they are;
- the same cells in another order: reordered to the encoder's;
- other cells (a bag from another grid rule or a corrupt intent): the row is dropped and
  counted (``candidates_differ``), as are rows with scores outside [0, 100] or not finite
  (``bad_scores``) and rows whose UAV has no candidate (``no_candidates``).

Each episode is cached as one ``.npz`` (``cache_path``: ``CACHE/v<feature version>[-<plan
kind>]/<episode id, "/" -> "__">.npz``; CACHE defaults to ``DATA/.feature_cache``), keyed by
the bag files' names, sizes and mtimes, the feature version, the lane plan's kind
(``PlanTracker``: ``-flown`` beside the default) and this layout's version, so a rerun skips the
bag reading and encoding. The spatial maps are binary and stored bit-packed.
The split by episode and the data summaries: ``learning.splits``.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Optional, Sequence

import numpy as np

from uav_coverage_core.features.batch import Batch, collate
from uav_coverage_core.features.encoder import FEATURE_VERSION, Features, encode
from uav_coverage_core.features.onnx_io import ACTION_FEATURES, AGENT_FEATURES, SPATIAL_CHANNELS
from uav_coverage_core.planners.base import ActionValues
from uav_coverage_core.planners.plan_tracker import DEFAULT_TRACKER_KIND, PlanTracker
from uav_coverage_core.world.grid import Cell
# re-exported: training, DAgger and the tests find episodes through this module
from .episodes import (RUN_BAG, RUN_TEACHER_BAGS, episode_id, find_episodes,  # noqa: F401
                       is_run_folder, mission_source)

CACHE_VERSION = 3    # 2: the lane plan counts a move towards the next waypoint as following it;
#                    3: the flown plan is chosen by flights that track advice, greedy has costs,
#                    and kept (not flown again) when a UAV goes off its route
DEFAULT_CACHE = ".feature_cache"     # under the data folder (hidden: find_bags skips it)
DROP_REASONS = ("candidates_differ", "bad_scores", "no_candidates")
SPLITS = ("train", "val", "test")
SCORE_TOLERANCE = 1e-6               # [Q] scores this far outside [0, 100] are clipped


def align_targets(cells: Sequence[Cell], values: ActionValues) -> Optional[np.ndarray]:
    """The teacher's scores in the order of ``cells`` (the encoder's candidates), or None when
    the teacher scored another set of cells."""
    if tuple(values.cells) == tuple(cells):
        return np.asarray(values.scores, dtype=np.float64)
    if len(values.cells) != len(cells):
        return None
    by_cell = dict(zip((tuple(c) for c in values.cells), values.scores))
    if len(by_cell) != len(cells) or any(tuple(c) not in by_cell for c in cells):
        return None
    return np.asarray([by_cell[tuple(c)] for c in cells], dtype=np.float64)


@dataclass
class EncodedEpisode:
    """The encoded rows of one episode (R rows, all on one grid of side ``grid``).

    spatial:  (R, ceil(6 G G / 8)) uint8, each row's (6, G, G) maps bit-packed (np.packbits).
    agents:   (sum N, 8) float32, row r's agents at ``agent_off[r]:agent_off[r + 1]``.
    actions:  (sum K, 15) float32, row r's candidates at ``action_off[r]:action_off[r + 1]``;
              ``cells`` (sum K, 2) int32 [grid cells] and ``targets`` (sum K,) float32 teacher
              Q in [0, 100] line up with them.
    global_ctx (R, 6) float32; stay_index (R,) int64 (-1: none); coverage (R,) float32 C(t);
    step, uav_id (R,) int64; source (R,) int64 index into ``sources``.
    meta: episode id, path, fingerprint, width/height, dropped rows per reason, ...
    """

    episode_id: str
    grid: int
    spatial: np.ndarray
    agents: np.ndarray
    agent_off: np.ndarray
    actions: np.ndarray
    action_off: np.ndarray
    cells: np.ndarray
    targets: np.ndarray
    global_ctx: np.ndarray
    stay_index: np.ndarray
    coverage: np.ndarray
    step: np.ndarray
    uav_id: np.ndarray
    source: np.ndarray
    sources: tuple[str, ...]
    meta: dict = field(default_factory=dict)

    ARRAYS = ("spatial", "agents", "agent_off", "actions", "action_off", "cells", "targets",
              "global_ctx", "stay_index", "coverage", "step", "uav_id", "source")

    @property
    def rows(self) -> int:
        return int(len(self.stay_index))

    def features(self, r: int) -> Features:
        """Row ``r`` as the ``Features`` the encoder gave (bit-exact)."""
        g = self.grid
        n = SPATIAL_CHANNELS * g * g
        spatial = np.unpackbits(self.spatial[r], count=n).reshape(SPATIAL_CHANNELS, g, g)
        a0, a1 = self.agent_off[r], self.agent_off[r + 1]
        k0, k1 = self.action_off[r], self.action_off[r + 1]
        return Features(spatial=spatial.astype(np.float32), agents=self.agents[a0:a1].copy(),
                        agent_mask=np.ones(a1 - a0, dtype=bool),
                        actions=self.actions[k0:k1].copy(),
                        action_mask=np.ones(k1 - k0, dtype=bool),
                        global_ctx=self.global_ctx[r].copy(),
                        cells=tuple((int(x), int(y)) for x, y in self.cells[k0:k1]),
                        stay_index=int(self.stay_index[r]), coverage=float(self.coverage[r]))

    def target(self, r: int) -> np.ndarray:
        return self.targets[self.action_off[r]:self.action_off[r + 1]]

    def save(self, path: Path) -> None:
        """Write the episode as one .npz (atomically: a temp file moved into place)."""
        buf = io.BytesIO()
        np.savez_compressed(buf, **{k: getattr(self, k) for k in self.ARRAYS},
                            header=np.asarray(json.dumps({
                                "episode_id": self.episode_id, "grid": self.grid,
                                "sources": list(self.sources), "meta": self.meta})))
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
        tmp.write_bytes(buf.getvalue())
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: Path) -> "EncodedEpisode":
        with np.load(path, allow_pickle=False) as z:
            head = json.loads(str(z["header"]))
            arrays = {k: z[k] for k in cls.ARRAYS}
        return cls(head["episode_id"], int(head["grid"]), sources=tuple(head["sources"]),
                   meta=head["meta"], **arrays)


# per stacked array: (the shape of one row's part, dtype, one part per row or concatenated)
_LAYOUT = {"agents": ((AGENT_FEATURES,), np.float32, "cat"),
           "actions": ((ACTION_FEATURES,), np.float32, "cat"),
           "cells": ((2,), np.int32, "cat"), "targets": ((), np.float32, "cat"),
           "global_ctx": ((6,), np.float32, "stack"), "stay_index": ((), np.int64, "stack"),
           "coverage": ((), np.float32, "stack"), "step": ((), np.int64, "stack"),
           "uav_id": ((), np.int64, "stack"), "source": ((), np.int64, "stack")}


def encode_rows(episode_id: str, rows: Iterable, meta: Optional[dict] = None,
                plan_kind: str = DEFAULT_TRACKER_KIND) -> EncodedEpisode:
    """Encode decision rows ``(snapshot, uav_id, claimed, values, chosen)`` (``DecisionRow``s)
    of one episode; rows that cannot be used are dropped and counted in ``meta["dropped"]``.
    ``plan_kind``: the lane plan ``plan_steps`` is computed against (``PlanTracker``)."""
    drops = Counter({k: 0 for k in DROP_REASONS})
    cols: dict[str, list] = {k: [] for k in ("spatial", *_LAYOUT)}
    n_off, k_off = [0], [0]
    sources: dict[str, int] = {}
    grid = width = height = None
    plan = PlanTracker(plan_kind)   # replays the mission's lane plan, step by step, in order
    for snap, uav_id, claimed, values, _chosen in rows:
        try:
            f = encode(snap, uav_id, claimed, plan.costs(snap, uav_id))
        except ValueError:
            drops["no_candidates"] += 1
            continue
        t = align_targets(f.cells, values)
        if t is None:
            drops["candidates_differ"] += 1
            continue
        if (not np.all(np.isfinite(t)) or t.min() < -SCORE_TOLERANCE
                or t.max() > 100 + SCORE_TOLERANCE):
            drops["bad_scores"] += 1
            continue
        if grid is None:
            grid, width, height = f.grid, snap.width, snap.height
        elif f.grid != grid:
            raise ValueError(f"episode {episode_id} mixes grids {grid} and {f.grid}: one "
                             "episode is one mission on one grid")
        if not np.all((f.spatial == 0) | (f.spatial == 1)):
            raise ValueError(f"feature version {FEATURE_VERSION}: spatial maps are not binary; "
                             "the cache layout (bit-packed maps) must change with them")
        cols["spatial"].append(np.packbits(f.spatial.astype(np.uint8).ravel()))
        for name, value in (("agents", f.agents), ("actions", f.actions),
                            ("cells", np.asarray(f.cells).reshape(-1, 2)),
                            ("targets", np.clip(t, 0.0, 100.0)), ("global_ctx", f.global_ctx),
                            ("stay_index", f.stay_index), ("coverage", f.coverage),
                            ("step", snap.step), ("uav_id", uav_id),
                            ("source", sources.setdefault(str(values.source), len(sources)))):
            cols[name].append(value)
        n_off.append(n_off[-1] + len(f.agents))
        k_off.append(k_off[-1] + len(f.actions))
    g = grid or 0
    arrays = {}
    for name, (shape, dtype, how) in _LAYOUT.items():
        parts = cols[name]
        joined = (np.concatenate(parts) if how == "cat" else np.stack(parts)) if parts else \
            np.zeros((0, *shape))
        arrays[name] = joined.astype(dtype)
    arrays["spatial"] = (np.stack(cols["spatial"]) if cols["spatial"] else
                         np.zeros((0, (SPATIAL_CHANNELS * g * g + 7) // 8), dtype=np.uint8))
    meta = dict(meta or {})
    meta.update({"dropped": dict(drops), "width": width, "height": height,
                 "feature_version": FEATURE_VERSION, "cache_version": CACHE_VERSION,
                 "plan_kind": plan_kind})
    return EncodedEpisode(episode_id=episode_id, grid=g, agent_off=np.asarray(n_off, np.int64),
                          action_off=np.asarray(k_off, np.int64), sources=tuple(sources),
                          meta=meta, **arrays)


def fingerprint(path: Path) -> str:
    """A hash of the names, sizes and mtimes of the files under ``path``."""
    h = hashlib.sha1(f"v{FEATURE_VERSION}.{CACHE_VERSION}".encode())
    files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
    for p in files:
        st = p.stat()
        h.update(f"{p.relative_to(path) if p != path else p.name}:{st.st_size}:"
                 f"{st.st_mtime_ns};".encode())
    return h.hexdigest()[:20]


def encode_bag_episode(root: Path, path: Path,
                       plan_kind: str = DEFAULT_TRACKER_KIND) -> EncodedEpisode:
    """Read one episode's bag(s) and encode its rows (``plan_steps`` against ``plan_kind``)."""
    from uav_coverage_core.bags.reader import iter_decisions, read_mission

    source = mission_source(path)
    record = read_mission(source)
    custom = dict(record.custom_data)
    try:
        scenario_seed = int(json.loads(custom.get("scenario", "{}")).get("seed"))
    except (ValueError, TypeError, AttributeError):
        scenario_seed = None
    meta = {"scenario_seed": scenario_seed, "path": str(path), "read": str(source),
            "fingerprint": fingerprint(path),
            "recovered": record.recovered, "teacher": custom.get("teacher"),
            "kind": custom.get("kind", "teacher"), "steps": len(record.steps)}
    return encode_rows(episode_id(root, path), iter_decisions(record), meta, plan_kind)


def cache_path(cache_dir: Path, ep_id: str, plan_kind: str = DEFAULT_TRACKER_KIND) -> Path:
    """``CACHE/v<feature version>/<id>.npz``; ``v<version>-<kind>/`` for a lane plan other
    than the default."""
    safe = ep_id.replace("/", "__").replace("\\", "__")
    folder = f"v{FEATURE_VERSION}" + ("" if plan_kind == DEFAULT_TRACKER_KIND else f"-{plan_kind}")
    return cache_dir / folder / f"{safe}.npz"


def load_episodes(root: str | Path, cache_dir: Optional[str | Path] = None,
                  progress: bool = False,
                  plan_kind: str = DEFAULT_TRACKER_KIND) -> list[EncodedEpisode]:
    """Every episode under ``root``, encoded (from the cache where it is current). Episodes
    without a usable row are kept (they count in the summary) but add nothing. ``plan_kind``:
    the lane plan ``plan_steps`` is computed against (each kind has its own cache)."""
    root = Path(root)
    if not root.exists():
        raise FileNotFoundError(f"training data folder {root} does not exist (--data)")
    paths = find_episodes(root)
    if not paths:
        raise FileNotFoundError(f"no mission bags under {root}: record some with "
                                "`uav-coverage collect --out DIR` or the teacher node")
    cache = Path(cache_dir) if cache_dir else root / DEFAULT_CACHE
    bar = paths
    if progress:
        from tqdm import tqdm
        bar = tqdm(paths, unit="ep", desc="encode episodes", file=sys.stderr,
                   dynamic_ncols=True)
    out, writable = [], True
    for path in bar:
        ep_id = episode_id(root, path)
        cp = cache_path(cache, ep_id, plan_kind)
        ep = None
        if cp.is_file():
            try:
                ep = EncodedEpisode.load(cp)
                if (ep.meta.get("fingerprint") != fingerprint(path)
                        or ep.meta.get("plan_kind", DEFAULT_TRACKER_KIND) != plan_kind):
                    ep = None
            except (OSError, ValueError, KeyError):
                ep = None           # a stale or broken cache file is rebuilt
        if ep is None:
            ep = encode_bag_episode(root, path, plan_kind)
            if writable:
                try:
                    ep.save(cp)
                except OSError as e:
                    writable = False
                    print(f"warning: cannot write the feature cache {cache} ({e}); "
                          "encoding again next time", file=sys.stderr)
        out.append(ep)
    return out


def write_json(path: Path, data) -> None:
    """Write JSON atomically (a temp file moved into place)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str) + "\n")
    os.replace(tmp, path)


class SampleSet:
    """The rows of some episodes, addressable by one index, batched with ``collate``."""

    def __init__(self, episodes: Sequence[EncodedEpisode]):
        self.episodes = [e for e in episodes if e.rows > 0]
        self._ep = np.concatenate([np.full(e.rows, i, dtype=np.int64)
                                   for i, e in enumerate(self.episodes)] or [np.zeros(0, int)])
        self._row = np.concatenate([np.arange(e.rows, dtype=np.int64)
                                    for e in self.episodes] or [np.zeros(0, int)])
        self.grids = np.concatenate([np.full(e.rows, e.grid, dtype=np.int64)
                                     for e in self.episodes] or [np.zeros(0, int)])

    def __len__(self) -> int:
        return int(len(self._ep))

    def features(self, i: int) -> Features:
        return self.episodes[self._ep[i]].features(int(self._row[i]))

    def target(self, i: int) -> np.ndarray:
        return self.episodes[self._ep[i]].target(int(self._row[i]))

    def batch(self, indices: Sequence[int], mirror_rng: Optional[np.random.Generator] = None
              ) -> Batch:
        """The padded ``Batch`` of rows ``indices`` with their targets (teacher Q [0, 100]);
        with ``mirror_rng`` each row mirrored at random (``augment.random_mirror``)."""
        feats = [self.features(i) for i in indices]
        if mirror_rng is not None:
            from .augment import random_mirror

            feats = [random_mirror(f, mirror_rng) for f in feats]
        return collate(feats, [self.target(i) for i in indices])
