"""Benchmark the radio budget: bytes each drone receives per round, 8 UAVs on 50 x 50.

A drone's policy node subscribes to ``/swarm/state`` (one per round) and the sequencing topic
``/swarm/intents`` (the other UAVs' intents; its own stays on board) and its own
``rejection``. This flies the mission headless (the same decisions as over ROS) and, every
step, builds the messages exactly as the simulator (``uav_coverage_sim.messages``) and the
policy nodes (``uav_coverage_ros.intent_msg``) publish them, serialised with
``rclpy.serialization`` (CDR payload; the DDS/RTPS/UDP headers of each sample come on top:
count them on the interfaces with ``uav-coverage bench --suite swarm``).

Two formats side by side:

- ``before``: one byte per grid cell, every path as int32 cell indices, every intent with
  the value and reason of each candidate (the format up to this change);
- ``now``: bit grids and paths as int8 moves, both deflated (the simulator's
  ``compress_state``), intents without values (the values go to
  ``/swarm/intent_values``, which drones do not subscribe to), wait lists and plan fields.

It also prints the sequential intent hops per round that decision waves leave (the longest
chain of waits; strict chaining: one per UAV).

Target (issue 12): <= 3 KB received per drone per round.

    .venv/bin/python benchmarks/bench_radio.py [--policy student] [--uavs 8] [--side 50]
        [--seeds 0 1 2] [--json FILE]

Needs the built workspace (``make setup``): the message types come from ``install/``.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

TARGET_BYTES = 3 * 1024


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default="student", help="headless policy (default student)")
    ap.add_argument("--uavs", type=int, default=8)
    ap.add_argument("--side", type=int, default=50)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--json", default=None, help="write the figures to this file too")
    args = ap.parse_args(argv)

    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message
    from uav_coverage_ros.intent_msg import intent_msg
    from uav_coverage_sim import messages

    from uav_coverage_core.planners.chain import Choice
    from uav_coverage_core.planners.plan_tracker import plan_fingerprint
    from uav_coverage_core.planners.registry import make_planner
    from uav_coverage_core.planners.waves import rule_for, wait_lists, wave_index
    from uav_coverage_tools.runner.headless import run_mission
    from uav_coverage_core.scenario.model import Scenario, UavSpec

    stamp = Time(sec=1, nanosec=0)
    rows = {"before": [], "now": []}
    parts = {"state_before": [], "state_now": [], "intent_before": [], "intent_now": [],
             "values_now": []}
    hops = []          # sequential intent hops per round with decision waves (strict: N)
    steps_total = 0
    for seed in args.seeds:
        sc = Scenario(f"radio-{seed}", seed, args.side, args.side,
                      tuple(UavSpec(i, 1 + i % 3) for i in range(args.uavs)), max_steps=300)
        planner = make_planner(args.policy)
        rule = rule_for([args.policy])

        def on_decide(world, snap, decisions):
            waits = wait_lists(snap, rule)
            hops.append(max(wave_index(snap, waits).values()) + 1)
            old = len(serialize_message(messages.agent_states(world, stamp, packed=False)))
            new = len(serialize_message(messages.agent_states(world, stamp, packed=True,
                                                              waits=waits, compressed=True)))
            fp = plan_fingerprint(planner)
            ib, inow, vnow = {}, {}, {}
            for uid, d in decisions.items():
                choice = Choice(snap.step, 0, d, 1.0)
                ib[uid] = len(serialize_message(intent_msg(choice, uid, stamp)))
                inow[uid] = len(serialize_message(intent_msg(choice, uid, stamp, values=False,
                                                             plan_fingerprint=fp)))
                vnow[uid] = len(serialize_message(intent_msg(choice, uid, stamp,
                                                             plan_fingerprint=fp)))
            total_b, total_i = sum(ib.values()), sum(inow.values())
            for uid in decisions:     # each drone hears the state and the others' intents
                rows["before"].append(old + total_b - ib[uid])
                rows["now"].append(new + total_i - inow[uid])
            parts["state_before"].append(old)
            parts["state_now"].append(new)
            parts["intent_before"] += list(ib.values())
            parts["intent_now"] += list(inow.values())
            parts["values_now"] += list(vnow.values())

        result = run_mission(sc, planner, on_decide=on_decide)
        steps_total += len(result.records)

    def stats(xs):
        a = np.asarray(xs, dtype=float)
        return {"mean": float(a.mean()), "p95": float(np.percentile(a, 95)), "max": float(a.max())}

    out = {"policy": args.policy, "uavs": args.uavs, "grid": args.side, "seeds": args.seeds,
           "rounds": steps_total, "target_bytes": TARGET_BYTES,
           "received_per_drone_per_round": {k: stats(v) for k, v in rows.items()},
           "payload_bytes": {k: stats(v) for k, v in parts.items()},
           "wave_rule": rule_for([args.policy]), "hops_per_round": stats(hops)}
    print(f"{args.uavs} UAVs on {args.side}x{args.side}, policy {args.policy}, "
          f"{steps_total} rounds over seeds {args.seeds}: CDR payload bytes")
    print(f"{'':48s}{'mean':>9s}{'p95':>9s}{'max':>9s}")
    names = {"state_before": "state, before (bytes/cell, int32 paths)",
             "state_now": "state, now (bits, int8 moves, waits)",
             "intent_before": "one intent, before (with values)",
             "intent_now": "one intent, now (/swarm/intents)",
             "values_now": "one intent with values (/swarm/intent_values)"}
    for k, label in names.items():
        s = out["payload_bytes"][k]
        print(f"{label[:48]:48s}{s['mean']:9.0f}{s['p95']:9.0f}{s['max']:9.0f}")
    for k, label in (("before", "received per drone per round, before"),
                     ("now", "received per drone per round, now")):
        s = out["received_per_drone_per_round"][k]
        print(f"{label[:48]:48s}{s['mean']:9.0f}{s['p95']:9.0f}{s['max']:9.0f}")
    h = out["hops_per_round"]
    print(f"decision waves ({out['wave_rule']} rule): {h['mean']:.2f} sequential intent hops "
          f"per round (p95 {h['p95']:.0f}, max {h['max']:.0f}); strict chaining: {args.uavs}")
    now = out["received_per_drone_per_round"]["now"]
    ok = now["max"] <= TARGET_BYTES
    print(f"target <= {TARGET_BYTES} B per drone per round (payload): "
          f"{'met' if ok else 'missed'} (max {now['max']:.0f} B)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
