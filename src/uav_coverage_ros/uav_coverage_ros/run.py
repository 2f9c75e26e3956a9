"""The ``main()`` of the nodes (Jazzy style) and a shutdown that survives a second signal.

A non-interactive ``ros2 launch`` (scripts, CI) forwards SIGINT to every node and may send a
second one; a user presses Ctrl-C twice. rclpy's handler turns the first SIGINT (or SIGTERM)
into a context shutdown (spin ends); a second one used to raise ``KeyboardInterrupt`` inside
the cleanup (``destroy_node``), printing a traceback and exiting -2. ``hold_signals`` makes
a further SIGINT a no-op once cleanup has begun (the process is already on its way out), so
the node closes its files and exits 0. SIGTERM during cleanup keeps its default action (the
process ends at once): the escalation of a supervisor (launch: SIGINT, then SIGTERM after
``sigterm_timeout``; ``uav-coverage run --ros`` likewise) still ends a cleanup that hangs.
"""
from __future__ import annotations

import signal
import sys
from contextlib import contextmanager
from typing import Callable

from .params import ParamError


def hold_signals() -> None:
    """From now on SIGINT does nothing (the process is shutting down already) and SIGTERM
    ends the process at once (a supervisor insisting)."""
    try:
        # SIG_IGN, not a Python no-op: the interpreter resets its own handlers to SIG_DFL as
        # it exits, and a SIGINT in those last moments would still kill the process (-2)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    except (ValueError, OSError):   # not the main thread: nothing to hold
        pass


def cleanup(*steps: Callable[[], None]) -> None:
    """Run each step with the signals held; a ``KeyboardInterrupt`` that got in before they
    were held does not stop the steps after it."""
    hold_signals()
    for step in steps:
        try:
            step()
        except KeyboardInterrupt:
            pass
    hold_signals()   # rclpy's shutdown puts back the handlers it found


def shut_down_mid_spin(error: Exception) -> bool:
    """Whether ``error`` is rclpy's ``RCLError`` of a spin that a SIGINT's context shutdown
    overtook (the executor setting up its wait just after the handler shut the context down:
    "failed to create timer: the given context is not valid"): a shutdown, not a fault."""
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    return isinstance(error, _rclpy.RCLError) and not rclpy.ok()


@contextmanager
def ending_quietly_on_shutdown():
    """Around a node's spin: Ctrl-C, SIGTERM, an external shutdown and the shutdown race
    (``shut_down_mid_spin``) end the block quietly; any other error goes on up."""
    from rclpy.executors import ExternalShutdownException

    try:
        yield
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as e:   # noqa: BLE001 - only the shutdown race is swallowed
        if not shut_down_mid_spin(e):
            raise


def run_node(factory, name: str, args=None) -> None:
    """The ``main()`` of a node that spins on its own: init, build the node with
    ``factory()``, spin; a ``ParamError`` is logged (in the node's namespace) and exits 2;
    Ctrl-C, SIGTERM and an external shutdown end quietly (a second Ctrl-C too); the node's
    ``close()`` (if it has one) runs before it is destroyed."""
    import rclpy

    rclpy.init(args=args)
    node = None
    code = 0
    try:
        with ending_quietly_on_shutdown():
            node = factory()
            rclpy.spin(node)
    except ParamError as e:
        error_logger(name).error(str(e))
        code = 2
    finally:
        hold_signals()   # first: a second SIGINT may already be on its way
        steps = []
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                steps.append(close)
            steps.append(node.destroy_node)
        steps.append(rclpy.try_shutdown)
        cleanup(*steps)
    if code:
        sys.exit(code)


def error_logger(name: str):
    """The logger a node called ``name`` gets from this process's command line (its
    namespace and remaps applied: ``uav3.policy_node``), for an error raised while the node
    was being built; the bare name's logger when no node can be made."""
    import rclpy

    try:
        probe = rclpy.create_node(name, start_parameter_services=False,
                                  enable_rosout=False)
    except Exception:   # noqa: BLE001 - a context already shut down, a bad remap
        return rclpy.logging.get_logger(name)
    logger = rclpy.logging.get_logger(probe.get_logger().name)
    probe.destroy_node()
    return logger
