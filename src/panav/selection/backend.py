"""Chat backends: one small interface (messages in, text out) and the OpenAI-compatible one.

Any server that speaks the OpenAI Chat Completions API with images works through
:class:`OpenAICompatibleBackend`: OpenAI, Azure OpenAI (its ``/openai/v1`` endpoint),
OpenRouter, vLLM, Ollama, llama.cpp server, LM Studio. Another API (Anthropic, Gemini)
is one new class with a ``complete`` method.

The API key comes from the environment only (``OPENAI_API_KEY`` or ``PANAV_API_KEY``);
it is never logged, printed or written anywhere.
"""
from __future__ import annotations

import functools
import math
import os
import time
from dataclasses import dataclass, field
from email.utils import parsedate_to_datetime
from typing import Protocol
from urllib.parse import urlsplit, urlunsplit

API_KEY_VARS = ("PANAV_API_KEY", "OPENAI_API_KEY")
NO_KEY = "no-key"  # sent to servers that need none (local servers ignore it)
max_answer_bytes_default = 2_000_000  # [bytes] a reply larger than this is refused (a VLM answer is a few kB)
deadline_grace_s = 0.25  # [s] past a request's timeout before it is abandoned
INSECURE_KEY_VAR = "PANAV_ALLOW_INSECURE_KEY"  # =1: send the key over plain http to a non-loopback host


@dataclass(frozen=True)
class Completion:
    """One answer: its text (None when the server sent none) and token usage."""

    text: str | None
    usage: dict = field(default_factory=dict)
    finish_reason: str | None = None


class BackendError(Exception):
    """A failed call. ``retryable`` for 429, 5xx, timeouts and dropped connections."""

    def __init__(self, message: str, *, retryable: bool, retry_after_s: float | None = None,
                 status: int | None = None):
        super().__init__(message)
        self.retryable = retryable
        self.retry_after_s = retry_after_s
        self.status = status


class ChatBackend(Protocol):
    """What a selector needs from a model: messages in, text out."""

    model: str

    def complete(self, messages: list[dict], *, temperature: float, timeout_s: float) -> Completion:
        """Send one chat request; raise :class:`BackendError` on failure."""
        ...


def api_key_from_env() -> str | None:
    for var in API_KEY_VARS:
        v = os.environ.get(var)
        if v:
            return v
    return None


def public_url(url: str | None) -> str | None:
    """``url`` without user:password, query string or fragment (safe to write into outputs: keys hide there)."""
    if not url:
        return url
    parts = urlsplit(url)
    netloc = parts.hostname or ""
    if parts.port:
        netloc += f":{parts.port}"
    return urlunsplit((parts.scheme, netloc, parts.path, "", ""))


def check_base_url(url: str | None) -> None:
    """InputError unless ``url`` is an http(s) URL with a host and a valid port. The message never repeats
    the URL's user name, password or query (keys hide there)."""
    from ..errors import InputError

    if url is None:
        return
    hint = "give the server's URL with its scheme, e.g. http://127.0.0.1:8000/v1 (credentials go in the key variable)"
    if not isinstance(url, str) or "://" not in url:
        raise InputError("--vlm-base-url needs a scheme (http:// or https://)", hint=hint)
    try:
        parts = urlsplit(url)
        port = parts.port  # ValueError for 99999, abc
        host = parts.hostname
    except ValueError:
        raise InputError("--vlm-base-url is not a valid URL (its host or port cannot be read)", hint=hint) from None
    if parts.scheme not in ("http", "https") or not host:
        raise InputError("--vlm-base-url must be an http:// or https:// URL with a host", hint=hint)
    if port == 0:
        raise InputError("--vlm-base-url has port 0", hint=hint)


def is_loopback(host: str | None) -> bool:
    """True for localhost and loopback addresses (127.0.0.0/8, ::1)."""
    import ipaddress

    if not host:
        return False
    if host.lower() in ("localhost", "localhost.localdomain") or host.lower().endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def key_may_be_sent(base_url: str | None) -> bool:
    """Whether the API key may go to ``base_url``: over https, to a loopback host, or when the user opts in."""
    if not base_url:
        return True  # the OpenAI API, over https
    parts = urlsplit(base_url)
    if parts.scheme == "https" or is_loopback(parts.hostname):
        return True
    return os.environ.get(INSECURE_KEY_VAR, "") == "1"


def _retry_after(headers) -> float | None:
    if headers is None:
        return None
    v = headers.get("retry-after-ms")
    if v:
        try:
            return float(v) / 1000.0
        except ValueError:
            pass
    v = headers.get("retry-after")
    if not v:
        return None
    try:
        return max(0.0, float(v))
    except ValueError:
        try:
            return max(0.0, parsedate_to_datetime(v).timestamp() - time.time())
        except (TypeError, ValueError):
            return None


@functools.lru_cache(maxsize=8)
def _client(base_url: str | None, key: str):
    """One OpenAI client per server and key for the process, shared by every backend and thread (the SDK's client is
    thread-safe): its connections are pooled across requests, episodes and selectors, and its TLS context (the system's
    certificates, ~30 ms to load) is made once. Retries are ours (backoff with jitter, Retry-After, a total budget),
    so the SDK's are off."""
    import openai

    return openai.OpenAI(base_url=base_url, api_key=key, max_retries=0)


