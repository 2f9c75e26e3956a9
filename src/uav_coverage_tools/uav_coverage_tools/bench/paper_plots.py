"""The paper suite's figures (matplotlib, Agg backend): Figs. 4, 5, 6c, 7, 8, 9 and the
dynamic-obstacle density sweep. Maps are drawn x to the right, y up, one unit per cell."""
from __future__ import annotations

from pathlib import Path

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from .common import select  # noqa: E402

# 0 uncovered free, 1 covered free, 2 obstacle now, 3 static obstacle
_MAP = ListedColormap(["#ffffff", "#cfe8ff", "#9a9a9a", "#303030"])
_COLOURS = {"teacher": "#1f77b4", "student": "#d62728", "greedy": "#2ca02c", "sweep": "#9467bd"}


def _colour(method: str) -> str:
    return _COLOURS.get(method, "#ff7f0e")


def draw_map(ax, run: dict, upto: int, covered: np.ndarray, title: str) -> None:
    """The grid at step ``upto``: covered cells, obstacles (final map) and every UAV's path
    up to ``upto`` (start o, position at ``upto`` square, X where it failed)."""
    width, height = run["grid"]
    grid = np.where(covered, 1, 0).astype(np.int8)
    grid[run["obstacles"]] = 2
    grid[run["static"]] = 3
    ax.imshow(grid, cmap=_MAP, vmin=0, vmax=3, origin="lower", interpolation="nearest",
              extent=(-0.5, width - 0.5, -0.5, height - 0.5))
    cmap = plt.get_cmap("tab10")
    for k, (uid, pts) in enumerate(sorted(run["trajectories"].items(), key=lambda kv: int(kv[0]))):
        p = np.asarray([q for q in pts if q[0] <= upto], dtype=float).reshape(-1, 3)
        if len(p) == 0:
            continue
        c = cmap(k % 10)
        ax.plot(p[:, 1], p[:, 2], "-", color=c, lw=1.4, label=f"UAV {uid}")
        ax.plot(p[0, 1], p[0, 2], "o", color=c, ms=6, mec="black", mew=0.6)
        failed = p[-1, 0] < min(upto, run["steps_run"])
        ax.plot(p[-1, 1], p[-1, 2], "X" if failed else "s", color=c, ms=8 if failed else 6,
                mec="black", mew=0.6)
    ax.set_xlim(-0.5, width - 0.5)
    ax.set_ylim(-0.5, height - 0.5)
    ax.set_title(title, fontsize=9)
    ax.tick_params(labelsize=7)


