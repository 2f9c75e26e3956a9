"""Build the live teacher by backend name, and report what it cost; shared by ``uav-coverage
run --policy llm`` (headless) and the ROS teacher node, so both teach and trace the same way.

``make_teacher("gemini" | "openai" | "expert", ...)`` returns an ``LLMPlanner``: the LLM
backends through ``backends.make_backend`` (the SDKs, retries, timeouts), ``expert`` through
``expert_backend.ExpertTeacher`` (no network). The fallback is the built-in expert for all.
``teacher_report`` gives the mission's sums (calls, tokens, dollars, seconds, fallbacks,
corrections, circuit-breaker openings and the decisions it answered without asking);
``write_traces`` one JSON line per decision (``TeacherTrace``). Neither holds the API key:
backends keep it to themselves and scrub it from their errors. ``check_teacher_options``
checks the server URL and the cache folder before anything starts (the CLI and the node).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Optional, Union

from .backends import BackendError, RetryPolicy, make_backend
from .backends.base import check_base_url
from .llm_planner import LLMPlanner

TEACHER_BACKENDS = ("gemini", "openai", "expert")


def check_teacher_options(backend: str, base_url: str = "",
                          cache_dir: Union[None, str, Path] = None) -> None:
    """ValueError, one line saying what to fix, for a server URL that is not http(s)://HOST
    or a cache that names a file (or a folder that cannot be made or written)."""
    if base_url:
        if backend == "expert":
            raise ValueError("the expert backend has no server: drop the server URL")
        try:
            check_base_url(base_url)
        except BackendError as e:
            raise ValueError(e.message) from None
    if cache_dir:
        path = Path(cache_dir)
        if path.exists() and not path.is_dir():
            raise ValueError(f"the cache {path} is a file, not a folder: give a folder (it is "
                             "made if missing)")
        probe = path
        while not probe.exists() and probe != probe.parent:
            probe = probe.parent
        if not probe.is_dir():
            raise ValueError(f"the cache folder {path} cannot be made: {probe} is a file")
        if not os.access(probe, os.W_OK | os.X_OK):
            raise ValueError(f"the cache folder {path} cannot be written ({probe} is not "
                             "writable)")


def make_teacher(backend: str, *, model: str = "", base_url: str = "",
                 cache_dir: Union[None, str, Path] = None, timeout_s: float = 30.0,
                 attempts: int = 4, retries: int = 2, decision_budget_s: float = 120.0,
                 prices: Union[None, str, Path, dict] = None,
                 api_version: Optional[str] = None,
                 max_output_tokens: Optional[int] = None,
                 breaker_failures: int = 3, breaker_cooldown_s: float = 30.0) -> LLMPlanner:
    """The teacher of ``backend``.

    model: the model name ("" = gemini-2.5-flash for gemini; required for openai).
    base_url: the server ("" = the SDK's default / its environment variable).
    cache_dir: answers cached on disk there (LLM backends only). timeout_s [s]: one HTTP try.
    attempts: HTTP tries per question. retries: re-asks after a bad answer.
    decision_budget_s [s]: wall-time bound on one UAV's decision. prices: price overrides
    (dict or file). breaker_failures / breaker_cooldown_s [s]: the circuit breaker (after that
    many failed decisions in a row the fallback decides for that long; 0 failures: off).
    Raises ValueError (bad name or value) or ``BackendError`` kind ``config`` (no key, no
    model, no URL), each naming what to set.
    """
    if backend not in TEACHER_BACKENDS:
        raise ValueError(f"unknown teacher backend {backend!r}: choose one of "
                         f"{', '.join(TEACHER_BACKENDS)}")
    if timeout_s <= 0 or decision_budget_s <= 0:
        raise ValueError(f"timeout_s ({timeout_s}) and decision_budget_s "
                         f"({decision_budget_s}) must be > 0 seconds")
    if attempts < 1:
        raise ValueError(f"attempts must be >= 1, got {attempts}")
    check_teacher_options(backend, base_url, cache_dir)
    if backend == "expert":
        from .expert_backend import ExpertTeacher

        if model and model != "expert":
            raise ValueError(f"the expert backend has no model to choose (got {model!r})")
        return ExpertTeacher(retries=retries, decision_budget_s=decision_budget_s)
    kwargs: dict = {"timeout_s": float(timeout_s), "retry": RetryPolicy(attempts=int(attempts))}
    if base_url:
        kwargs["base_url"] = base_url
    if backend == "gemini":
        if model:
            kwargs["model"] = model
        if api_version:
            kwargs["api_version"] = api_version
        if max_output_tokens:
            kwargs["max_output_tokens"] = int(max_output_tokens)
        llm = make_backend("gemini", **kwargs)
    else:
        if not model:
            raise BackendError("config", "the openai backend needs a model name: the one the "
                               "server serves (--llm-model / parameter 'model')")
        if max_output_tokens:
            kwargs["max_tokens"] = int(max_output_tokens)
        llm = make_backend("openai", model=model, **kwargs)
    return LLMPlanner(llm, cache=cache_dir or None, prices=prices, retries=retries,
                      decision_budget_s=decision_budget_s, fallback=_expert(),
                      breaker_failures=breaker_failures, breaker_cooldown_s=breaker_cooldown_s)


def _expert():
    from ..planners.registry import make_planner
    return make_planner("expert")


def teacher_report(planner: LLMPlanner) -> dict:
    """The mission's teacher sums: the backend (``describe()``, never the key), the meter's
    calls, cache hits, tokens, dollars and seconds, and the decisions that fell back or were
    corrective re-queries."""
    traces = planner.traces
    inner = getattr(planner.backend, "inner", planner.backend)
    return {
        "backend": planner.backend.describe() if hasattr(planner.backend, "describe")
        else {"backend": inner.name, "model": inner.model},
        **planner.meter.mission(),
        "decisions": len(traces),
        "fallbacks": sum(t.fallback for t in traces),
        "corrections": sum(t.corrective for t in traces),
        "errors": sum(len(t.errors) for t in traces),
        "breaker_openings": sum(t.breaker_opened for t in traces),
        "breaker_open_decisions": sum(t.breaker == "open" for t in traces),
    }


def trace_line(trace) -> str:
    """One ``TeacherTrace`` as a JSON line."""
    return json.dumps(trace.to_dict(), sort_keys=True, separators=(",", ":"))


def write_traces(planner: LLMPlanner, path: Union[str, Path]) -> Path:
    """Every decision's trace, one JSON line each, into ``path`` (replaced)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8") as f:
        for t in planner.traces:
            f.write(trace_line(t) + "\n")
    return path
