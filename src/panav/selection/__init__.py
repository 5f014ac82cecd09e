"""Stage 5, selection: choose one candidate of a :class:`~panav.planning.Plan`.

Every selector is registered by name in :data:`REGISTRY` (:mod:`.registry`); the
built-ins are in :mod:`.selectors`: ``shortest``, ``privacy`` (offline exposure rule),
``vlm`` (the paper's VLM vote), ``privacy-path`` and ``privacy-path-vlm`` (one least-cost
path on length + lambda x exposure, with rule or VLM room weights). A selector returns an
immutable :class:`Selection`; :meth:`~panav.planning.Plan.with_selection` records it.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

_EXPORTS = {
    "BackendError": ".backend",
    "ChatBackend": ".backend",
    "Completion": ".backend",
    "OpenAICompatibleBackend": ".backend",
    "public_url": ".backend",
    "AnswerCache": ".cache",
    "Answer": ".parse",
    "parse_answer": ".parse",
    "parse_id": ".parse",
    "KEYWORDS": ".privacy",
    "WEIGHTS": ".privacy",
    "object_kind": ".privacy",
    "room_weights": ".privacy",
    "FAIL_ERROR": ".registry",
    "REGISTRY": ".selectors",  # the registry, with the built-in selectors registered
    "Selection": ".registry",
    "SelectionInput": ".registry",
    "SelectionOptions": ".registry",
    "SelectorSpec": ".registry",
    "check_selectors": ".registry",
    "fallback_names": ".registry",
    "get_selector": ".registry",
    "register": ".registry",
    "run_selector": ".registry",
    "selector_names": ".registry",
    "selectors_help": ".registry",
    "parse_sensitivities": ".selectors",
    "RateLimiter": ".vlm",
    "RateLimiters": ".vlm",
    "VLMOptions": ".vlm",
    "Vote": ".vlm",
    "build_messages": ".vlm",
    "collect_samples": ".vlm",
    "load_prompts": ".vlm",
    "majority": ".vlm",
    "run_votes": ".vlm",
    "vote_record": ".vlm",
}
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
