"""VLM selection (paper, METHOD, "Optimal Path Inference"; EXPERIMENTS, "Experiment Setting").

Every candidate is shown to the model as a top-view picture with its id; N independent
samples (default 5, temperature 0.5) are sent concurrently, so five votes take about
the time of one call; the majority wins.

* Zero-shot chain of thought (Kojima et al.): the prompt asks for the reasoning before
  the answer, as JSON ``{"observation", "reasoning", "path_id"}``.
* Tie rule: among the ids with the most votes, the shortest candidate wins (then the
  lower id).
* An answer with no readable id, an id that is not a candidate, a refusal or an empty
  answer is an invalid vote and is asked again (a new sample) up to ``retries`` times.
* HTTP 429 and 5xx, timeouts and dropped connections are retried with exponential
  backoff and jitter, honouring Retry-After, up to ``transport_tries`` times per request
  and within ``deadline_s`` for the whole vote.
* Fewer than ``quorum`` valid votes (default: a majority of ``votes``) is a failure.
"""
from __future__ import annotations

import base64
import random
import time
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Mapping

from ..errors import InputError
from .backend import BackendError, ChatBackend, public_url
from .cache import AnswerCache, cache_key
from .parse import parse_answer

votes_default = 5
temperature_default = 0.5  # as the paper (GPT-4 Turbo, temperature 0.5)
timeout_default = 60.0  # [s] one request
retries_default = 2  # re-asks after an invalid answer, per vote
deadline_default = 120.0  # [s] all attempts of one vote, backoff included
transport_tries_default = 4  # tries of one request on 429/5xx/timeouts/dropped connections
backoff_base = 0.5  # [s] first backoff; doubles per failed try
backoff_cap = 30.0  # [s] longest single wait
max_votes = 50  # more samples than this buy nothing but cost
max_retries = 10  # re-asks after an invalid answer, per vote
max_timeout_s = 3600.0  # [s] one request


SETTING_FIELDS = {"model": "model", "base_url": "base_url", "votes": "votes", "temperature": "temperature",
                  "timeout": "timeout_s", "quorum": "quorum", "retries": "retries", "prompt": "prompt_file",
                  "api_key_env": "api_key_env", "max_concurrency": "max_concurrency",
                  "requests_per_minute": "requests_per_minute",
                  "price_per_1k_input_tokens": "price_per_1k_input_tokens",
                  "price_per_1k_output_tokens": "price_per_1k_output_tokens"}  #: config key -> VLMOptions field


