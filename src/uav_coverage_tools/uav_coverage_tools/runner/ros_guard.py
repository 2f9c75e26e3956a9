"""What keeps a run whole (issue 15; headless runs too since issue 25): one run per ``--out``
folder (an ``fcntl`` lock), and the warning when rounds ran into the intent deadline. ROS-free.

``OutLock(out)`` holds ``out/.uav-coverage.lock`` with ``flock(LOCK_EX | LOCK_NB)`` for the
run's whole life (nodes, bag, summary); a second run into the same folder is refused at once
(``OutLockBusy``, naming the holder's pid) instead of both destroying each other's bag. The
lock goes with the process: a killed run leaves no stale lock.
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path
from typing import Optional

LOCK_NAME = ".uav-coverage.lock"


class OutLockBusy(RuntimeError):
    """Another run holds the output folder."""


class OutLock:
    """The lock on one output folder (created if missing). Use as a context manager."""

    def __init__(self, out: str | Path):
        self.out = Path(out)
        self._file = None

    def acquire(self) -> "OutLock":
        created = not self.out.exists()
        self.out.mkdir(parents=True, exist_ok=True)
        path = self.out / LOCK_NAME
        f = open(path, "a+")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.seek(0)
            holder = f.read().strip() or "?"
            f.close()
            if created:       # cannot happen (a new folder has no holder); leave nothing
                os.rmdir(self.out)
            raise OutLockBusy(f"--out {self.out} is in use by another `uav-coverage run` "
                              f"(pid {holder}): give another --out folder or wait for it to "
                              "end") from None
        f.seek(0)
        f.truncate()
        f.write(f"{os.getpid()}\n")
        f.flush()
        self._file = f
        return self

    def release(self) -> None:
        if self._file is not None:
            self._file.close()      # closing drops the flock
            self._file = None

    def __enter__(self) -> "OutLock":
        return self if self._file is not None else self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def deadline_warning(data: dict, deadline_s: float) -> Optional[str]:
    """The summary's warning when rounds ran into the simulator's intent deadline (a round
    that ended with UAVs missing waited the whole ``deadline_s``), else None."""
    missing = (data.get("ros") or {}).get("missing") or {}
    rounds = int((data.get("ros") or {}).get("round_time", {}).get("count", 0))
    if not missing:
        return None
    uavs = sorted({int(u) for ids in missing.values() for u in ids})
    return (f"{len(missing)} of {rounds} rounds ran into the intent deadline of {deadline_s:g} s "
            f"(UAVs {uavs} sent no intent in time; they stayed): raise --intent-deadline if "
            "the policy needs longer")
