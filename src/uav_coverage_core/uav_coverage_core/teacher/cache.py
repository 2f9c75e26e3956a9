"""An on-disk cache of teacher answers, so that rerunning a mission costs nothing.

The key is ``Prompt.digest(model)``: sha256 of (model, system text, user text, schema). Each
answer is one JSON file ``<dir>/<key[:2]>/<key>.json`` written atomically (temporary file, then
``os.replace``), so a crash never leaves half a file and concurrent writers do not clash. Only
answers the server gave are stored (failed calls are not); the file holds the answer text,
finish reason, token counts and model, never the API key.
"""
from __future__ import annotations

import json
import logging
import os
import tempfile
import time
from pathlib import Path
from typing import Optional, Union

from .backends.base import Completion, LLMBackend

log = logging.getLogger(__name__)


class ResponseCache:
    """``get(key)`` / ``put(key, completion)``; ``hits`` and ``misses`` count lookups."""

    def __init__(self, directory: Union[str, Path]):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.hits = 0
        self.misses = 0

    def _path(self, key: str) -> Path:
        if len(key) < 8 or not all(c in "0123456789abcdef" for c in key):
            raise ValueError(f"cache key must be a hex digest, got {key!r}")
        return self.dir / key[:2] / f"{key}.json"

    def get(self, key: str) -> Optional[Completion]:
        path = self._path(key)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            out = Completion.from_dict(data, cached=True)
        except (OSError, ValueError, KeyError, TypeError):
            self.misses += 1
            return None
        self.hits += 1
        return out

    def put(self, key: str, completion: Completion) -> None:
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(completion.to_dict(), f, sort_keys=True)
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise

    def __len__(self) -> int:
        return sum(1 for _ in self.dir.glob("*/*.json"))


class CachedBackend(LLMBackend):
    """A backend answered from a ``ResponseCache`` first; misses go to ``inner`` and are
    stored. Same ``name`` and ``model`` as ``inner``."""

    def __init__(self, inner: LLMBackend, cache: Union[ResponseCache, str, Path]):
        self.inner = inner
        self.cache = cache if isinstance(cache, ResponseCache) else ResponseCache(cache)
        self.name = inner.name
        self.model = inner.model
        self.timeout_s = inner.timeout_s
        self.retry = inner.retry

    def _attempt(self, prompt, timeout_s: float) -> Completion:  # pragma: no cover - unused
        return self.inner._attempt(prompt, timeout_s)

    def complete(self, prompt, *, deadline: Optional[float] = None) -> Completion:
        t0 = time.monotonic()
        key = prompt.digest(self.model)
        hit = self.cache.get(key)
        if hit is not None:
            return Completion(hit.text, hit.finish_reason, hit.input_tokens, hit.output_tokens,
                              time.monotonic() - t0, hit.model, 0, True)
        out = self.inner.complete(prompt, deadline=deadline)
        try:
            self.cache.put(key, out)
        except OSError as e:   # a full or read-only disk costs the cache, not the answer
            log.warning("teacher cache: could not store an answer in %s (%s)", self.cache.dir,
                        e.strerror or e)
        return out

    def describe(self) -> dict:
        d = self.inner.describe()
        d["cache"] = str(self.cache.dir)
        return d

    def __repr__(self) -> str:
        return f"CachedBackend({self.inner!r})"
