"""The registry every selector name comes from: lookup, ``--help`` and checks over :data:`REGISTRY`.

The CLI's choices and ``--help``, ``panav evaluate``'s ``--selectors`` and the VLM fallbacks
are all derived from :data:`REGISTRY` (the built-ins of :mod:`.selectors` registered on import;
the protocol itself is :mod:`.base`), so a new selector is one registered function. The
imports run one way: registry -> selectors -> base.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InputError
from . import selectors  # noqa: F401  (registers the built-in selectors)
from .base import (FAIL_ERROR, REGISTRY, Selection, SelectionInput, SelectionOptions, SelectorSpec,  # noqa: F401
                   register)


def _builtins() -> dict[str, SelectorSpec]:
    """The registry (the built-in selectors are registered: this module imported :mod:`.selectors`)."""
    return REGISTRY


def selector_names(*, vlm: bool = True) -> tuple[str, ...]:
    """Every registered selector name (``vlm=False``: only those that need no model)."""
    return tuple(n for n, s in _builtins().items() if vlm or not s.needs_vlm)


def fallback_names() -> tuple[str, ...]:
    """What ``--on-vlm-failure`` accepts: ``error`` or a selector that needs no model."""
    return (FAIL_ERROR, *selector_names(vlm=False))


PROFILE_PREFIX = "vlm:"  #: ``vlm:NAME`` runs the ``vlm`` selector with the profile NAME


def profile_of(name: str) -> str | None:
    """NAME for ``vlm:NAME``, else None."""
    return name[len(PROFILE_PREFIX):] if name.startswith(PROFILE_PREFIX) else None


def _with_profile(spec: SelectorSpec, profile: str) -> SelectorSpec:
    def run(inp: SelectionInput) -> Selection:
        prof = inp.options.profiles.get(profile)
        if prof is None:
            raise InputError(f"no VLM profile '{profile}'", hint="add a [vlm.NAME] table to the config file")
        sel = spec.run(replace(inp, options=replace(inp.options, vlm=prof), backend=None))  # the profile's own client
        name = f"{PROFILE_PREFIX}{profile}"
        return replace(sel, selector=name if sel.selector == spec.name else sel.selector)

    return SelectorSpec(f"{PROFILE_PREFIX}{profile}", f"{spec.help} (profile {profile})", run, True)


def get_selector(name: str) -> SelectorSpec:
    """The registered selector ``name`` (or ``vlm:NAME``, a VLM profile); InputError naming the choices otherwise."""
    prof = profile_of(name)
    if prof:
        return _with_profile(_builtins()["vlm"], prof)
    try:
        return _builtins()[name]
    except KeyError:
        import difflib

        close = difflib.get_close_matches(name, list(REGISTRY), n=1)
        hint = (f"did you mean {close[0]}? " if close else "") + f"one of {', '.join(REGISTRY)}"
        raise InputError(f"unknown selector '{name}'", hint=hint) from None


def selectors_help() -> str:
    """One line per selector, for ``--help``."""
    return "; ".join(f"{s.name}: {s.help}" for s in _builtins().values())


max_privacy_weight = 1e4  # [m of detour per m at exposure 1] beyond this the path costs overflow float32 arithmetic


def check_selectors(names, options: SelectionOptions) -> None:
    """Refuse unknown names, a VLM selector without a model and an unknown fallback (InputError)."""
    for n in names:
        spec = get_selector(n)
        prof = profile_of(n)
        if prof is not None:
            if prof not in options.profiles:
                known = ", ".join(options.profiles) or "none"
                raise InputError(f"no VLM profile '{prof}' in the config file (profiles: {known})",
                                 hint="add a [vlm.NAME] table with at least model = ...")
            options.profiles[prof].validate()
        elif spec.needs_vlm:
            if options.vlm is None:
                raise InputError(f"the {n} selector needs a model", hint="use --vlm-model NAME or set PANAV_VLM_MODEL")
            options.vlm.validate()
    if options.on_vlm_failure not in fallback_names():
        raise InputError(f"unknown --on-vlm-failure '{options.on_vlm_failure}'",
                         hint=f"one of {', '.join(fallback_names())}")
    if not (np.isfinite(options.privacy_weight) and 0 <= options.privacy_weight <= max_privacy_weight):
        raise InputError(f"--privacy-weight must be a number from 0 to {max_privacy_weight:g} [m per m], got "
                         f"{options.privacy_weight:g}", hint="the privacy frontier spans 1 ... 64")
    if options.max_detour is not None and not (np.isfinite(options.max_detour) and 1.0 <= options.max_detour <= 100.0):
        raise InputError(f"--max-detour must be a ratio from 1 to 100 (1.5: up to 50% longer), got {options.max_detour}")
    if not (np.isfinite(options.exposure_range_m) and options.exposure_range_m > 0):
        raise InputError(f"--exposure-range must be a positive number of metres, got {options.exposure_range_m}")


def run_selector(name: str, inp: SelectionInput) -> Selection:
    """Run the registered selector ``name`` on ``inp``."""
    return get_selector(name).run(inp)
