"""The processes of a ROS mission, without ROS: a ROS domain of the run's own, the node
command lines as ``ros2 run`` builds them, and node processes each in a process group of its
own, stopped with SIGINT, then SIGTERM, then SIGKILL (``runner.ros_mission`` puts them together).

ROS domain: ``ROS_DOMAIN_ID`` from the environment when the user set one; otherwise a free id
of 100..200 in a random order, held by a lock file in ``$TMPDIR/uav_coverage_domains/`` for as
long as the ``Domain`` lives, so two runs on one machine never share a domain.
"""
from __future__ import annotations

import ctypes
import fcntl
import os
import random
import signal
import subprocess
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

DOMAIN_IDS = range(100, 201)
LOCK_DIR = Path(tempfile.gettempdir()) / "uav_coverage_domains"
PR_SET_PDEATHSIG = 1


class RosMissionError(RuntimeError):
    """The mission could not run: a node failed to start or died, or it ran out of time."""


# ---------------------------------------------------------------------------- domain
@dataclass
class Domain:
    """A ROS domain id, and the lock that keeps other runs off it (None: the user's own)."""

    id: int
    lock: Optional[object] = None

    def release(self) -> None:
        if self.lock is not None:
            self.lock.close()   # closing the file drops the flock
            self.lock = None


def pick_domain(env: Optional[dict] = None, ids: range = DOMAIN_IDS) -> Domain:
    """``ROS_DOMAIN_ID`` of ``env`` (default os.environ) if set, else a free id of ``ids``
    (locked until ``Domain.release``)."""
    env = os.environ if env is None else env
    if env.get("ROS_DOMAIN_ID", "").strip():
        text = env["ROS_DOMAIN_ID"].strip()
        if not text.isdigit() or not 0 <= int(text) <= 232:
            raise RosMissionError(f"ROS_DOMAIN_ID={text!r} must be a whole number 0..232")
        return Domain(int(text))
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    order = list(ids)
    random.shuffle(order)
    for d in order:
        f = open(LOCK_DIR / f"{d}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        return Domain(d, f)
    raise RosMissionError(f"every ROS domain id {ids.start}..{ids.stop - 1} is "
                          f"taken by another run (locks in {LOCK_DIR}); set ROS_DOMAIN_ID")


# ------------------------------------------------------------------------ processes
def _child_setup() -> None:
    """In the child before exec: SIGTERM when the runner dies (the group is its own)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def ros_value(v) -> str:
    """A ``-p name:=value`` value as the ROS argument parser (YAML) reads it back."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(float(v))
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(ros_value(x) for x in v) + "]"
    return str(v)


def node_command(pkg: str, exe: str, *, env: dict, namespace: str = "",
                 params_file: Optional[str] = None, params: Optional[dict] = None) -> list[str]:
    """The command line ``ros2 run pkg exe --ros-args ...`` would run."""
    from uav_coverage_core.workspace import params_file as bringup_params, ros_executable

    path = ros_executable(pkg, exe, env=env)
    cmd = [str(path), "--ros-args"]
    if namespace:
        cmd += ["-r", f"__ns:={namespace}"]
    if params_file is None:
        default = bringup_params(exe.removesuffix("_node"), env)
        params_file = str(default) if default else None
    if params_file:
        cmd += ["--params-file", str(params_file)]
    for k, v in (params or {}).items():
        cmd += ["-p", f"{k}:={ros_value(v)}"]
    return cmd


@dataclass
class NodeProcess:
    """One node process in a process group of its own, its output in ``log``."""

    name: str
    cmd: list[str]
    log: Path
    popen: Optional[subprocess.Popen] = None
    started_at: float = 0.0

    def start(self, env: dict) -> "NodeProcess":
        self.log.parent.mkdir(parents=True, exist_ok=True)
        with open(self.log, "ab") as out:
            from uav_coverage_core.teacher.backends.base import redact_urls
            # the line names the node's arguments, never a URL's user info or query values
            out.write(f"$ {redact_urls(' '.join(self.cmd))}\n".encode())
            out.flush()
            self.popen = subprocess.Popen(self.cmd, env=env, stdout=out, stderr=subprocess.STDOUT,
                                          stdin=subprocess.DEVNULL, start_new_session=True,
                                          preexec_fn=_child_setup)
        self.started_at = time.monotonic()
        return self

    @property
    def running(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def signal(self, sig: int) -> None:
        if self.running:
            try:
                os.killpg(self.popen.pid, sig)
            except ProcessLookupError:
                pass

    def tail(self, lines: int = 15) -> str:
        try:
            return "\n".join(self.log.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


def stop_processes(procs: list[NodeProcess], grace_s: float = 5.0, term_s: float = 3.0) -> None:
    """SIGINT to every group, SIGTERM to those left after ``grace_s``, SIGKILL after
    ``term_s`` more; then reap every group (nothing is left behind)."""
    for sig, wait_s in ((signal.SIGINT, grace_s), (signal.SIGTERM, term_s), (signal.SIGKILL, 2.0)):
        live = [p for p in procs if p.running]
        if not live:
            break
        for p in live:
            p.signal(sig)
        end = time.monotonic() + wait_s
        while time.monotonic() < end and any(p.running for p in live):
            time.sleep(0.02)
    for p in procs:
        if p.popen is not None:
            try:
                os.killpg(p.popen.pid, signal.SIGKILL)   # stray grandchildren of the group
            except (ProcessLookupError, PermissionError):
                pass
            p.popen.wait()


@contextmanager
def signals_raise():
    """While inside: SIGTERM and SIGHUP raise KeyboardInterrupt like Ctrl-C (so ``finally``
    runs and stops the nodes)."""
    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    old = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
