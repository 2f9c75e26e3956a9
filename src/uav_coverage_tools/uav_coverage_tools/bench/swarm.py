"""``uav-coverage bench --suite swarm``: the swarm across network namespaces (``hosts``).

For every drone count (4, 8, 12 greedy UAVs, radius 2, on 50x50), link (0 ms; 20 ms ± 5 ms;
20 ms with 5 % loss), chaining (strict; waves once the simulator has a ``chaining`` parameter)
and discovery mode (simple; a Fast DDS discovery server) it flies one mission over
namespaces, and each (drones, chaining) once over loopback (LOCALHOST) for reference. Columns:
round median and p95 [ms] (the simulator's status, read from the bag), rounds with a missing
UAV, bytes received per drone per round (the ``rx_bytes`` counter of each drone's radio,
read in its namespace, from the first round to the last, so DDS overhead counts; mean over
the drones and the largest), steps to tau, whether the trajectory equals the loopback run's,
and the time from the start to the first round (processes and discovery) [s]. DDS runs with
the radio profile of ``hosts.dds``; the lossy link is flown once more with Fast DDS's own
timings (``dds`` column ``defaults``) to show what the profile is for (``auto``: the profile
only on the lossy link). A mission that fails is
flown once more, then reported as an error row.
Rows ``order waves`` fly waves once more with the coloured decision order (``world.order``:
UAVs that interact decide in different waves; 8 and 12 drones at 20 ± 5 ms, 8 with loss), each
against its own loopback run.
``--quick``: 4 and 8 drones, 0 ms and 20 ± 5 ms, both discovery modes at 8 drones, 40 steps.
Writes ``swarm.md``, ``swarm.json`` and ``swarm_rounds.png`` into ``--out``.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from .common import fmt, markdown_table

LINKS = {"0ms": "", "20±5ms": "delay=20ms,jitter=5ms", "20ms+5%loss": "delay=20ms,loss=5%"}


@dataclass
class SwarmConfig:
    drones: tuple = (4, 8, 12)
    links: dict = field(default_factory=lambda: dict(LINKS))
    chainings: tuple = ("strict", "waves")
    discovery: tuple = ("simple", "server")
    side: int = 50
    radius: int = 2
    seed: int = 3
    max_steps: int = 300
    deadline_s: float = 1.0
    defaults_links: tuple = ("20ms+5%loss",)   # also flown with Fast DDS's own timings
    # waves once more with the coloured decision order (world.order), simple discovery
    order_rows: tuple = ((8, "20±5ms"), (12, "20±5ms"), (8, "20ms+5%loss"))
    only: Optional[list] = None    # [(drones, link, discovery)] to run (None: every one)
    frames: bool = False           # count uav0's radio frames by topic and kind (--frames)

    @classmethod
    def quick(cls) -> "SwarmConfig":
        only = [(4, "0ms", "simple"), (4, "20±5ms", "simple"), (8, "0ms", "simple"),
                (8, "20±5ms", "simple"), (8, "20±5ms", "server")]
        return cls(drones=(4, 8), links={k: LINKS[k] for k in ("0ms", "20±5ms")},
                   max_steps=40, only=only, order_rows=((8, "20±5ms"),))


def scenario_text(n: int, cfg: SwarmConfig, order: str = "id") -> str:
    """A 50x50 mission for ``n`` UAVs started along the left edge, a small building; the
    UAVs decide in ``order`` (``world.order``)."""
    gap = max(cfg.side // n, 1)
    uavs = "\n".join(f"  - {{id: {i}, radius: {cfg.radius}, start: [0, {min(i * gap, cfg.side - 1)}]}}"
                     for i in range(n))
    c = cfg.side // 2
    building = ", ".join(f"[{x}, {y}]" for x in range(c - 2, c + 2) for y in range(c - 2, c + 2))
    return (f"name: swarm-{n}\nseed: {cfg.seed}\ngrid: {{width: {cfg.side}, height: {cfg.side}}}\n"
            f"threshold: 0.99\nmax_steps: {cfg.max_steps}\ndecision_order: {order}\n"
            f"obstacles:\n  static: [{building}]\n"
            f"uavs:\n{uavs}\n")


def waves_supported() -> bool:
    """Whether the installed simulator declares a ``chaining`` parameter (decision waves)."""
    try:
        from uav_coverage_core.workspace import find_workspace_root, ros_executable
        exe = ros_executable("uav_coverage_sim", "sim_node")
        root = find_workspace_root()
    except Exception:
        return False
    for path in (root / "src" / "uav_coverage_sim").rglob("*.py"):
        text = path.read_text(errors="replace")
        if 'Param("chaining"' in text or "Param('chaining'" in text:
            return exe is not None
    return False


def _round_stats(bag: Path) -> dict:
    from uav_coverage_core.bags.reader import read_mission

    rec = read_mission(bag)
    rounds = [float(s.status.round_time_ms) for s in rec.steps[1:] if s.status is not None
              and s.status.round_time_ms > 0]
    missing = sum(1 for s in rec.steps if s.status is not None and len(s.status.missing))
    everyone = sum(1 for s in rec.steps if s.status is not None and len(s.status.alive)
                   and set(s.status.missing) >= set(s.status.alive))
    drone = _intent_rounds(bag)
    return {"median_ms": float(np.median(rounds)) if rounds else None,
            "all_missing_rounds": everyone, **drone,
            "p95_ms": float(np.percentile(rounds, 95)) if rounds else None,
            "rounds": len(rounds), "missing_rounds": missing}


def _intent_rounds(bag: Path) -> dict:
    """The round time as the drones flew it, whoever ran the rounds: the time between the
    first intents (their decision stamps) of two consecutive steps [ms], median and p95."""
    from uav_coverage_core.bags.reader import _decoded
    from uav_coverage_core.topics import INTENT_TOPIC

    first: dict[int, float] = {}
    for _, _, m in _decoded(bag, {INTENT_TOPIC})[0]:
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        first[int(m.step)] = min(first.get(int(m.step), t), t)
    steps = sorted(first)
    gaps = [(first[b] - first[a]) * 1e3 for a, b in zip(steps, steps[1:]) if b == a + 1]
    return {"drone_median_ms": float(np.median(gaps)) if gaps else None,
            "drone_p95_ms": float(np.percentile(gaps, 95)) if gaps else None}


def fly(n: int, link: Optional[str], chaining: str, discovery: str, out: Path,
        cfg: SwarmConfig, dds_defaults: bool = False, order: str = "id",
        coordination: str = "ground", faults: tuple = (), side: Optional[int] = None) -> dict:
    """One mission; ``link`` None: over loopback. Its row of the table (without equality).
    ``coordination``: ground or onboard (``bench.swarm_coordination``); ``faults``: ``--fault``
    texts; ``side``: another grid edge than the config's."""
    from ..runner.ros_mission import RosMission, mission_timeout_s
    from ..runner.ros_summary import summary_from_bag
    from uav_coverage_core.scenario.loader import load_scenario
    from ..hosts.link import parse_link
    from ..hosts.faults import parse_faults
    from ..hosts.mission import NetnsMission

    out.mkdir(parents=True, exist_ok=True)
    sc_path = out / "scenario.yaml"
    import dataclasses

    sc_path.write_text(scenario_text(n, cfg if side is None else dataclasses.replace(
        cfg, side=side), order))
    scenario = load_scenario(sc_path)
    common = dict(uav_ids=tuple(range(n)), deadline_s=cfg.deadline_s,
                  sim_params={"chaining": chaining}, coordination=coordination)
    if link is None:
        mission = RosMission(sc_path, out / "run", **common)
    else:
        mission = NetnsMission(sc_path, out / "run", **common, link=parse_link(link),
                               discovery_server=discovery == "server", say=lambda t: None,
                               dds="defaults" if dds_defaults else "auto",
                               faults=parse_faults(faults, {"ground", *(f"uav{u}"
                                                                       for u in range(n))}),
                               capture=("uav0",) if cfg.frames else ())
    marks: dict = {}

    def progress(st: dict) -> None:
        if "first_t" not in marks:
            marks["first_t"] = time.monotonic()
        if link is not None and "rx0" not in marks and st["step"] >= 1:
            marks["rx0"], marks["step0"] = mission.hosts.rx_bytes(), st["step"]
            if cfg.frames:
                marks["f0"] = mission.frames("uav0")

    t0 = time.monotonic()
    with mission:
        mission.start()
        st = mission.wait_done(mission_timeout_s(cfg.max_steps, cfg.deadline_s, 2, 0.0),
                               progress)
        time.sleep(0.5)
        if link is not None and "rx0" in marks:
            marks["rx1"], marks["step1"] = mission.hosts.rx_bytes(), st["step"]
            if cfg.frames:
                time.sleep(0.6)        # the counter writes its totals every 0.5 s
                marks["f1"] = mission.frames("uav0")
        wall = time.monotonic() - t0
    data = summary_from_bag(mission.bag_dir, scenario, "greedy", wall_s=wall)
    row = {"drones": n, "link": "loopback" if link is None else link or "0ms",
           "chaining": chaining, "discovery": "localhost" if link is None else discovery,
           "dds": ("defaults" if link is None or mission.dds_profile is None
                   else "radio" if mission.dds_heartbeats else "announce"),
           "steps": data["steps"], "steps_run": data["steps_run"],
           "violations": sum(data["violations"].values()), "wall_s": round(wall, 2),
           "first_round_s": round(marks.get("first_t", t0) - t0, 2), **_round_stats(mission.bag_dir),
           "trajectories": data["trajectories"], "coordination": coordination}
    if coordination == "onboard":
        from ..runner.ros_onboard import onboard_report
        row["onboard"] = {k: v for k, v in onboard_report(mission).items() if k != "drones"}
        row["onboard"]["drone_resyncs"] = {u: d.get("resyncs") for u, d in
                                           onboard_report(mission)["drones"].items()}
    if faults:
        row["faults"] = list(getattr(mission, "report", dict)().get("hosts", {}).get(
            "faults", []))
    if "rx1" in marks:
        rounds = max(marks["step1"] - marks["step0"], 1)
        per = [(marks["rx1"][f"uav{u}"] - marks["rx0"][f"uav{u}"]) / rounds for u in range(n)]
        row["rx_bytes_per_drone_round"] = float(np.mean(per))
        row["rx_bytes_per_drone_round_max"] = float(np.max(per))
        row["rx_ground_per_round"] = (marks["rx1"]["ground"] - marks["rx0"]["ground"]) / rounds
        if "f1" in marks:
            from ..hosts.frame_count import diff
            per_kind = diff(marks["f1"], marks["f0"])
            row["uav0_rx_per_round_by_topic"] = {k: round(v / rounds) for k, v in sorted(
                per_kind.items(), key=lambda kv: -kv[1])}
    return row


