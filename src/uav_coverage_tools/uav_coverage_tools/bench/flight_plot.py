"""The flight suite's figure (matplotlib, Agg backend): per scenario and policy, steps to tau
over the calm-air mission's against the wind, one line per GNSS noise (a hollow marker: tau
missed), and the largest position error against the wind."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_flight(results: list[dict], path: Path) -> None:
    ok = [m for m in results if "error" not in m]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    groups = sorted({(m["mission"], m["policy"], m["noise_m"]) for m in ok})
    for mission, policy, noise in groups:
        ms = sorted((m for m in ok if (m["mission"], m["policy"], m["noise_m"]) ==
                     (mission, policy, noise)), key=lambda m: m["wind_mps"])
        calm = [m for m in ok if (m["mission"], m["policy"]) == (mission, policy)
                and m["wind_mps"] == 0 and m["noise_m"] == 0]
        if noise > 0 and calm:
            ms = calm + ms              # each noise line starts from calm air
        label = f"{mission} {policy}, GNSS {noise:g} m"
        winds = [m["wind_mps"] for m in ms]
        ratio = [m.get("steps_over_calm") or float("nan") for m in ms]
        line, = ax1.plot(winds, ratio, "-", label=label)
        for m, r in zip(ms, ratio):
            ax1.plot(m["wind_mps"], r, "o", color=line.get_color(),
                     mfc=line.get_color() if m["reached"] else "none")
        ax2.plot(winds, [m["max_position_error_m"] for m in ms], "o-", color=line.get_color(),
                 label=label)
    ax1.axhline(1.2, color="grey", ls="--", lw=0.8)
    ax1.set_xlabel("steady wind [m/s] (gusts 0.2 x)")
    ax1.set_ylabel("steps to tau / calm air (hollow: tau missed)")
    ax2.set_xlabel("steady wind [m/s] (gusts 0.2 x)")
    ax2.set_ylabel("largest position error at a round's close [m]")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    ax2.legend(fontsize=7)
    fig.suptitle("Missions flown against the multicopter vehicle model (run --ros --mavlink sim)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
