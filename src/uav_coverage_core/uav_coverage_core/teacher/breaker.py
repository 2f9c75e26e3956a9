"""A circuit breaker for the live teacher: after a run of failed decisions, stop asking for a
while and let the fallback decide.

- closed: every decision asks the server. ``failures`` failed decisions in a row (each one
  fell back: the backend gave up, or every answer was unusable) open the breaker.
- open: for ``cooldown_s`` [s] no decision asks; the fallback decides at once.
- then one decision asks (a probe): success closes the breaker (and resets the cooldown);
  failure opens it again for twice as long, at most ``max_cooldown_s``.

A server that never answers thus costs the mission ``failures`` decision budgets, then one
budget per probe, instead of one budget per UAV decision. ``failures=0`` switches it off.
"""
from __future__ import annotations

import logging
import time
from typing import Callable, Optional

log = logging.getLogger(__name__)

CLOSED, OPEN, PROBE = "closed", "open", "probe"


class CircuitBreaker:
    """``state()`` before a decision (``closed``, ``open``: do not ask, or ``probe``),
    ``record(ok)`` after it. ``openings``: how often it opened; ``skipped``: decisions it
    answered by the fallback without asking."""

    def __init__(self, failures: int = 3, cooldown_s: float = 30.0,
                 max_cooldown_s: float = 600.0, clock: Callable[[], float] = time.monotonic):
        if failures < 0:
            raise ValueError(f"breaker failures must be >= 0 (0: off), got {failures}")
        if cooldown_s <= 0 or max_cooldown_s < cooldown_s:
            raise ValueError(f"breaker cooldown must be > 0 s and at most its maximum, got "
                             f"{cooldown_s} s (max {max_cooldown_s} s)")
        self.failures = int(failures)
        self.cooldown_s = float(cooldown_s)
        self.max_cooldown_s = float(max_cooldown_s)
        self.clock = clock
        self.reset()

    def reset(self) -> None:
        """A new mission: closed, counters at 0."""
        self.in_a_row = 0
        self.open_until: Optional[float] = None
        self.probing = False
        self._next_cooldown = self.cooldown_s
        self.openings = 0
        self.skipped = 0

    def state(self) -> str:
        if self.open_until is None:
            return CLOSED
        if self.clock() < self.open_until:
            self.skipped += 1
            return OPEN
        self.probing = True
        return PROBE

    def seconds_left(self) -> float:
        return max(0.0, (self.open_until or 0.0) - self.clock())

    def record(self, ok: bool) -> bool:
        """The outcome of a decision that asked; True when this failure opened the breaker."""
        if ok:
            if self.open_until is not None:
                log.warning("teacher: the server answers again; the circuit breaker is closed")
            self.in_a_row, self.open_until, self.probing = 0, None, False
            self._next_cooldown = self.cooldown_s
            return False
        self.in_a_row += 1
        if not self.failures or (not self.probing and self.in_a_row < self.failures):
            return False
        cooldown = self._next_cooldown
        self.open_until = self.clock() + cooldown
        self._next_cooldown = min(self.max_cooldown_s, 2.0 * cooldown)
        self.probing = False
        self.openings += 1
        log.warning("teacher: %d failed decisions in a row; the circuit breaker is open, the "
                    "fallback decides for %.0f s before the server is asked again",
                    self.in_a_row, cooldown)
        return True

    def to_dict(self) -> dict:
        return {"failures": self.failures, "cooldown_s": self.cooldown_s,
                "max_cooldown_s": self.max_cooldown_s}
