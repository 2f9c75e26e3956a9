"""Bounds on one HTTP reply, for both SDKs' ``httpx`` clients: its size and its wall time.

``event_hooks(max_bytes)`` gives the ``event_hooks`` of an ``httpx`` client (the SDKs' own
``httpx2``, else ``httpx``). The request hook stamps when the try began; the response hook
refuses a ``Content-Length`` over ``max_bytes`` and wraps the body so that reading it stops
with ``ReplyTooLarge`` past ``max_bytes`` and with ``ReplyDeadline`` once the try's timeout
(the largest of the request's ``timeout`` values) has passed since it began, counted in wall
time, not per byte: a server that drips one byte a second cannot stretch a try.

These bound what a try costs even when ``base.run_bounded`` has already given up on it (the
abandoned thread ends at its own deadline). Both errors subclass ``httpx``'s own, so the SDKs
wrap them as they wrap any transport error; ``guard_error`` finds them again in the chain.
"""
from __future__ import annotations

import time
from typing import Optional

try:
    import httpx2 as httpx
except ImportError:  # pragma: no cover - the SDKs of requirements/llm.txt use httpx2
    import httpx  # type: ignore[no-redef]

MAX_REPLY_BYTES = 1 << 20   # 1 MiB: a full answer is a few KB of JSON
_T0 = "uav_coverage_t0"


class ReplyTooLarge(httpx.ReadError):
    """The body grew past the size cap."""


class ReplyDeadline(httpx.ReadTimeout):
    """The try's wall time ran out while the body was still arriving."""


def _limit_s(request) -> Optional[float]:
    t = request.extensions.get("timeout") or {}
    values = [v for v in t.values() if isinstance(v, (int, float)) and v > 0]
    return max(values) if values else None


class _GuardedStream(httpx.SyncByteStream):
    def __init__(self, inner, request, max_bytes: int, deadline: Optional[float]):
        self._inner, self._request = inner, request
        self._max, self._deadline = max_bytes, deadline

    def __iter__(self):
        n = 0
        for chunk in self._inner:
            n += len(chunk)
            if n > self._max:
                raise ReplyTooLarge(f"the reply passed {self._max} bytes", request=self._request)
            if self._deadline is not None and time.monotonic() > self._deadline:
                raise ReplyDeadline("the reply was still arriving when the try's time ran "
                                    "out", request=self._request)
            yield chunk

    def close(self) -> None:
        self._inner.close()


def event_hooks(max_bytes: int = MAX_REPLY_BYTES) -> dict:
    """``{"request": [...], "response": [...]}`` for ``httpx.Client(event_hooks=...)``."""
    if max_bytes < 1:
        raise ValueError(f"max_bytes must be >= 1, got {max_bytes}")

    def on_request(request) -> None:
        request.extensions[_T0] = time.monotonic()

    def on_response(response) -> None:
        request = response.request
        length = response.headers.get("content-length", "")
        if length.strip().isdigit() and int(length) > max_bytes:
            raise ReplyTooLarge(f"the reply announces {int(length)} bytes, more than the "
                                f"{max_bytes} allowed", request=request)
        limit = _limit_s(request)
        t0 = request.extensions.get(_T0)
        deadline = t0 + limit if (limit is not None and t0 is not None) else None
        response.stream = _GuardedStream(response.stream, request, max_bytes, deadline)

    return {"request": [on_request], "response": [on_response]}


def guard_error(exc: BaseException) -> Optional[BaseException]:
    """The ``ReplyTooLarge`` / ``ReplyDeadline`` in ``exc`` or its causes, else None."""
    seen = 0
    while exc is not None and seen < 8:
        if isinstance(exc, (ReplyTooLarge, ReplyDeadline)):
            return exc
        exc = exc.__cause__ or exc.__context__
        seen += 1
    return None
