"""Mission figures from plain data (lists and dicts, as in ``summary.json``), so the headless
runner and the ROS mission runner draw the same plots. matplotlib with the Agg backend: no
display needed.

Cells are ``[x, y]``; the maps are drawn with x to the right and y up, one unit per cell,
cell centres at integer coordinates.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
from matplotlib.colors import ListedColormap  # noqa: E402

# map classes: 0 uncovered free, 1 covered free, 2 dynamic obstacle, 3 static obstacle
_MAP_COLOURS = ListedColormap(["#ffffff", "#cfe8ff", "#9a9a9a", "#303030"])


def plot_coverage(coverage: Sequence[float], threshold: float, events_log: Sequence[dict],
                  path: str | Path, title: str = "") -> Path:
    """C(t) [0, 1] against step t, with the tau line, the first step reaching tau, and a
    marker for every failure (red) and join (green) of ``events_log``."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    steps = np.arange(len(coverage))
    ax.plot(steps, coverage, color="#1f77b4", lw=1.8, label="coverage C(t)")
    ax.axhline(threshold, color="#444444", ls="--", lw=1, label=f"tau = {threshold:g}")
    reached = next((t for t, c in enumerate(coverage) if c >= threshold), None)
    if reached is not None:
        ax.plot([reached], [coverage[reached]], "o", color="#1f77b4")
        ax.annotate(f"t = {reached}", (reached, coverage[reached]), textcoords="offset points",
                    xytext=(-10, -16), ha="right", fontsize=8)
    labelled = set()
    for e in events_log:
        kind = "fail" if "fail" in e else "join" if "join" in e else None
        if kind is None:
            continue
        colour = "#d62728" if kind == "fail" else "#2ca02c"
        label = ("UAV failure" if kind == "fail" else "UAV join") if kind not in labelled else None
        labelled.add(kind)
        ax.axvline(e["step"], color=colour, lw=1, ls=":", label=label)
        ax.annotate(f"{kind} {e[kind]}", (e["step"], 0.02), rotation=90, fontsize=7,
                    color=colour, xytext=(2, 0), textcoords="offset points")
    ax.set_xlim(0, max(1, len(coverage) - 1))
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("step t")
    ax.set_ylabel("coverage C(t)")
    ax.set_title(title or "coverage")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _segments(points: Sequence[Sequence[int]]) -> list[np.ndarray]:
    """Split ``[[t, x, y], ...]`` where t jumps (a UAV id that left and joined again)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) == 0:
        return []
    cuts = np.nonzero(np.diff(pts[:, 0]) > 1)[0] + 1
    return np.split(pts, cuts)


def plot_paths(width: int, height: int, trajectories: dict, path: str | Path, *,
               static_obstacles: Sequence[Sequence[int]] = (),
               obstacles: Sequence[Sequence[int]] = (),
               uncovered_free: Optional[Sequence[Sequence[int]]] = None,
               end_step: Optional[int] = None, title: str = "",
               commanded: Optional[dict] = None, flown: Optional[dict] = None) -> Path:
    """The grid with obstacles (static dark, dynamic grey), covered cells (light blue;
    everything free not in ``uncovered_free``) and every UAV's path from
    ``trajectories`` ({uav id: [[t, x, y], ...]}): start o, end square, or X where a path
    stops before ``end_step`` (the UAV failed). With vehicles: ``commanded`` (the cells as
    commanded, same form; drawn instead of ``trajectories`` when given) and ``flown`` ({uav id:
    [[t_s, x, y], ...]}: the vehicles' reported positions [cells]) as a thin dotted line."""
    path = Path(path)
    grid = np.zeros((height, width), dtype=np.int8)
    grid[:] = 1 if uncovered_free is not None else 0
    for x, y in uncovered_free or ():
        grid[y, x] = 0
    for x, y in obstacles:
        grid[y, x] = 2
    for x, y in static_obstacles:
        grid[y, x] = 3
    side = 7.0
    fig, ax = plt.subplots(figsize=(side * min(1.6, max(0.6, width / height)) + 1.5, side),
                           dpi=110)
    ax.imshow(grid, cmap=_MAP_COLOURS, vmin=0, vmax=3, origin="lower", interpolation="nearest",
              extent=(-0.5, width - 0.5, -0.5, height - 0.5))
    colours = plt.get_cmap("tab10")
    drawn = commanded or trajectories
    order = sorted(set(drawn) | set(flown or {}), key=int)
    for k, uid in enumerate(order):
        colour = colours(k % 10)
        track = np.asarray((flown or {}).get(uid, ()), dtype=float).reshape(-1, 3)
        if len(track):
            ax.plot(track[:, 1], track[:, 2], ":", color=colour, lw=1.0, alpha=0.9)
        points = drawn.get(uid, ())
        for j, seg in enumerate(_segments(points)):
            ax.plot(seg[:, 1], seg[:, 2], "-", color=colour, lw=1.6, alpha=0.9,
                    label=f"UAV {uid}" if j == 0 else None)
            ax.plot(seg[0, 1], seg[0, 2], "o", color=colour, ms=8, mec="black", mew=0.8)
            stopped = end_step is not None and seg[-1, 0] < end_step
            ax.plot(seg[-1, 1], seg[-1, 2], "X" if stopped else "s", color=colour,
                    ms=10 if stopped else 8, mec="black", mew=0.8)
    ax.set_xlim(-0.5, width - 0.5)
    ax.set_ylim(-0.5, height - 0.5)
    ax.set_xlabel("x [cells]")
    ax.set_ylabel("y [cells]")
    ax.set_title(title or "UAV paths")
    key = "o start   \u25a0 end   X failed"
    if flown:
        key += "   solid: cells commanded   dotted: positions flown"
    ax.text(0.0, -0.08, key, transform=ax.transAxes, fontsize=8, va="top")
    if trajectories:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