@dataclass(frozen=True)
class VLMOptions:
    """How to ask the model."""

    model: str
    base_url: str | None = None
    votes: int = votes_default
    temperature: float = temperature_default
    timeout_s: float = timeout_default
    quorum: int | None = None  # default: a majority of votes
    retries: int = retries_default
    deadline_s: float = deadline_default
    transport_tries: int = transport_tries_default
    use_cache: bool = True
    prompt_file: str | None = None  # a system prompt of your own (the user template stays)
    name: str | None = None  # the profile's name ([vlm.NAME] in the config), None for the plain settings
    api_key_env: str | None = None  # the NAME of the environment variable holding this profile's key
    max_concurrency: int | None = None  # requests of this profile in flight at once, across episodes
    requests_per_minute: float | None = None  # this profile's request rate, across episodes
    price_per_1k_input_tokens: float | None = None
    price_per_1k_output_tokens: float | None = None

    def validate(self) -> None:
        """Every value checked for type, finiteness and range, naming its option (InputError)."""
        import math

        from ..config import looks_like_a_key
        from .backend import check_base_url

        if not self.model:
            raise InputError("no VLM model given", hint="use --vlm-model NAME or set PANAV_VLM_MODEL")
        check_base_url(self.base_url)
        if self.api_key_env is not None and looks_like_a_key(self.api_key_env):
            raise InputError(f"profile {self.name or '(plain)'}: api_key_env holds what looks like a key, not the "
                             "name of a variable", hint="api_key_env = \"MY_KEY_VARIABLE\"; export MY_KEY_VARIABLE=...")

        def whole(name, v, lo, hi):
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise InputError(f"{name} must be a whole number from {lo} to {hi}, got {v!r}")

        def real(name, v, lo, hi, *, lo_open=False):
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            if not ok or not (lo < v if lo_open else lo <= v) or not v <= hi:
                raise InputError(f"{name} must be a number in {'(' if lo_open else '['}{lo:g}, {hi:g}], got {v!r}")

        whole("--votes", self.votes, 1, max_votes)
        whole("--vlm-retries", self.retries, 0, max_retries)
        whole("transport tries", self.transport_tries, 1, 10)
        real("--temperature", self.temperature, 0.0, 2.0)
        real("--vlm-timeout", self.timeout_s, 0.0, max_timeout_s, lo_open=True)
        real("vote deadline", self.deadline_s, 0.0, 24 * 3600.0, lo_open=True)
        if self.quorum is not None:
            whole("--quorum", self.quorum, 1, self.votes)
        if self.max_concurrency is not None:
            whole("max_concurrency", self.max_concurrency, 1, 256)
        if self.requests_per_minute is not None:
            real("requests_per_minute", self.requests_per_minute, 0.0, 1e6, lo_open=True)
        for name in ("price_per_1k_input_tokens", "price_per_1k_output_tokens"):
            if getattr(self, name) is not None:
                real(name, getattr(self, name), 0.0, 1e6)

    @classmethod
    def from_settings(cls, settings: Mapping[str, Any], *, name: str | None = None,
                      use_cache: bool = True) -> "VLMOptions":
        """The options of merged settings (:func:`panav.config.resolve`, or a ``[vlm.NAME]`` profile of the
        config file, then ``name``): the settings' keys as in the config file; a missing one takes this
        class's default."""
        given = {f: settings.get(k) for k, f in SETTING_FIELDS.items() if k != "model"}
        return replace(cls(str(settings.get("model") or ""), name=name, use_cache=use_cache),
                       **{f: v for f, v in given.items() if v is not None})

    @property
    def label(self) -> str:
        """How the selector is named in results: ``vlm`` or ``vlm:NAME``."""
        return f"vlm:{self.name}" if self.name else "vlm"

    def api_key(self) -> str | None:
        """This profile's key from the environment (``api_key_env``), else the default variables'."""
        import os

        from .backend import api_key_from_env

        if self.api_key_env:
            key = os.environ.get(self.api_key_env)
            if not key:
                raise InputError(f"profile {self.name}: the environment variable {self.api_key_env} is not set",
                                 hint=f"export {self.api_key_env}=... (keys are never read from files)")
            return key
        return api_key_from_env()

    @property
    def needed(self) -> int:
        return self.quorum if self.quorum is not None else self.votes // 2 + 1


@dataclass
class Vote:
    """One sample's outcome (as written to plan.json)."""

    sample: int
    path_id: int | None
    valid: bool
    observation: str = ""
    reasoning: str = ""
    raw: str | None = None
    latency_s: float = 0.0
    usage: dict = field(default_factory=dict)
    attempts: int = 0
    cached: bool = False
    error: str | None = None
    value: object = None  # what a non-vote sample answered (e.g. room sensitivities)


@dataclass
class VoteResult:
    votes: list[Vote]
    tally: dict[int, int]
    winner: int | None
    failure: str | None = None

    @property
    def valid(self) -> int:
        return sum(v.valid for v in self.votes)


def load_prompts(prompt_file: str | None = None) -> tuple[str, str]:
    """(system prompt, user template); the system prompt may come from a file of your own."""
    pkg = resources.files("panav") / "data"
    system = (pkg / "prompt_system.txt").read_text(encoding="utf-8")
    user = (pkg / "prompt_user.txt").read_text(encoding="utf-8")
    if prompt_file:
        p = Path(prompt_file)
        if not p.is_file():
            raise InputError(f"prompt file not found: {p}")
        system = p.read_text(encoding="utf-8")
    return system, user


