"""LLM backends behind one interface (``LLMBackend.complete(prompt) -> Completion``).

The SDKs are imported when a backend is built, so the core imports without them."""
from __future__ import annotations

from .base import (BackendError, Completion, LLMBackend, RetryPolicy, call_with_retries,
                   parse_retry_delay, scrub)

BACKENDS = ("gemini", "openai")


def make_backend(name: str, **kwargs) -> LLMBackend:
    """``gemini`` (``GeminiBackend``) or ``openai`` (``OpenAIBackend``) with its keyword
    arguments."""
    if name == "gemini":
        from .gemini import GeminiBackend
        return GeminiBackend(**kwargs)
    if name == "openai":
        from .openai_backend import OpenAIBackend
        return OpenAIBackend(**kwargs)
    raise ValueError(f"unknown LLM backend {name!r}: choose one of {BACKENDS}")


__all__ = ["BACKENDS", "BackendError", "Completion", "LLMBackend", "RetryPolicy",
           "call_with_retries", "make_backend", "parse_retry_delay", "scrub"]
