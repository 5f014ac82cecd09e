"""Stage 5, selection: choose one candidate of a :class:`~panav.planning.Plan`.

Every selector is registered by name in :data:`REGISTRY` (the protocol in :mod:`.base`, the
lookup in :mod:`.registry`); the
built-ins are in :mod:`.selectors`: ``shortest``, ``privacy`` (offline exposure rule),
``vlm`` (the paper's VLM vote), ``privacy-path`` and ``privacy-path-vlm`` (one least-cost
path on length + lambda x exposure, with rule or VLM room weights). A selector returns an
immutable :class:`Selection`; :meth:`~panav.planning.Plan.with_selection` records it.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

_EXPORTS = {name: module for module, names in {
    ".backend": ("BackendError", "ChatBackend", "Completion", "OpenAICompatibleBackend", "public_url"),
    ".cache": ("AnswerCache",),
    ".parse": ("Answer", "parse_answer", "parse_id"),
    ".privacy": ("KEYWORDS", "WEIGHTS", "object_kind", "room_weights"),
    ".registry": ("FAIL_ERROR", "Selection", "SelectionInput", "SelectionOptions", "SelectorSpec", "check_selectors",
                       "fallback_names", "get_selector", "register", "run_selector", "selector_names", "selectors_help"),
    ".selectors": ("REGISTRY", "parse_sensitivities"),
    ".vlm": ("RateLimiter", "RateLimiters", "VLMOptions", "Vote", "build_messages", "collect_samples",
                  "load_prompts", "majority", "run_votes", "vote_record"),
}.items() for name in names}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from .backend import BackendError, ChatBackend, Completion, OpenAICompatibleBackend, public_url
    from .cache import AnswerCache
    from .parse import Answer, parse_answer, parse_id
    from .privacy import KEYWORDS, WEIGHTS, object_kind, room_weights
    from .registry import (FAIL_ERROR, REGISTRY, Selection, SelectionInput, SelectionOptions, SelectorSpec,
        check_selectors, fallback_names, get_selector, register, run_selector, selector_names, selectors_help)
    from .selectors import parse_sensitivities
    from .vlm import (RateLimiter, RateLimiters, VLMOptions, Vote, build_messages, collect_samples, load_prompts,
        majority, run_votes, vote_record)