def build_messages(*, system: str, user_template: str, instruction: str, start: str, goal: str, ids: list[int],
                   images: list[bytes], mime: str, context: str = "") -> list[dict]:
    """Chat messages: the system prompt, then the instruction (and ``context``: what is happening now, the time and
    the people expected, when given) and one image per candidate, in id order."""
    text = user_template.format(instruction=instruction or "(none given)", start=start, goal=goal, n=len(ids),
                                ids=", ".join(f"path_{i}" for i in ids))
    content: list[dict] = [{"type": "text", "text": text}]
    if context:
        content.append({"type": "text", "text": context})
    for cid, img in zip(ids, images):
        content.append({"type": "text", "text": f"path_{cid}:"})
        content.append({"type": "image_url",
                        "image_url": {"url": f"data:{mime};base64,{base64.b64encode(img).decode()}"}})
    return [{"role": "system", "content": system}, {"role": "user", "content": content}]


def majority(tally: dict[int, int], lengths: dict[int, float]) -> int | None:
    """The id with most votes; ties: the shorter candidate, then the lower id."""
    if not tally:
        return None
    top = max(tally.values())
    return min((i for i, n in tally.items() if n == top), key=lambda i: (lengths.get(i, float("inf")), i))


def collect_samples(backend: ChatBackend, opts: VLMOptions, *, messages: list[dict], prompt_text: str,
                    images: list[bytes], parse: Callable[[str], tuple[object, str | None, str, str]],
                    cache: AnswerCache | None = None, sleep: Callable[[float], None] = time.sleep,
                    seed: int = 0, limiters: RateLimiters | None = None) -> list[Vote]:
    """Ask ``opts.votes`` independent samples concurrently; each is parsed by ``parse``.

    ``parse(text)`` returns (value, error, observation, reasoning): a sample is valid when
    ``error`` is None; an invalid one is asked again (a new sample) up to ``opts.retries``
    times. Transport faults are retried with backoff (see the module docstring). ``limiters``:
    the request limits shared with other calls (None: this call's own).
    """
    opts.validate()
    base_url = public_url(opts.base_url)
    limiter = (limiters if limiters is not None else RateLimiters()).for_options(opts)

    def ask(vote: Vote, t_end: float, rng: random.Random):
        """One answer, retrying transport faults with backoff within the vote's deadline.

        Returns (text, usage, latency) or (None, malformed) with ``vote.error`` set.
        """
        tries = 0
        while True:
            left = t_end - time.monotonic()
            if left <= 0:
                vote.error = vote.error or f"no answer within the vote's {opts.deadline_s:g} s"
                return None, False
            tries += 1
            vote.attempts += 1
            if not limiter.acquire(t_end):
                vote.error = f"no request slot within the vote's {opts.deadline_s:g} s (rate limit)"
                return None, False
            t0 = time.monotonic()
            try:
                c = backend.complete(messages, temperature=opts.temperature, timeout_s=min(opts.timeout_s, left))
                return (c.text, c.usage, time.monotonic() - t0), False
            except BackendError as e:
                err = e
            finally:
                limiter.release()  # before any backoff: a waiting vote holds no slot
            vote.error = str(err)
            if err.retry_after_s is not None:
                limiter.pause(err.retry_after_s)  # the server said so: every episode of this profile waits
            if not err.retryable:
                return None, err.status is None  # a malformed or oversized reply, not an HTTP refusal
            wait = min(backoff_cap, backoff_base * 2 ** (tries - 1)) * rng.uniform(0.5, 1.0)
            if err.retry_after_s is not None:
                wait = max(wait, err.retry_after_s)
            if tries >= opts.transport_tries or time.monotonic() + wait > t_end:
                return None, False
            sleep(wait)

    def one(sample: int) -> Vote:
        rng = random.Random(seed * 1000 + sample)
        vote = Vote(sample, None, False)
        t_end = time.monotonic() + opts.deadline_s
        for attempt in range(opts.retries + 1):
            key = cache_key(model=opts.model, base_url=base_url, prompt=prompt_text, images=images,
                            temperature=opts.temperature, sample=sample * 100 + attempt)
            hit = cache.get(key) if cache is not None else None
            if hit is not None:
                text, usage, latency, cached = hit["text"], hit.get("usage", {}), hit.get("latency_s", 0.0), True
            else:
                got, malformed = ask(vote, t_end, rng)
                if got is None:
                    if malformed:
                        continue  # an unreadable reply is an invalid vote: ask again as a new sample
                    return vote
                (text, usage, latency), cached = got, False
            value, error, observation, reasoning = parse(text)
            if error is None and not cached and cache is not None:  # only valid answers are replayed
                cache.put(key, {"text": text, "usage": usage, "latency_s": latency, "model": opts.model})
            vote.raw, vote.usage, vote.latency_s, vote.cached = text, usage, round(latency, 3), cached
            vote.value, vote.observation, vote.reasoning = value, observation, reasoning
            vote.valid, vote.error = error is None, error
            if vote.valid or time.monotonic() > t_end:
                break
        return vote

    votes = _run_concurrently(one, opts.votes)
    if cache is not None and any(v.valid and not v.cached for v in votes):
        from .._io import prune_cache

        prune_cache()  # new answers stored: the cache stays under PANAV_CACHE_MAX
    return votes


