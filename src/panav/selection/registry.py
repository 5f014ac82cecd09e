"""The selector protocol and the registry every selector name comes from.

A selector is a plain function ``(SelectionInput) -> Selection``: it reads the plan, the
maps and the options and returns an immutable record of its choice; it never changes the
plan (:meth:`panav.planning.Plan.with_selection` makes a new one). The CLI's choices and
``--help``, ``panav evaluate``'s ``--selectors`` and the VLM fallbacks are all derived from
:data:`REGISTRY`, so a new selector is one registered function.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Mapping

import numpy as np

from ..errors import InputError
from ..planning import Candidate, Plan, exposure_layer, exposure_range_default, privacy_weight_default
from .vlm import VLMOptions

FAIL_ERROR = "error"  #: --on-vlm-failure: stop with exit 4


@dataclass(frozen=True)
class SelectionOptions:
    """What selectors may be told (units in brackets).

    ``vlm``: the model to ask (None: no VLM selector can run); ``profiles``: named models
    (``[vlm.NAME]`` tables), run as the selector ``vlm:NAME``; ``on_vlm_failure``:
    ``"error"`` or the name of a selector that needs no model; ``privacy_weight``: lambda
    [m of detour per m at exposure 1]; ``exposure_range_m`` [m]; ``transit``: room types
    a privacy path may pass through.
    """

    vlm: VLMOptions | None = None
    profiles: Mapping[str, VLMOptions] = field(default_factory=dict)  # [vlm.NAME] of the config: vlm:NAME
    on_vlm_failure: str = FAIL_ERROR
    privacy_weight: float = privacy_weight_default
    exposure_range_m: float = exposure_range_default
    transit: tuple[str, ...] = ("hallway",)
    max_detour: float | None = None  # R: privacy paths within R x the shortest (None: lambda fixed)


@dataclass(frozen=True)
class Selection:
    """A selector's choice: the candidate id, its record for plan.json, the fallback used if any,
    and a candidate it added (privacy-path) or None."""

    selector: str
    selected: int
    record: Mapping[str, Any] = field(default_factory=dict)
    fallback: Mapping[str, Any] | None = None
    candidate: Candidate | None = None


@dataclass
class _Memo:
    """What the selectors of one episode build once and share: exposure layers, the path planner, the
    VLM clients (per profile), the answer cache and the request limits. Not part of the record's value."""

    exposure: dict = field(default_factory=dict)
    planner: Any = None
    costmap: Any = None
    backends: dict = field(default_factory=dict)
    cache: Any = None
    limiters: Any = None
    lock: Any = field(default_factory=threading.RLock)


@dataclass(frozen=True)
class SelectionInput:
    """Everything a selector may read for one episode (immutable: make a changed copy with
    :meth:`with_plan` or :func:`dataclasses.replace`; copies share what was built once).

    ``maps``: the bundle's :class:`~panav.maps.MetricMaps`; ``images``: the candidate routes'
    pictures (the VLM's input) in candidate order, ``mime`` their type; ``backend`` and
    ``cache``: the VLM client and answer cache (None: built from the options on first use);
    ``costmap``: the planning costmap (the step cost of a privacy path); ``limiters``: the
    VLM request limits shared with other episodes (:class:`~panav.selection.RateLimiters`;
    None: this input's own).
    """

    plan: Plan
    maps: Any
    options: SelectionOptions
    images: tuple[bytes, ...] = ()
    mime: str = "image/png"
    backend: Any = None
    cache: Any = None
    costmap: Any = None
    limiters: Any = None
    _memo: _Memo = field(default_factory=_Memo, repr=False, compare=False)

    def with_plan(self, plan: Plan) -> "SelectionInput":
        """This input for ``plan`` (the same episode with another selection recorded)."""
        return replace(self, plan=plan)

    @property
    def room_types(self) -> list[str]:
        return [r.type for r in self.maps.rooms]

    def exposure(self, weights: np.ndarray) -> np.ndarray:
        """The exposure layer for these room weights (start and goal left out), computed once per weights."""
        ids = {r.name: r.id for r in self.maps.rooms}
        exclude = (ids[self.plan.start], ids[self.plan.goal])
        key = (np.asarray(weights, np.float64).tobytes(), self.options.exposure_range_m, exclude)
        with self._memo.lock:
            if key not in self._memo.exposure:
                free = self.maps.traversable if self.costmap is None else self.costmap.free
                self._memo.exposure[key] = exposure_layer(self.maps.room_id, free, weights,
                                                          resolution=self.maps.grid.resolution,
                                                          range_m=self.options.exposure_range_m, exclude=exclude)
            return self._memo.exposure[key]

    def step_costmap(self):
        """The planning costmap: the one given, else the default one of the map (built once)."""
        if self.costmap is not None:
            return self.costmap
        with self._memo.lock:
            if self._memo.costmap is None:
                from ..planning import build_costmap

                self._memo.costmap = build_costmap(self.maps.traversable, self.maps.grid.resolution)
            return self._memo.costmap

    def planner(self):
        """The map's :class:`~panav.planning.PathPlanner` on the costmap (built once)."""
        with self._memo.lock:
            if self._memo.planner is None:
                from ..planning import PathPlanner

                self._memo.planner = PathPlanner(self.maps, self.step_costmap())
            return self._memo.planner

    def vlm_backend(self):
        """The client of ``options.vlm``: ``backend`` when given, else one per profile, made on first use."""
        if self.backend is not None:
            return self.backend
        from .backend import OpenAICompatibleBackend
        from .vlm import RateLimiters

        vlm = self.options.vlm
        key = RateLimiters.key(vlm)
        with self._memo.lock:
            if key not in self._memo.backends:
                self._memo.backends[key] = OpenAICompatibleBackend(vlm.model, base_url=vlm.base_url,
                                                                   api_key=vlm.api_key())
            return self._memo.backends[key]

    def answer_cache(self):
        """The VLM answer cache (None when ``options.vlm`` says not to use one)."""
        if not self.options.vlm.use_cache:
            return None
        if self.cache is not None:
            return self.cache
        with self._memo.lock:
            if self._memo.cache is None:
                from .cache import AnswerCache

                self._memo.cache = AnswerCache()
            return self._memo.cache

    def request_limits(self):
        """The VLM request limits: ``limiters`` when given, else this input's own (made once)."""
        if self.limiters is not None:
            return self.limiters
        with self._memo.lock:
            if self._memo.limiters is None:
                from .vlm import RateLimiters

                self._memo.limiters = RateLimiters()
            return self._memo.limiters


@dataclass(frozen=True)
class SelectorSpec:
    """A registered selector: its name, one line of help, the function, and whether it asks a VLM."""

    name: str
    help: str
    run: Callable[[SelectionInput], Selection]
    needs_vlm: bool = False


REGISTRY: dict[str, SelectorSpec] = {}


def _builtins() -> dict[str, SelectorSpec]:
    """The registry with the built-in selectors registered (importing :mod:`.selectors` registers them)."""
    from . import selectors  # noqa: F401

    return REGISTRY


def register(name: str, *, help: str, needs_vlm: bool = False):
    """Decorator: register ``fn`` as the selector ``name``."""

    def deco(fn: Callable[[SelectionInput], Selection]):
        if name in REGISTRY:
            raise ValueError(f"selector {name!r} registered twice")
        REGISTRY[name] = SelectorSpec(name, help, fn, needs_vlm)
        return fn

    return deco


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
