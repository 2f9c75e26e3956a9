"""Any OpenAI-compatible chat server (vLLM, Ollama, llama.cpp server, ...) through the
official ``openai`` SDK.

- Base URL: the ``base_url`` argument, else ``OPENAI_BASE_URL`` (the SDK's variable); one is
  required, e.g. ``http://localhost:8000/v1`` (vLLM), ``http://localhost:11434/v1`` (Ollama),
  ``http://localhost:8080/v1`` (llama.cpp server).
- Key: the ``api_key`` argument, else ``OPENAI_API_KEY``, else the placeholder ``"EMPTY"``
  (local servers accept any). Sent as ``Authorization: Bearer``; never logged, traced or left
  in an error text.
- Structured output: ``response_format={"type": "json_schema", "json_schema": {...}}``
  (``response_format="json_object"`` or ``None`` for servers without schema support).
- The SDK's own retries are off (``max_retries=0``): ``base.call_with_retries`` retries
  408/429/5xx, timeouts and dropped connections, waiting ``Retry-After`` / ``retry-after-ms``.
- ``finish_reason`` ``length`` is returned as ``"MAX_TOKENS"``.
"""
from __future__ import annotations

import os
from typing import Optional

from .base import (RETRYABLE_STATUS, BackendError, Completion, LLMBackend, RetryPolicy,
                   normalise_finish, parse_retry_delay, scrub)

BASE_URL_ENV = "OPENAI_BASE_URL"
KEY_ENV = "OPENAI_API_KEY"
RESPONSE_FORMATS = ("json_schema", "json_object", None)


class OpenAIBackend(LLMBackend):
    """Chat completions with a system and a user message; the answer is
    ``choices[0].message.content``."""

    name = "openai"

    def __init__(self, model: str, *, base_url: Optional[str] = None,
                 api_key: Optional[str] = None, timeout_s: float = 60.0,
                 retry: Optional[RetryPolicy] = None, temperature: Optional[float] = 0.0,
                 max_tokens: Optional[int] = None,
                 response_format: Optional[str] = "json_schema"):
        import openai

        if not model:
            raise BackendError("config", "no model name: pass model=... (the name the server "
                               "serves, e.g. 'Qwen/Qwen2.5-7B-Instruct' or 'llama3.1')")
        base_url = base_url or os.environ.get(BASE_URL_ENV)
        if not base_url:
            raise BackendError("config", "no server URL: pass base_url=... or set "
                               "OPENAI_BASE_URL (e.g. http://localhost:8000/v1)")
        if response_format not in RESPONSE_FORMATS:
            raise BackendError("config", f"response_format must be one of {RESPONSE_FORMATS}, "
                               f"got {response_format!r}")
        if timeout_s <= 0:
            raise BackendError("config", f"timeout_s must be > 0 seconds, got {timeout_s}")
        key = api_key or os.environ.get(KEY_ENV) or "EMPTY"
        self.model = model
        self.base_url = base_url
        self.timeout_s = float(timeout_s)
        self.retry = retry or RetryPolicy()
        self._secrets = (key,) if key != "EMPTY" else ()
        self._temperature = temperature
        self._max_tokens = max_tokens
        self._format = response_format
        self._openai = openai
        self._client = openai.OpenAI(api_key=key, base_url=base_url, timeout=self.timeout_s,
                                     max_retries=0)

    def describe(self) -> dict:
        d = super().describe()
        d["base_url"] = self.base_url
        return d

    def _request(self, prompt) -> dict:
        kwargs: dict = {
            "model": self.model,
            "messages": [{"role": "system", "content": prompt.system},
                         {"role": "user", "content": prompt.user}],
        }
        if self._format == "json_schema":
            kwargs["response_format"] = {"type": "json_schema", "json_schema": {
                "name": "uav_q_values", "schema": prompt.schema, "strict": True}}
        elif self._format == "json_object":
            kwargs["response_format"] = {"type": "json_object"}
        if self._temperature is not None:
            kwargs["temperature"] = self._temperature
        if self._max_tokens:
            kwargs["max_tokens"] = self._max_tokens
        return kwargs

    def _attempt(self, prompt, timeout_s: float) -> Completion:
        oa = self._openai
        try:
            r = self._client.chat.completions.create(**self._request(prompt), timeout=timeout_s)
        except oa.APITimeoutError:
            raise BackendError("timeout", f"no answer within {timeout_s:.2f} s",
                               retryable=True) from None
        except oa.APIConnectionError as e:
            cause = e.__cause__
            what = f"{type(cause).__name__}: {cause}" if cause else str(e)
            raise BackendError("connection", scrub(what[:300], self._secrets),
                               retryable=True) from None
        except oa.APIStatusError as e:
            code = int(e.status_code)
            delay = parse_retry_delay(e.body if isinstance(e.body, dict) else None,
                                      getattr(e.response, "headers", None))
            kind = ("rate_limit" if code == 429 else "server" if code >= 500 else
                    "timeout" if code == 408 else "auth" if code in (401, 403) else
                    "bad_request")
            raise BackendError(kind, scrub(f"HTTP {code}: {e.message}"[:500], self._secrets),
                               status=code, retryable=code in RETRYABLE_STATUS,
                               retry_after=delay) from None
        except oa.APIResponseValidationError as e:
            raise BackendError("server", scrub(f"unreadable response: {e}"[:300],
                                               self._secrets), retryable=True) from None
        choices = getattr(r, "choices", None) or []
        usage = getattr(r, "usage", None)
        n_in = int(getattr(usage, "prompt_tokens", 0) or 0)
        n_out = int(getattr(usage, "completion_tokens", 0) or 0)
        model = getattr(r, "model", None) or self.model
        if not choices:
            return Completion("", "NO_CANDIDATES", n_in, n_out, 0.0, model)
        c = choices[0]
        text = getattr(c.message, "content", None) or ""
        return Completion(text, normalise_finish(c.finish_reason), n_in, n_out, 0.0, model)
