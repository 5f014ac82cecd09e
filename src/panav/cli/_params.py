"""Adding a group of shared options to a command (light: no stage is imported here)."""
from __future__ import annotations

import functools
import inspect
import typing
from typing import Optional

from ..errors import InputError


def with_params(params: list, target: str, pack=dict):
    """A decorator adding ``params`` to a command's signature; the command receives them as ``target``."""

    def deco(func):
        sig = inspect.signature(func)
        hints = typing.get_type_hints(func)
        own = [p.replace(annotation=hints.get(p.name, p.annotation)) for p in sig.parameters.values()
               if p.name != target]
        extra = [inspect.Parameter(n, inspect.Parameter.KEYWORD_ONLY, default=o,
                                   annotation=t if t is bool and o.default is False else Optional[t])
                 for n, t, o in params]
        names = [n for n, _, _ in params]

        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            kwargs[target] = pack({n: kwargs.pop(n) for n in names})
            return func(*args, **kwargs)

        wrapper.__signature__ = sig.replace(parameters=[p.replace(kind=inspect.Parameter.KEYWORD_ONLY)
                                                        if p.kind is p.POSITIONAL_OR_KEYWORD else p
                                                        for p in own] + extra)
        wrapper.__annotations__ = {p.name: p.annotation for p in wrapper.__signature__.parameters.values()}
        return wrapper

    return deco


def names(text: Optional[str], option: str) -> Optional[tuple[str, ...]]:
    """A comma list of names (None for None); InputError when it names nothing."""
    if text is None:
        return None
    vals = tuple(t.strip() for t in text.split(",") if t.strip())
    if not vals:
        raise InputError(f"{option} needs at least one name")
    return vals


def duration_s(text: str, option: str) -> float:
    """Seconds of ``120``, ``90s`` or ``5m``; InputError otherwise (0-3600 s)."""
    import re

    m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*(s|m|min)?\s*", str(text))
    if not m:
        raise InputError(f"{option} must be a duration such as 120, 90s or 5m, got {str(text)[:30]!r}")
    v = float(m.group(1)) * (60.0 if m.group(2) in ("m", "min") else 1.0)
    if v > 3600:
        raise InputError(f"{option} is at most an hour, got {v:g} s")
    return v
