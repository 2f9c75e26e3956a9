"""Faults scripted from the command line (``--fault``), run by the mission while it flies.

One ``--fault`` holds one or more comma-separated items ``ACTION[:HOST]@WHEN[+DURATION]``:

- ``kill:uavN``        SIGKILL UAV N's policy node (``+3s``: start it again 3 s later)
- ``restart:uavN``     start UAV N's policy node again
- ``partition:HOST``   cut HOST (``uavN`` or ``ground``) off the radio (``+2s``: heal 2 s later)
- ``heal:HOST``        put HOST back on the radio
- ``kill-sim``         SIGKILL the ground simulator; the drones' policy nodes log that no state
                       came and wait; the mission ends after their ``state_timeout_s``

``WHEN`` is ``stepK`` (once the simulator's status reaches step K) or ``Ts`` (T seconds after
the first round). An item without ``:HOST`` takes the host of the item before it:
``--fault kill:uav1@step5,restart@step8``. Examples: ``--fault partition:uav2@step4+2s``,
``--fault kill-sim@step6``.
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from typing import Optional

ACTIONS = ("kill", "restart", "partition", "heal", "kill-sim")
_ITEM = re.compile(r"^(?P<action>[a-z-]+)(?::(?P<host>[a-z0-9]+))?@(?P<when>step\d+|\d+(?:\.\d+)?s)"
                   r"(?:\+(?P<dur>\d+(?:\.\d+)?)s)?$")


class FaultError(ValueError):
    """A --fault text that cannot be read; the message says what to write."""


@dataclass(frozen=True)
class Fault:
    action: str
    host: str = ""
    step: Optional[int] = None      # trigger: the status reached this step
    after_s: Optional[float] = None  # trigger: seconds after the first round
    duration_s: Optional[float] = None   # kill / partition: undo after this long

    def describe(self) -> str:
        when = f"step {self.step}" if self.step is not None else f"{self.after_s:g} s"
        what = self.action + (f" {self.host}" if self.host else "")
        return what + f" at {when}" + (f" for {self.duration_s:g} s" if self.duration_s else "")


def parse_faults(texts, hosts: Optional[set] = None) -> list[Fault]:
    """The faults of every ``--fault`` text; FaultError naming the bad item. ``hosts``: the
    names that exist (``ground``, ``uav0``, ...), checked when given."""
    out: list[Fault] = []
    for text in texts or ():
        prev_host = ""
        for item in filter(None, (i.strip() for i in text.split(","))):
            m = _ITEM.match(item)
            if not m or m.group("action") not in ACTIONS:
                raise FaultError(f"--fault {item!r}: write ACTION[:HOST]@stepK[+Ds] or "
                                 f"ACTION[:HOST]@Ts, ACTION one of {', '.join(ACTIONS)} "
                                 "(e.g. kill:uav1@step5+3s, partition:uav2@step4+2s, "
                                 "kill-sim@step6)")
            action, host = m.group("action"), m.group("host") or ""
            if action == "kill-sim":
                if host:
                    raise FaultError(f"--fault {item!r}: kill-sim takes no host")
            else:
                host = host or prev_host
                if not host:
                    raise FaultError(f"--fault {item!r}: name the host, e.g. {action}:uav1@...")
                if action in ("kill", "restart") and not host.startswith("uav"):
                    raise FaultError(f"--fault {item!r}: {action} is for a UAV's policy node "
                                     "(uavN); use kill-sim for the simulator")
                if hosts is not None and host not in hosts:
                    raise FaultError(f"--fault {item!r}: no host {host!r}; the hosts are "
                                     + ", ".join(sorted(hosts)))
            dur = m.group("dur")
            if dur and action not in ("kill", "partition"):
                raise FaultError(f"--fault {item!r}: +{dur}s is for kill and partition only")
            when = m.group("when")
            step = int(when[4:]) if when.startswith("step") else None
            after = float(when[:-1]) if step is None else None
            out.append(Fault(action, host, step, after, float(dur) if dur else None))
            prev_host = host
    return out


@dataclass
class FaultScript:
    """The faults not yet done; ``poll`` runs those that are due on ``mission`` (a
    ``hosts.mission.NetnsMission``)."""

    faults: list[Fault]
    say: object = print
    first_round_t: Optional[float] = None
    timed: list = field(default_factory=list)    # [(monotonic t, Fault)]: undo steps
    log: list = field(default_factory=list)      # [{"fault", "step", "t_s"}]
    sim_killed_t: Optional[float] = None

    def __post_init__(self):
        self.pending = list(self.faults)

    @property
    def done(self) -> bool:
        return not self.pending and not self.timed

    def poll(self, status: Optional[dict], mission, now: Optional[float] = None) -> None:
        now = time.monotonic() if now is None else now
        if status is None:
            return
        if self.first_round_t is None:
            self.first_round_t = now
        step = int(status.get("step", 0))
        for f in list(self.pending):
            due = (f.step is not None and step >= f.step) or (
                f.after_s is not None and now - self.first_round_t >= f.after_s)
            if due:
                self.pending.remove(f)
                self._do(f, mission, step, now)
        for t, f in list(self.timed):
            if now >= t:
                self.timed.remove((t, f))
                self._do(f, mission, step, now)

    def _do(self, f: Fault, mission, step: int, now: float) -> None:
        import signal

        if f.action == "kill":
            mission.kill(f.host, signal.SIGKILL)
            if f.duration_s:
                self.timed.append((now + f.duration_s, Fault("restart", f.host)))
        elif f.action == "restart":
            mission.start_policy(int(f.host[3:]))
        elif f.action == "partition":
            mission.hosts.partition(f.host)
            if f.duration_s:
                self.timed.append((now + f.duration_s, Fault("heal", f.host)))
        elif f.action == "heal":
            mission.hosts.heal(f.host)
        elif f.action == "kill-sim":
            mission.kill("sim", signal.SIGKILL)
            self.sim_killed_t = now
        t_s = now - (self.first_round_t or now)
        self.log.append({"fault": f.action, "host": f.host, "step": step, "t_s": round(t_s, 3)})
        self.say(f"fault: {f.action}{' ' + f.host if f.host else ''} at step {step} "
                 f"({t_s:.1f} s after the first round)")