def _run_concurrently(fn, n: int, workers: int = 16) -> list:
    """``[fn(0), ..., fn(n - 1)]`` on daemon threads (at most ``workers`` at once).

    The caller waits in short slices, so Ctrl-C reaches it at once; the threads are
    daemons, so the process can exit (130) without waiting for a request in flight.
    """
    import queue
    import threading

    results: dict[int, object] = {}
    errors: "queue.Queue[tuple[int, BaseException]]" = queue.Queue()
    todo = list(range(n))
    lock = threading.Lock()

    def worker():
        while True:
            with lock:
                if not todo:
                    return
                i = todo.pop(0)
            try:
                results[i] = fn(i)
            except BaseException as e:  # re-raised in the caller
                errors.put((i, e))

    threads = [threading.Thread(target=worker, daemon=True) for _ in range(max(1, min(n, workers)))]
    for t in threads:
        t.start()
    for t in threads:
        while t.is_alive():
            t.join(0.1)
    if not errors.empty():
        raise errors.get()[1]
    return [results[i] for i in range(n)]


class RateLimiter:
    """One profile's request budget, shared by every request that holds this object.

    At most ``max_concurrency`` requests in flight, at most ``requests_per_minute`` started per
    minute (evenly spaced), and a pause for everyone when a server answers 429 with Retry-After.
    """

    def __init__(self, max_concurrency: int | None, requests_per_minute: float | None):
        import threading

        self._slots = threading.BoundedSemaphore(max_concurrency) if max_concurrency else None
        self._interval = 60.0 / requests_per_minute if requests_per_minute else 0.0
        self._lock = threading.Lock()
        self._next = 0.0  # monotonic time the next request may start
        self.waited_s = 0.0

    def acquire(self, until: float) -> bool:
        """Wait for a slot and the rate (and any pause); False when ``until`` (monotonic) comes first."""
        if self._slots is not None and not self._slots.acquire(timeout=max(0.0, until - time.monotonic())):
            return False
        with self._lock:
            start = max(time.monotonic(), self._next)
            self._next = start + self._interval
        wait = start - time.monotonic()
        if wait > 0:
            if time.monotonic() + wait > until:
                if self._slots is not None:
                    self._slots.release()
                return False
            self.waited_s += wait
            time.sleep(wait)
        return True

    def release(self) -> None:
        if self._slots is not None:
            self._slots.release()

    def pause(self, seconds: float) -> None:
        """No request of this profile starts for ``seconds`` (a 429's Retry-After)."""
        with self._lock:
            self._next = max(self._next, time.monotonic() + seconds)


