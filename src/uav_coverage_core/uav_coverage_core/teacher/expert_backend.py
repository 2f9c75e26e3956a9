"""The built-in expert as an LLM backend: the teacher with no network.

``ExpertBackend`` answers the teacher's prompt with the JSON object an LLM is asked for
(``uav_id``, ``current_position``, ``q_values: [{cell, score, reason}]``), scored by the
planner registered as ``expert`` (``planners.expert.ExpertPlanner``). The answer then goes
the whole way an LLM's answer goes: ``parse_answer`` checks it, ``LLMPlanner`` traces it,
meters it (0 tokens, $0) and falls back when it must. Scores are written with ``repr``
precision, so the parsed values are the expert's own floats and ``--policy llm
--llm-backend expert`` flies the moves ``--policy expert`` flies.

A prompt is text; the expert needs the Snapshot the prompt was built from. ``ExpertTeacher``
(an ``LLMPlanner``) binds (snapshot, UAV, claimed cells) to its backend before each question,
so the backend answers only through it. Its answers are never cached: the expert's plan
depends on the whole mission so far, which the prompt does not hold.
"""
from __future__ import annotations

import json
import time
from typing import Any, Optional

from ..planners.base import ActionValues, Planner
from ..world.grid import Cell
from ..world.snapshot import Snapshot
from .backends.base import BackendError, Completion, LLMBackend, RetryPolicy
from .llm_planner import LLMPlanner

EXPERT_MODEL = "expert"


class ExpertBackend(LLMBackend):
    """Answers a bound question with the expert planner's scores and reasons."""

    name = "expert"
    model = EXPERT_MODEL
    timeout_s = 30.0
    retry = RetryPolicy(attempts=1)
    in_process = True   # the expert's plan is the fallback's too: never leave it in a thread

    def __init__(self, planner: Optional[Planner] = None):
        if planner is None:
            from ..planners.registry import make_planner
            planner = make_planner("expert")
        self.planner = planner
        self._question: Optional[tuple[Snapshot, int, dict[int, Cell]]] = None

    def bind(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> None:
        """The situation the next prompt is about (what the prompt text was built from)."""
        self._question = (snap, int(uav_id), dict(claimed))

    def reset(self, seed: int = 0) -> None:
        self.planner.reset(seed)
        self._question = None

    def _attempt(self, prompt, timeout_s: float) -> Completion:
        t0 = time.monotonic()
        if self._question is None or self._question[1] != prompt.uav_id:
            raise BackendError("config", f"the expert backend has no snapshot for UAV "
                               f"{prompt.uav_id}: ask it through ExpertTeacher")
        snap, uav_id, claimed = self._question
        values = self.planner.score(snap, uav_id, claimed)
        text = answer_text(values, snap.agent(uav_id).cell)
        return Completion(text, "STOP", 0, 0, time.monotonic() - t0, self.model)

    def describe(self) -> dict:
        return {"backend": self.name, "model": self.model, "planner": self.planner.name}


def answer_text(values: ActionValues, current: Cell) -> str:
    """The answer JSON of ``values`` (scores at full float precision)."""
    return json.dumps({
        "uav_id": int(values.uav_id),
        "current_position": [int(current[0]), int(current[1])],
        "q_values": [{"cell": [int(c[0]), int(c[1])], "score": float(s), "reason": str(r)}
                     for c, s, r in zip(values.cells, values.scores, values.reasons)],
    })


class ExpertTeacher(LLMPlanner):
    """An ``LLMPlanner`` asking an ``ExpertBackend``; keyword arguments as ``LLMPlanner``'s
    (``cache`` is refused: see the module text)."""

    def __init__(self, backend: Optional[ExpertBackend] = None, **kwargs: Any):
        if kwargs.get("cache") is not None:
            raise ValueError("the expert backend's answers cannot be cached (its plan depends "
                             "on the whole mission): leave the cache out")
        self.expert = backend or ExpertBackend()
        kwargs.setdefault("fallback", self.expert.planner)   # the same plan, should it be asked
        prices = {EXPERT_MODEL: {"input": 0.0, "output": 0.0}}
        if isinstance(kwargs.get("prices"), dict):
            prices.update(kwargs["prices"])
        elif kwargs.get("prices") is not None:
            raise ValueError("the expert backend costs nothing: give it no price file")
        kwargs["prices"] = prices
        super().__init__(self.expert, **kwargs)

    def reset(self, seed: int = 0) -> None:
        super().reset(seed)
        self.expert.reset(seed)

    def score(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> ActionValues:
        self.expert.bind(snap, uav_id, claimed)
        return super().score(snap, uav_id, claimed)

    def rescore_with_correction(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell],
                                conflict: Any) -> ActionValues:
        self.expert.bind(snap, uav_id, claimed)
        return super().rescore_with_correction(snap, uav_id, claimed, conflict)