class OpenAICompatibleBackend:
    """The official ``openai`` SDK pointed at any ``base_url``.

    Parameters
    ----------
    model : str
    base_url : str, optional
        e.g. ``http://localhost:11434/v1`` (Ollama), ``http://localhost:8000/v1`` (vLLM);
        default: OpenAI.
    api_key : str, optional
        Default: from the environment; a local server needs none.
    """

    def __init__(self, model: str, *, base_url: str | None = None, api_key: str | None = None,
                 max_answer_bytes: int = max_answer_bytes_default):
        import openai

        self.model = model
        self.base_url = base_url
        self.max_answer_bytes = max_answer_bytes
        self._openai = openai
        key = api_key or api_key_from_env()
        if key and not key_may_be_sent(base_url):
            import warnings

            from ..errors import PanavWarning

            warnings.warn(f"not sending the API key to {public_url(base_url)} over plain http (set "
                          f"{INSECURE_KEY_VAR}=1 to allow it)", PanavWarning, stacklevel=2)
            key = None
        self._client = _client(base_url, key or NO_KEY)

    def complete(self, messages: list[dict], *, temperature: float, timeout_s: float) -> Completion:
        """One request, ended after ``timeout_s`` of wall time whatever the server does (a server that
        trickles its status line, headers or body included), refused past :attr:`max_answer_bytes`; a
        reply that is not a chat completion is a non-retryable :class:`BackendError`.

        The request runs in a worker thread that this call waits for at most ``timeout_s``: the
        deadline covers connecting, the headers and the body, whatever the transport's own
        per-read timeouts allow.
        """
        import threading

        out: dict = {}

        def work():
            try:
                out["value"] = self._complete(messages, temperature=temperature, timeout_s=timeout_s)
            except BaseException as e:  # handed to the caller
                out["error"] = e

        worker = threading.Thread(target=work, name="panav-vlm-request", daemon=True)
        worker.start()
        worker.join(timeout_s + deadline_grace_s)
        if worker.is_alive():  # abandoned: the thread ends when the server or the transport gives up
            raise BackendError(f"timed out after {timeout_s:g} s (no whole answer)", retryable=True)
        if "error" in out:
            raise out["error"]
        return out["value"]

    def _complete(self, messages: list[dict], *, temperature: float, timeout_s: float) -> Completion:
        import json

        oa = self._openai
        deadline = time.monotonic() + timeout_s
        try:
            with self._client.chat.completions.with_streaming_response.create(
                    model=self.model, messages=messages, temperature=temperature,
                    timeout=oa.Timeout(timeout_s, connect=min(timeout_s, 10.0))) as resp:
                body = bytearray()
                try:
                    for chunk in resp.iter_bytes():
                        body += chunk
                        if len(body) > self.max_answer_bytes:
                            raise BackendError(f"answer larger than {self.max_answer_bytes:,} bytes",
                                               retryable=False)
                        if time.monotonic() > deadline:
                            raise BackendError(f"timed out after {timeout_s:g} s (the answer was still arriving)",
                                               retryable=True)
                except BackendError:
                    raise
                except Exception as e:  # the transport's own errors while the body streams in
                    kind = "timed out" if "timeout" in type(e).__name__.lower() else "connection failed"
                    raise BackendError(f"{kind} while reading the answer ({type(e).__name__})",
                                       retryable=True) from e
        except oa.APITimeoutError as e:
            raise BackendError(f"timed out after {timeout_s:g} s", retryable=True) from e
        except oa.APIConnectionError as e:
            raise BackendError(f"connection failed ({type(e.__cause__ or e).__name__})", retryable=True) from e
        except oa.APIStatusError as e:
            status = e.status_code
            retry = status == 429 or status >= 500 or status == 408
            detail = "rate limited" if status == 429 else f"HTTP {status}"
            if status in (401, 403):
                detail += ": check the API key (OPENAI_API_KEY or PANAV_API_KEY)"
            elif status == 404:
                detail += f": unknown model '{self.model}' or wrong --vlm-base-url"
            raise BackendError(detail, retryable=retry, retry_after_s=_retry_after(e.response.headers),
                               status=status) from e
        except oa.OpenAIError as e:
            raise BackendError(f"{type(e).__name__}", retryable=False) from e
        try:
            from openai.types.chat import ChatCompletion

            r = ChatCompletion.model_validate(json.loads(bytes(body)))
        except (ValueError, TypeError, RecursionError):  # not JSON, not a chat completion, nested too deeply
            raise BackendError("malformed reply (not a chat completion)", retryable=False) from None
        choice = r.choices[0] if r.choices else None
        text = None
        if choice is not None and choice.message is not None:
            text = choice.message.content
            if text is None and getattr(choice.message, "refusal", None):
                text = None  # a refusal is an invalid vote
        usage = {}
        if r.usage is not None:
            usage = {k: v for k, v in r.usage.model_dump().items()  # NaN, 1e999 and 5000-digit counts dropped
                     if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) < 1e15}
        return Completion(text, usage, choice.finish_reason if choice is not None else None)
