"""A minimal OpenAI-compatible chat client (vLLM, SGLang, hosted APIs) on the standard library.

POST {endpoint}/chat/completions with one user message holding the image as a base64 `data:` URI
and the question text; retries with exponential back-off (and jitter) on timeouts, connection
errors, 408, 429 and 5xx; other HTTP errors fail at once.
"""

from __future__ import annotations

import base64
import json
import socket
import time
import urllib.error
import urllib.request
from dataclasses import dataclass

import numpy as np

RETRY_STATUS = {408, 409, 425, 429, 500, 502, 503, 504}


class RequestFailed(Exception):
    """A request that failed for good (after its retries, or on a non-retryable status)."""


class _Retryable(Exception):
    pass


def image_data_uri(data: bytes) -> str:
    """`data:image/png;base64,...` (or jpeg, by the file's magic bytes) for an image file's bytes."""
    mime = "image/jpeg" if data[:3] == b"\xff\xd8\xff" else "image/png"
    return f"data:{mime};base64," + base64.b64encode(data).decode("ascii")


@dataclass(frozen=True)
class ChatClient:
    """endpoint: base URL (…/v1); timeout_s: per request [s]; backoff_s: first retry delay [s], doubled each time."""

    endpoint: str
    model: str
    api_key: str | None = None
    timeout_s: float = 120.0
    retries: int = 4
    backoff_s: float = 1.0
    max_tokens: int = 1024
    temperature: float = 0.0
    system: str | None = None

    def payload(self, image: bytes, question: str) -> dict:
        """The chat-completions request body for one question."""
        msgs = [{"role": "system", "content": self.system}] if self.system else []
        msgs.append({"role": "user", "content": [
            {"type": "image_url", "image_url": {"url": image_data_uri(image)}},
            {"type": "text", "text": question}]})
        return {"model": self.model, "messages": msgs, "max_tokens": self.max_tokens,
                "temperature": self.temperature}

    def _post(self, body: bytes) -> str:
        headers = {"Content-Type": "application/json"}
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        req = urllib.request.Request(self.endpoint.rstrip("/") + "/chat/completions", data=body,
                                     headers=headers, method="POST")
        try:
            with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:
                raw = resp.read()
        except urllib.error.HTTPError as e:
            detail = e.read()[:200].decode("utf-8", "replace")
            if e.code in RETRY_STATUS:
                raise _Retryable(f"HTTP {e.code}: {detail}") from None
            raise RequestFailed(f"HTTP {e.code}: {detail}") from None
        except (urllib.error.URLError, TimeoutError, socket.timeout, ConnectionError, OSError) as e:
            raise _Retryable(f"{e.__class__.__name__}: {getattr(e, 'reason', e)}") from None
        try:
            content = json.loads(raw)["choices"][0]["message"]["content"]
        except (ValueError, KeyError, IndexError, TypeError):
            raise _Retryable(f"malformed response: {raw[:200]!r}") from None
        if isinstance(content, list):  # content parts
            content = "".join(p.get("text", "") for p in content if isinstance(p, dict))
        return "" if content is None else str(content)

    def complete(self, image: bytes, question: str, rng: np.random.Generator) -> tuple[str, int]:
        """The model's reply text and the number of attempts it took; RequestFailed when it gives up."""
        body = json.dumps(self.payload(image, question)).encode("utf-8")
        last = ""
        for attempt in range(self.retries + 1):
            try:
                return self._post(body), attempt + 1
            except _Retryable as e:
                last = str(e)
                if attempt < self.retries:
                    time.sleep(self.backoff_s * (2 ** attempt) * (0.5 + rng.random()))
        raise RequestFailed(f"gave up after {self.retries + 1} attempts: {last}")
