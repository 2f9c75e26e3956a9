"""The simulator's services ``/swarm/fail_uav`` and ``/swarm/add_uav``.

A request takes effect at the next step boundary, so its answer can say the step (and, for a
join, the cell). The services live on a small node of their own, spun by its own executor in a
second thread (started by ``main``, not by a constructor): its callback hands the request to
the simulator thread through ``RequestQueue`` and blocks until the simulator has applied it at
the boundary. The simulator's own executor stays single-threaded and never waits.
"""
from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Optional

from rclpy.node import Node
from uav_coverage_msgs.srv import AddUav, FailUav


@dataclass
class Pending:
    """One request waiting for a step boundary. ``result``: the response fields."""

    kind: str                      # "fail" or "add"
    request: Any
    done: threading.Event = field(default_factory=threading.Event)
    result: dict = field(default_factory=dict)

    def resolve(self, **result) -> None:
        self.result = result
        self.done.set()


class RequestQueue:
    """Requests from the service thread to the simulator thread (thread-safe)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._queue: deque[Pending] = deque()
        self._closed: Optional[str] = None

    def submit(self, kind: str, request: Any) -> Pending:
        p = Pending(kind, request)
        with self._lock:
            if self._closed is None:
                self._queue.append(p)
                return p
            reason = self._closed
        p.resolve(success=False, message=reason)
        return p

    def drain(self) -> list[Pending]:
        with self._lock:
            out = list(self._queue)
            self._queue.clear()
        return out

    def close(self, reason: str) -> None:
        """No more boundaries (the mission is over): answer what waits, refuse what comes."""
        with self._lock:
            self._closed = reason
            left = list(self._queue)
            self._queue.clear()
        for p in left:
            p.resolve(success=False, message=reason)


class SimServices(Node):
    """Serves ``/swarm/fail_uav`` and ``/swarm/add_uav`` (absolute: one simulator serves the
    whole swarm) by queueing each request for the simulator thread."""

    def __init__(self, queue: RequestQueue, wait_s: float = 30.0):
        super().__init__("sim_services")
        self._queue = queue
        self._wait_s = wait_s
        self.create_service(FailUav, "/swarm/fail_uav", self._on_fail)
        self.create_service(AddUav, "/swarm/add_uav", self._on_add)

    def _wait(self, kind: str, request) -> dict:
        p = self._queue.submit(kind, request)
        if not p.done.wait(self._wait_s):
            return {"success": False,
                    "message": f"no step boundary within {self._wait_s:g} s; not applied"}
        return p.result

    def _on_fail(self, request: FailUav.Request, response: FailUav.Response):
        r = self._wait("fail", request)
        response.success = bool(r.get("success", False))
        response.message = str(r.get("message", ""))
        response.step = int(r.get("step", 0))
        self.get_logger().info(f"fail_uav {request.uav_id}: {response.message}")
        return response

    def _on_add(self, request: AddUav.Request, response: AddUav.Response):
        r = self._wait("add", request)
        response.success = bool(r.get("success", False))
        response.message = str(r.get("message", ""))
        response.step = int(r.get("step", 0))
        response.x, response.y = int(r.get("x", 0)), int(r.get("y", 0))
        self.get_logger().info(f"add_uav {request.uav_id}: {response.message}")
        return response
