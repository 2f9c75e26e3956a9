"""A small command line for a running mission (the ``ros2 service call`` / ``ros2 topic echo``
these machines lack). Prints one JSON object per command on stdout; exit status 0 on success,
1 when the service refused or nothing came in time, 2 on bad arguments.

    python -m uav_coverage_sim.swarm_ctl fail 1
    python -m uav_coverage_sim.swarm_ctl add 4 2 --start 10 3
    python -m uav_coverage_sim.swarm_ctl map /occupancy --timeout 5
    python -m uav_coverage_sim.swarm_ctl status --timeout 5

Run it with the workspace's environment and the mission's ROS_DOMAIN_ID.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from nav_msgs.msg import OccupancyGrid
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from uav_coverage_msgs.msg import MissionStatus
from uav_coverage_msgs.srv import AddUav, FailUav

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def call(node: Node, srv_type, name: str, request, timeout_s: float) -> dict:
    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=timeout_s):
        return {"success": False, "message": f"service {name} not available in {timeout_s:g} s"}
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout_s)
    if not future.done():
        return {"success": False, "message": f"no answer from {name} in {timeout_s:g} s"}
    r = future.result()
    return {k: getattr(r, k) for k in r.get_fields_and_field_types()}


def wait_one(node: Node, msg_type, topic: str, qos, timeout_s: float):
    got = []
    node.create_subscription(msg_type, topic, got.append, qos)
    end = time.monotonic() + timeout_s
    while not got and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    return got[0] if got else None


def grid_json(g: OccupancyGrid, waited_s: float) -> dict:
    data = list(g.data)
    return {"success": True, "width": g.info.width, "height": g.info.height,
            "resolution": g.info.resolution, "frame_id": g.header.frame_id,
            "stamp": g.header.stamp.sec + g.header.stamp.nanosec * 1e-9,
            "occupied": sum(1 for v in data if v == 100), "data": data, "waited_s": waited_s}


def status_json(s: MissionStatus) -> dict:
    return {"success": True, "step": s.step, "coverage": s.coverage, "done": s.done,
            "alive": list(s.alive), "missing": list(s.missing), "rejected": list(s.rejected),
            "round_time_ms": s.round_time_ms}


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="swarm_ctl", description=__doc__.split("\n\n")[0])
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds to wait (default 10)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fail", help="fail a UAV at the next step boundary")
    f.add_argument("uav_id", type=int)
    a = sub.add_parser("add", help="add a UAV at the next step boundary")
    a.add_argument("uav_id", type=int)
    a.add_argument("radius", type=int, help="Chebyshev radius [cells], 1..10")
    a.add_argument("--start", type=int, nargs=2, metavar=("X", "Y"),
                   help="start cell [grid cell]; default: drawn by the simulator's seed")
    m = sub.add_parser("map", help="print one latched grid (/occupancy or /coverage)")
    m.add_argument("topic", nargs="?", default="/occupancy")
    sub.add_parser("status", help="print the latest /swarm/status (latched: the last one "
                   "after the mission)")
    return ap


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    rclpy.init()
    node = Node("swarm_ctl")
    t0 = time.monotonic()
    try:
        if args.cmd == "fail":
            out = call(node, FailUav, "/swarm/fail_uav", FailUav.Request(uav_id=args.uav_id),
                       args.timeout)
        elif args.cmd == "add":
            req = AddUav.Request(uav_id=args.uav_id, radius=args.radius,
                                 has_start=args.start is not None)
            if args.start is not None:
                req.x, req.y = args.start
            out = call(node, AddUav, "/swarm/add_uav", req, args.timeout)
        elif args.cmd == "map":
            g = wait_one(node, OccupancyGrid, args.topic, LATCHED, args.timeout)
            out = grid_json(g, time.monotonic() - t0) if g is not None else \
                {"success": False, "message": f"nothing on {args.topic} in {args.timeout:g} s"}
        else:
            s = wait_one(node, MissionStatus, "/swarm/status",
                         LATCHED, args.timeout)
            out = status_json(s) if s is not None else \
                {"success": False, "message": f"no /swarm/status in {args.timeout:g} s"}
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps(out))
    return 0 if out.get("success") else 1


if __name__ == "__main__":
    sys.exit(main())
