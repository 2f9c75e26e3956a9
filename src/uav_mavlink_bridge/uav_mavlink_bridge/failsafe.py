"""The vehicle's own link-loss failsafe, read (and on request set) at connect. No ROS here.

``FailsafeCheck`` is a sans-IO state machine like ``MissionFlow``: ``start(now)`` sends one
``PARAM_REQUEST_READ`` (by name, index -1) per failsafe parameter of the autopilot
(``mav_params.FAILSAFE_PARAMS``), ``on_message(PARAM_VALUE, now)`` takes the answers,
``poll(now)`` resends what is unanswered after ``timeout_s`` (at most ``retries`` times).
With ``set_action`` (land / rtl / hold) it then writes the safe values with ``PARAM_SET`` and
counts a write as done only when the ``PARAM_VALUE`` that comes back carries the new value.
``finished``; ``values`` (name -> decoded value); ``unsafe`` (one line naming the parameter
whose value leaves a lost link without action, or None); ``detail``.
"""
from __future__ import annotations

from typing import Callable, Optional

from . import mav_params as mp


class FailsafeCheck:
    def __init__(self, send: Callable, encoder, target: tuple[int, int], autopilot: str,
                 mode: str, timeout_s: float = 1.0, retries: int = 3,
                 set_action: Optional[str] = None, loss_timeout_s: float = 5.0,
                 log: Optional[Callable[[str, str], None]] = None):
        self.send, self.encoder, self.target = send, encoder, target
        self.autopilot, self.mode = autopilot, mode
        self.timeout_s, self.retries = timeout_s, retries
        self.set_action, self.loss_timeout_s = set_action, loss_timeout_s
        self.log = log or (lambda level, text: None)
        self.names = mp.FAILSAFE_PARAMS[autopilot]
        self.bytewise = mp.bytewise(autopilot)
        self.values: dict = {}
        self.types: dict = {}
        self.writes: dict = {}              # name -> value being written
        self.state = "idle"                 # reading -> [writing] -> done
        self.attempts: dict = {}
        self.deadline = 0.0
        self.unsafe: Optional[str] = None
        self.detail = ""
        self.resends = 0

    @property
    def finished(self) -> bool:
        return self.state == "done"

    def start(self, now: float) -> None:
        self.state = "reading"
        for name in self.names:
            self._read(name, now)

    def _read(self, name: str, now: float) -> None:
        self.send(self.encoder.param_request_read_encode(*self.target, name.encode(), -1))
        self.attempts[name] = self.attempts.get(name, 0) + 1
        self.deadline = now + self.timeout_s

    def _write(self, name: str, now: float) -> None:
        ptype = self.types.get(name, mp.REAL32)
        wire = mp.encode(self.writes[name], ptype, self.bytewise)
        self.send(self.encoder.param_set_encode(*self.target, name.encode(), wire, ptype))
        self.attempts[name] = self.attempts.get(name, 0) + 1
        self.deadline = now + self.timeout_s

    def on_message(self, msg, now: float) -> bool:
        """A PARAM_VALUE; False when it is not one this check waits for."""
        name = mp.name_of(msg)
        if name not in self.names or self.state not in ("reading", "writing"):
            return False
        value = mp.decode(msg.param_value, int(msg.param_type), self.bytewise)
        self.types[name] = int(msg.param_type)
        self.values[name] = value
        if self.state == "writing" and name in self.writes and value == self._as_type(
                name, self.writes[name]):
            del self.writes[name]
            self.log("info", f"failsafe: {name} set to {value}")
        self._advance(now)
        return True

    def _as_type(self, name: str, value):
        return float(value) if self.types.get(name) == mp.REAL32 else int(value)

    def _advance(self, now: float) -> None:
        if self.state == "reading" and all(n in self.values for n in self.names):
            self.attempts = {}
            if self.set_action:
                want = mp.safe_settings(self.autopilot, self.set_action, self.loss_timeout_s,
                                        self.values)
                self.writes = {k: self._as_type(k, v) for k, v in want.items()}
            if self.writes:
                self.state = "writing"
                for name in self.writes:
                    self._write(name, now)
            else:
                self._done()
        elif self.state == "writing" and not self.writes:
            self._done()

    def _done(self) -> None:
        self.state = "done"
        self.unsafe = mp.unsafe_reason(self.autopilot, self.mode, self.values)
        shown = ", ".join(f"{k}={self.values[k]:g}" if isinstance(self.values[k], float)
                          else f"{k}={self.values[k]}" for k in self.names if k in self.values)
        self.detail = shown or "no failsafe parameter answered"

    def poll(self, now: float) -> None:
        if self.state not in ("reading", "writing") or now < self.deadline:
            return
        pending = ([n for n in self.names if n not in self.values] if self.state == "reading"
                   else list(self.writes))
        if any(self.attempts.get(n, 0) > self.retries for n in pending):
            writing = self.state == "writing"
            self._done()
            if writing and self.unsafe is None:
                n = pending[0]
                self.unsafe = (f"failsafe parameter {n}: PARAM_SET to {self.writes[n]} was not "
                               f"confirmed by a PARAM_VALUE after {self.retries + 1} tries "
                               f"(the vehicle says {self.values.get(n)})")
            return
        for n in pending:
            self.resends += 1
            (self._read if self.state == "reading" else self._write)(n, now)