class RateLimiters:
    """The :class:`RateLimiter` of each VLM profile, shared by every request made through this object.

    Pass one object to every episode that must keep to the same limits (``panav evaluate``
    makes one per run; the Ray executor passes one whose limits live in a Ray actor per
    profile). Profiles are told apart by name, model, base URL (without credentials) and
    their limits. Nothing is shared between two objects: there is no process-wide state.
    """

    def __init__(self):
        import threading

        self._by_key: dict[tuple, RateLimiter] = {}
        self._lock = threading.Lock()

    @staticmethod
    def key(opts: VLMOptions) -> tuple:
        return (opts.name, opts.model, public_url(opts.base_url), opts.max_concurrency, opts.requests_per_minute)

    def for_options(self, opts: VLMOptions) -> RateLimiter:
        """The limiter of ``opts``'s profile (made on first use)."""
        k = self.key(opts)
        with self._lock:
            if k not in self._by_key:
                self._by_key[k] = RateLimiter(opts.max_concurrency, opts.requests_per_minute)
            return self._by_key[k]


def quorum_failure(votes: list[Vote], opts: VLMOptions) -> str | None:
    """Why the samples fall short of the quorum, or None."""
    valid = sum(v.valid for v in votes)
    if valid >= opts.needed:
        return None
    errors = Counter(v.error for v in votes if not v.valid and v.error)
    requests = Counter()
    for v in votes:
        if not v.valid and v.error:
            requests[v.error] += v.attempts
    why = "; ".join(f"{e} ({n} vote{'s' if n != 1 else ''}, {requests[e]} request{'s' if requests[e] != 1 else ''})"
                    for e, n in errors.most_common(3)) or "no valid answer"
    return f"{valid} valid vote(s) of {opts.votes}, {opts.needed} needed: {why}"


def run_votes(backend: ChatBackend, opts: VLMOptions, *, messages: list[dict], prompt_text: str,
              images: list[bytes], candidate_ids: list[int], lengths: dict[int, float],
              cache: AnswerCache | None = None, sleep: Callable[[float], None] = time.sleep,
              seed: int = 0, limiters: RateLimiters | None = None) -> VoteResult:
    """Collect ``opts.votes`` samples concurrently and take the majority."""
    ids = set(candidate_ids)

    def parse(text):
        ans = parse_answer(text)
        err = None if ans.path_id is not None and ans.path_id in ids else (
            "no readable path_id" if ans.path_id is None else f"path_id {ans.path_id} is not a candidate")
        return ans.path_id, err, ans.observation, ans.reasoning

    votes = collect_samples(backend, opts, messages=messages, prompt_text=prompt_text, images=images, parse=parse,
                            cache=cache, sleep=sleep, seed=seed, limiters=limiters)
    for v in votes:
        v.path_id, v.value = v.value, None
    tally = dict(Counter(v.path_id for v in votes if v.valid))
    failure = quorum_failure(votes, opts)
    return VoteResult(votes, tally, None if failure else majority(tally, lengths), failure)


def vote_record(result: VoteResult, opts: VLMOptions) -> dict:
    """The plan.json fields of a VLM selection (no secrets: the base URL without credentials)."""
    valid = result.valid
    return {"model": opts.model,
            "vlm": {"profile": opts.name, "base_url": public_url(opts.base_url), "temperature": opts.temperature,
                    "votes": opts.votes,
                    "quorum": opts.needed, "valid_votes": valid,
                    "vote_agreement": (max(result.tally.values()) / valid) if valid else None},
            "votes": [{k: x for k, x in asdict(v).items() if k != "value"} for v in result.votes],
            "tally": {str(k): n for k, n in sorted(result.tally.items())}}
