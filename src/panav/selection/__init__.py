"""Stage 5, selection: choose one candidate of a :class:`~panav.planning.Plan`.

Every selector is registered by name in :data:`REGISTRY` (:mod:`.registry`); the
built-ins are in :mod:`.selectors`: ``shortest``, ``privacy`` (offline exposure rule),
``vlm`` (the paper's VLM vote), ``privacy-path`` and ``privacy-path-vlm`` (one least-cost
path on length + lambda x exposure, with rule or VLM room weights). A selector returns an
immutable :class:`Selection`; :meth:`~panav.planning.Plan.with_selection` records it.
"""
from __future__ import annotations

from .backend import BackendError, ChatBackend, Completion, OpenAICompatibleBackend, public_url
from .cache import AnswerCache
from .parse import Answer, parse_answer, parse_id
from .privacy import KEYWORDS, WEIGHTS, object_kind, room_weights
from .registry import (FAIL_ERROR, REGISTRY, Selection, SelectionInput, SelectionOptions, SelectorSpec,
                       check_selectors, fallback_names, get_selector, register, run_selector, selector_names,
                       selectors_help)
from . import selectors as _builtin  # noqa: F401  (registers the built-in selectors)
from .selectors import parse_sensitivities
from .vlm import RateLimiter, RateLimiters, VLMOptions, Vote, build_messages, collect_samples, load_prompts, majority, run_votes, vote_record

SELECTORS = selector_names()
FALLBACKS = fallback_names()

__all__ = ["Answer", "AnswerCache", "BackendError", "ChatBackend", "Completion", "FAIL_ERROR", "FALLBACKS", "KEYWORDS",
           "OpenAICompatibleBackend", "REGISTRY", "RateLimiter", "RateLimiters", "SELECTORS", "Selection", "SelectionInput", "SelectionOptions",
           "SelectorSpec", "VLMOptions", "Vote", "WEIGHTS", "build_messages", "check_selectors", "collect_samples",
           "fallback_names", "get_selector", "load_prompts", "majority", "object_kind", "parse_answer", "parse_id",
           "parse_sensitivities", "public_url", "register", "room_weights", "run_selector", "run_votes",
           "selector_names", "selectors_help", "vote_record"]
