"""Which recordings under a data folder are episodes, and which bag of each is read.

An *episode* is one mission: a folder named ``ep_*`` (what ``collect`` writes; rotated or
recovered parts inside it are merged by ``bags.reader.read_mission``), a *run folder* (what
``uav-coverage run --out DIR`` writes: the recorder's ``bag/`` and, with ``--policy llm
--ros``, the teacher node's ``teacher_bags/``, two recordings of the same mission), or else
each bag ``bags.reader.find_bags`` finds. A run folder counts once, and only one of its
recordings is read (``mission_source``).
"""
from __future__ import annotations

from pathlib import Path

RUN_BAG = "bag"                      # the recorder's bag in a run folder (``run --out``)
RUN_TEACHER_BAGS = "teacher_bags"    # the teacher node's bag(s) in a run folder


def is_run_folder(path: Path) -> bool:
    """A ``uav-coverage run --out`` folder: it holds the recorder's ``bag/`` or the teacher
    node's ``teacher_bags/`` (or both) with a bag inside."""
    from uav_coverage_core.bags.reader import find_bags

    return path.is_dir() and any((path / sub).is_dir() and find_bags(path / sub)
                                 for sub in (RUN_BAG, RUN_TEACHER_BAGS))


def mission_source(path: Path) -> Path:
    """The recording of episode ``path`` that is read: for a run folder the recorder's
    ``bag/`` if it holds a bag, else its ``teacher_bags/``; otherwise ``path`` itself."""
    from uav_coverage_core.bags.reader import find_bags

    if not is_run_folder(path):
        return path
    rec = path / RUN_BAG
    return rec if rec.is_dir() and find_bags(rec) else path / RUN_TEACHER_BAGS


def find_episodes(root: str | Path) -> list[Path]:
    """The episode folders (or bag paths) under ``root``, sorted; see the module docstring."""
    from uav_coverage_core.bags.reader import find_bags

    root = Path(root)
    found: dict[Path, None] = {}
    for bag in find_bags(root):
        where = bag if bag.is_dir() else bag.parent
        inside = [p for p in [where, *where.parents] if p == root or root in p.parents]
        ep = next((p for p in inside if p.name.startswith("ep_")), None)
        if ep is None:
            ep = next((p for p in inside if is_run_folder(p)), where)
        found[ep] = None
    return sorted(found)


def episode_id(root: Path, path: Path) -> str:
    rel = path.relative_to(root).as_posix() if path != root else ""
    return rel or root.name or "episode"