def _curves(ax, runs: list[dict], labels: dict, threshold: float = 0.99) -> None:
    for r in runs:
        ax.plot(np.arange(len(r["coverage"])), r["coverage"], color=_colour(r["method"]), lw=1.6,
                label=f"{labels.get(r['method'], r['method'])}: "
                      f"{r['steps'] if r['reached'] else 'missed'}")
    ax.axhline(threshold, color="#444", ls="--", lw=0.8)
    for e in (runs[0]["events_log"] if runs else ()):
        kind = "fail" if "fail" in e else "join" if "join" in e else None
        if kind:
            ax.axvline(e["step"], color="#d62728" if kind == "fail" else "#2ca02c", ls=":", lw=1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("step t")
    ax.set_ylabel("coverage C(t)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")


def fig4(out: Path, results: list[dict], labels: dict) -> Path:
    runs = select(results, group="fig4")
    episodes = sorted({r["episode"] for r in runs})
    fig, axes = plt.subplots(1, len(episodes), figsize=(4.2 * len(episodes), 3.6), dpi=110,
                             squeeze=False)
    for ax, k in zip(axes[0], episodes):
        ep = select(runs, episode=k)
        _curves(ax, ep, labels)
        ax.set_title(f"held-out episode {k + 1}: {ep[0]['scenario']}", fontsize=9)
    fig.suptitle("Fig. 4: coverage C(t) on held-out episodes", fontsize=10)
    fig.tight_layout()
    path = out / "fig4_coverage.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def fig5(out: Path, results: list[dict], labels: dict) -> Path:
    runs = select(results, group="fig5")
    teacher = next(r for r in runs if r["method"] == "teacher")
    end = teacher["steps"] if teacher["steps"] is not None else teacher["steps_run"]
    steps = sorted({max(1, end // 3), max(1, (2 * end) // 3), end})
    fig, axes = plt.subplots(len(runs), len(steps), figsize=(3.6 * len(steps), 3.6 * len(runs)),
                             dpi=110, squeeze=False)
    for i, r in enumerate(runs):
        for j, t in enumerate(steps):
            tt = min(t, len(r["covered_at"]) - 1)
            draw_map(axes[i][j], r, tt, r["covered_at"][tt],
                     f"{labels.get(r['method'], r['method'])}, t = {tt} "
                     f"(C = {r['coverage'][tt]:.3f})")
    fig.suptitle(f"Fig. 5: paths on {teacher['scenario']}", fontsize=10)
    fig.tight_layout()
    path = out / "fig5_paths.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def fig_single(out: Path, results: list[dict], group: str, title: str, labels: dict,
               primary: str) -> Path:
    """Paths of the primary method at its end beside C(t) of every method."""
    runs = select(results, group=group)
    main = next(r for r in runs if "trajectories" in r)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.8), dpi=110)
    end = main["steps_run"]
    draw_map(a, main, end, main["covered_final"], f"{primary}: paths at t = {end}")
    a.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    _curves(b, runs, labels)
    b.set_title("coverage C(t)", fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = out / f"{group}.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def fig9(out: Path, results: list[dict], labels: dict, limit: int) -> Path:
    runs = select(results, group="fig9")
    configs = sorted({r["config"] for r in runs})
    methods = list(dict.fromkeys(r["method"] for r in runs))
    fig, ax = plt.subplots(figsize=(max(6, 2.0 * len(configs)), 4.2), dpi=110)
    width = 0.8 / max(1, len(methods))
    for j, m in enumerate(methods):
        data = [[r["steps_counted"] for r in select(runs, config=c, method=m)] for c in configs]
        pos = [c + 1 + (j - (len(methods) - 1) / 2) * width for c in configs]
        bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True,
                        manage_ticks=False)
        for box in bp["boxes"]:
            box.set_facecolor(_colour(m))
            box.set_alpha(0.6)
        ax.plot([], [], "s", color=_colour(m), label=labels.get(m, m))
    ax.axhline(limit, color="#444", ls="--", lw=0.8, label=f"{limit}-step limit")
    ax.set_xticks([c + 1 for c in configs])
    ax.set_xticklabels([f"config {c + 1}" for c in configs])
    ax.set_ylabel("steps to tau (missed: at the limit)")
    ax.set_title("Fig. 9: steps over random initialisations", fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / "fig9_boxplot.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def density_plot(out: Path, results: list[dict], labels: dict) -> Path:
    runs = select(results, group="density")
    levels = sorted({r["density"] for r in runs})
    fig, ax = plt.subplots(figsize=(6.5, 4.0), dpi=110)
    for m in dict.fromkeys(r["method"] for r in runs):
        means = [np.mean([r["steps_counted"] for r in select(runs, density=d, method=m)])
                 for d in levels]
        ax.plot(levels, means, "o-", color=_colour(m), label=labels.get(m, m))
    ax.set_xlabel("moving obstacles per cell")
    ax.set_ylabel("mean steps to tau")
    ax.set_title("steps against dynamic obstacle density (30x30, 4 UAVs)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / "density.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def draw_all(out: Path, results: list[dict], methods, cfg) -> dict[str, Path]:
    """Every figure into ``out``; {name: path}."""
    base = {m.name: m.title for m in methods.compared()}
    primary = methods.primary.title
    # where the teacher stands in for the missing student, the figures of "the model" say so
    labels = dict(base) if methods.student else {**base, "teacher": primary}
    return {
        "fig4": fig4(out, results, base),
        "fig5": fig5(out, results, base),
        "fig6c": fig_single(out, results, "fig6c", "Fig. 6c: 8 UAVs on 50x50", labels, primary),
        "fig7": fig_single(out, results, "fig7", "Fig. 7: UAV 2 fails at step 15", labels,
                           primary),
        "fig8": fig_single(out, results, "fig8", "Fig. 8: a radius-2 UAV joins at step 10",
                           labels, primary),
        "fig9": fig9(out, results, labels, cfg.fig9_limit),
        "density": density_plot(out, results, base),
    }