def run_swarm(out: Path, cfg: SwarmConfig, say: Callable[[str], None] = print) -> dict:
    from ..hosts.netns import namespaces_unavailable

    why = namespaces_unavailable()
    if why:
        raise RuntimeError(f"the swarm suite needs network namespaces: {why}")
    waves = waves_supported()
    chainings = [c for c in cfg.chainings if c != "waves" or waves]
    rows = []
    runs = out / "runs"
    for n in cfg.drones:
        for chaining in chainings:
            say(f"swarm: {n} drones, {chaining}, loopback")
            ref = _fly_or_error(n, None, "loopback", chaining, "localhost",
                                runs / f"n{n}-{chaining}-loopback", cfg)
            rows.append(ref)
            say("  " + _line(ref))
            for name, spec in cfg.links.items():
                for disc in cfg.discovery:
                    if cfg.only is not None and (n, name, disc) not in cfg.only:
                        continue
                    modes = [False] + ([True] if name in cfg.defaults_links
                                       and disc == cfg.discovery[0] else [])
                    for dds_defaults in modes:
                        tag = f"n{n}-{chaining}-{name}-{disc}" + ("-ddsdef" if dds_defaults
                                                                  else "")
                        say(f"swarm: {n} drones, {chaining}, link {name}, discovery {disc}"
                            + (", Fast DDS defaults" if dds_defaults else ""))
                        row = _fly_or_error(n, spec, name, chaining, disc, runs / tag, cfg,
                                            dds_defaults)
                        row["dds_comparison"] = dds_defaults
                        row["equal_to_loopback"] = (
                            row.get("trajectories") == ref["trajectories"]
                            if "trajectories" in row and "trajectories" in ref else None)
                        rows.append(row)
                        say("  " + _line(row))
    for n, name in cfg.order_rows if "waves" in chainings else ():
        if n not in cfg.drones or name not in cfg.links:
            continue
        say(f"swarm: {n} drones, waves, decision order waves, loopback")
        ref = _fly_or_error(n, None, "loopback", "waves", "localhost",
                            runs / f"n{n}-waves-order-loopback", cfg, order="waves")
        say(f"swarm: {n} drones, waves, decision order waves, link {name}")
        row = _fly_or_error(n, cfg.links[name], name, "waves", cfg.discovery[0],
                            runs / f"n{n}-waves-order-{name}", cfg, order="waves")
        row["equal_to_loopback"] = (row.get("trajectories") == ref.get("trajectories")
                                    if "trajectories" in row and "trajectories" in ref else None)
        rows += [ref, row]
        say("  " + _line(row))
    result = {"config": {k: v for k, v in cfg.__dict__.items() if k != "only"},
              "waves_supported": waves, "rows": [{k: v for k, v in r.items()
                                                  if k != "trajectories"} for r in rows]}
    out.mkdir(parents=True, exist_ok=True)
    (out / "swarm.json").write_text(json.dumps(result, indent=1, default=str))
    table = report_table(result)
    (out / "swarm.md").write_text(table + "\n")
    plot_rounds(result, out / "swarm_rounds.png")
    say(table)
    return result


