"""Leave-N-out training (``TrainArgs.exclude_uavs``): which episodes a run leaves out.

An episode's *starting team size* is the number of UAVs its first usable decision sees (the
agents of its first encoded row: ``agent_off[1] - agent_off[0]``, the deciding UAV and every
other alive one). A failure or a join later in the episode does not change it. Episodes with
no usable row have no starting size and are kept (they add no sample anyway).
"""
from __future__ import annotations

from typing import Optional, Sequence

from . import dataset as ds


def starting_uavs(ep: ds.EncodedEpisode) -> Optional[int]:
    """The UAV count of ``ep``'s first row [UAVs] (None: the episode has no row)."""
    if ep.rows == 0:
        return None
    return int(ep.agent_off[1] - ep.agent_off[0])


def drop_excluded(episodes: Sequence[ds.EncodedEpisode], exclude: Sequence[int]
                  ) -> tuple[list[ds.EncodedEpisode], dict]:
    """``(kept, info)``: the episodes whose starting team size is not in ``exclude``, and what
    was dropped: ``{"uavs", "episodes", "rows", "per_team", "ids"}``."""
    leave = {int(n) for n in exclude}
    kept, dropped = [], []
    for ep in episodes:
        (dropped if starting_uavs(ep) in leave else kept).append(ep)
    per_team: dict[str, int] = {}
    for ep in dropped:
        per_team[str(starting_uavs(ep))] = per_team.get(str(starting_uavs(ep)), 0) + 1
    info = {"uavs": sorted(leave), "episodes": len(dropped),
            "rows": int(sum(e.rows for e in dropped)),
            "per_team": dict(sorted(per_team.items(), key=lambda kv: int(kv[0]))),
            "ids": sorted(e.episode_id for e in dropped)}
    return kept, info
