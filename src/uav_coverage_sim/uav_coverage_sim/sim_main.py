"""The simulator node's process: rclpy started with the stop signals deferred, the node
(``sim_node.SimNode``, or under onboard coordination the ground observer) on the main
executor, the fail/add services on a thread of their own, and a cleanup that a second
SIGINT cannot break (``uav_coverage_ros.run``)."""
from __future__ import annotations

import sys
import threading

import rclpy
from rclpy.executors import SingleThreadedExecutor

from uav_coverage_ros.run import Start, cleanup, ending_quietly_on_shutdown, starting

from .observer_node import choose_node
from .sim_services import RequestQueue, SimServices


def _spin_quietly(executor) -> None:
    """The services thread: spin until the executor or the context shuts down."""
    with ending_quietly_on_shutdown():
        executor.spin()


def run(sim_cls, args=None) -> None:
    """Spin the node ``choose_node`` picks (``sim_cls`` or the observer) and the services."""
    requests = RequestQueue()
    node = services = None
    executor = svc_executor = svc_thread = None
    start = Start()
    try:
        with ending_quietly_on_shutdown():
            # rcl and DDS calls with the stop signals deferred (uav_coverage_ros.run.starting);
            # the services thread inherits the blocked mask: signals go to this thread only
            with starting("sim_node") as start:
                rclpy.init(args=args)
                executor = SingleThreadedExecutor()
                svc_executor = SingleThreadedExecutor()
                node = choose_node(requests, sim_cls)
                services = SimServices(requests,
                                       wait_s=max(30.0, 3 * node.p["intent_deadline_s"]))
                svc_executor.add_node(services)
                svc_thread = threading.Thread(target=_spin_quietly, args=(svc_executor,),
                                              name="sim_services", daemon=True)
                svc_thread.start()
                executor.add_node(node)
            while not start.code and rclpy.ok() and not node.finished:
                executor.spin_once(timeout_sec=0.5)
    finally:
        # a second SIGINT (launch sends one) must not break the cleanup: run.cleanup holds it
        cleanup(lambda: requests.close("the simulator is shutting down"),
                lambda: svc_executor is not None and svc_executor.shutdown(timeout_sec=1.0),
                lambda: svc_thread is not None and svc_thread.join(timeout=2.0),
                *[n.destroy_node for n in (services, node) if n is not None],
                rclpy.try_shutdown)
    if start.code:
        sys.exit(start.code)