def _fly_or_error(n, spec, name, chaining, disc, out, cfg, dds_defaults=False,
                  order="id", **kw) -> dict:
    """``fly``, once more if it fails (the machine is shared); then an error row."""
    import shutil

    for attempt in (1, 2):
        try:
            row = fly(n, spec, chaining, disc, out, cfg, dds_defaults, order, **kw)
            row["link"], row["order"] = name, order
            return row
        except Exception as e:   # one failed mission is a row, not the suite
            error = f"{type(e).__name__}: {e}"[:300]
            shutil.rmtree(out, ignore_errors=True)
    return {"drones": n, "link": name, "chaining": chaining, "discovery": disc, "order": order,
            "dds": "defaults" if dds_defaults or spec is None else "radio", "error": error}


def _line(r: dict) -> str:
    if "error" in r:
        return f"error: {r['error']}"
    return (f"round median {fmt(r.get('median_ms'))} ms, p95 {fmt(r.get('p95_ms'))} ms, "
            f"missing rounds {r.get('missing_rounds')}, rx/drone/round "
            f"{fmt(r.get('rx_bytes_per_drone_round'), 0)} B, steps to tau {r.get('steps')}, "
            f"equal {r.get('equal_to_loopback')}, first round {r.get('first_round_s')} s")


def report_table(result: dict) -> str:
    header = ["drones", "link", "chaining", "order", "discovery", "DDS", "round median [ms]",
              "round p95 [ms]",
              "rounds missing a UAV", "rx B/drone/round (max)", "steps to tau", "violations",
              "= loopback", "first round [s]"]
    rows = []
    for r in result["rows"]:
        if "error" in r:
            rows.append([r["drones"], r["link"], r["chaining"], r.get("order", "id"),
                         r["discovery"], r.get("dds", ""), "error: " + r["error"][:80]] + [""] * 7)
            continue
        rx = r.get("rx_bytes_per_drone_round")
        eq = r.get("equal_to_loopback")
        rows.append([r["drones"], r["link"], r["chaining"], r.get("order", "id"), r["discovery"],
                     r.get("dds", ""), fmt(r["median_ms"]),
                     fmt(r["p95_ms"]), r["missing_rounds"],
                     "-" if rx is None else f"{rx:.0f} ({r['rx_bytes_per_drone_round_max']:.0f})",
                     "-" if r["steps"] is None else r["steps"], r["violations"],
                     "-" if eq is None else ("yes" if eq else "no"), fmt(r["first_round_s"], 2)])
    note = ("" if result["waves_supported"] else
            "\n\nwaves: not run (the simulator has no `chaining` parameter yet)")
    return markdown_table(header, rows) + note


def plot_rounds(result: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    series: dict = {}
    for r in result["rows"]:
        if r.get("median_ms") is None or r["discovery"] not in ("simple", "localhost"):
            continue
        if r.get("dds_comparison"):     # the lossy link once more with Fast DDS defaults
            continue
        order = "" if r.get("order", "id") == "id" else ", coloured order"
        series.setdefault(f"{r['link']}, {r['chaining']}{order}", []).append(
            (r["drones"], r["median_ms"]))
    for label, pts in sorted(series.items()):
        pts.sort()
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=label)
    ax.set_xticks(sorted({r["drones"] for r in result["rows"]}))
    ax.set_xlabel("drones")
    ax.set_ylabel("round time, median [ms]")
    ax.set_title("round time against drones (one namespace per drone)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
