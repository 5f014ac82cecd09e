"""The selector protocol and the registry every selector name comes from.

A selector is a plain function ``(SelectionInput) -> Selection``: it reads the plan, the
maps and the options and returns an immutable record of its choice; it never changes the
plan (:meth:`panav.planning.Plan.with_selection` makes a new one). The CLI's choices and
``--help``, ``panav evaluate``'s ``--selectors`` and the VLM fallbacks are all derived from
:data:`REGISTRY`, so a new selector is one registered function.
"""
from __future__ import annotations

from dataclasses import dataclass, field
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
class SelectionInput:
    """Everything a selector may read for one episode.

    ``maps``: the bundle's :class:`~panav.maps.MetricMaps`; ``images``: the candidate routes'
    pictures (the VLM's input) in candidate order, ``mime`` their type; ``backend`` and
    ``cache``: the VLM client and answer cache (None: built from the options); ``costmap``:
    the planning costmap (the step cost of a privacy path).
    """

    plan: Plan
    maps: Any
    options: SelectionOptions
    images: list[bytes] = field(default_factory=list)
    mime: str = "image/png"
    backend: Any = None
    cache: Any = None
    costmap: Any = None
    backends: dict = field(default_factory=dict)  # per VLM profile, built on first use
    _exposure: dict = field(default_factory=dict, repr=False)
    _planner: Any = field(default=None, repr=False)

    @property
    def room_types(self) -> list[str]:
        return [r.type for r in self.maps.rooms]

    def exposure(self, weights: np.ndarray) -> np.ndarray:
        """The exposure layer for these room weights (start and goal left out), computed once per weights."""
        key = np.asarray(weights, np.float64).tobytes()
        if key not in self._exposure:
            ids = {r.name: r.id for r in self.maps.rooms}
            free = self.maps.traversable if self.costmap is None else self.costmap.free
            self._exposure[key] = exposure_layer(self.maps.room_id, free, weights,
                                                 resolution=self.maps.grid.resolution,
                                                 range_m=self.options.exposure_range_m,
                                                 exclude=(ids[self.plan.start], ids[self.plan.goal]))
        return self._exposure[key]

    def planner(self):
        """The map's :class:`~panav.planning.PathPlanner` on the costmap (built once)."""
        if self._planner is None:
            from ..planning import PathPlanner, build_costmap

            if self.costmap is None:
                self.costmap = build_costmap(self.maps.traversable, self.maps.grid.resolution)
            self._planner = PathPlanner(self.maps, self.costmap)
        return self._planner


@dataclass(frozen=True)
class SelectorSpec:
    """A registered selector: its name, one line of help, the function, and whether it asks a VLM."""

    name: str
    help: str
    run: Callable[[SelectionInput], Selection]
    needs_vlm: bool = False


REGISTRY: dict[str, SelectorSpec] = {}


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
    return tuple(n for n, s in REGISTRY.items() if vlm or not s.needs_vlm)


def fallback_names() -> tuple[str, ...]:
    """What ``--on-vlm-failure`` accepts: ``error`` or a selector that needs no model."""
    return (FAIL_ERROR, *selector_names(vlm=False))


PROFILE_PREFIX = "vlm:"  #: ``vlm:NAME`` runs the ``vlm`` selector with the profile NAME


def profile_of(name: str) -> str | None:
    """NAME for ``vlm:NAME``, else None."""
    return name[len(PROFILE_PREFIX):] if name.startswith(PROFILE_PREFIX) else None


def _with_profile(spec: SelectorSpec, profile: str) -> SelectorSpec:
    from dataclasses import replace as _replace

    def run(inp: SelectionInput) -> Selection:
        prof = inp.options.profiles.get(profile)
        if prof is None:
            raise InputError(f"no VLM profile '{profile}'", hint="add a [vlm.NAME] table to the config file")
        sub = _replace(inp, options=_replace(inp.options, vlm=prof), backend=inp.backends.get(profile))
        sel = spec.run(sub)
        inp.backends[profile] = sub.backend
        inp.cache = inp.cache or sub.cache
        name = f"{PROFILE_PREFIX}{profile}"
        return _replace(sel, selector=name if sel.selector == spec.name else sel.selector)

    return SelectorSpec(f"{PROFILE_PREFIX}{profile}", f"{spec.help} (profile {profile})", run, True)


def get_selector(name: str) -> SelectorSpec:
    """The registered selector ``name`` (or ``vlm:NAME``, a VLM profile); InputError naming the choices otherwise."""
    prof = profile_of(name)
    if prof:
        return _with_profile(REGISTRY["vlm"], prof)
    try:
        return REGISTRY[name]
    except KeyError:
        import difflib

        close = difflib.get_close_matches(name, list(REGISTRY), n=1)
        hint = (f"did you mean {close[0]}? " if close else "") + f"one of {', '.join(REGISTRY)}"
        raise InputError(f"unknown selector '{name}'", hint=hint) from None


def selectors_help() -> str:
    """One line per selector, for ``--help``."""
    return "; ".join(f"{s.name}: {s.help}" for s in REGISTRY.values())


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
    if not (np.isfinite(options.privacy_weight) and options.privacy_weight >= 0):
        raise InputError(f"--privacy-weight must be a number >= 0, got {options.privacy_weight}")
    if not (np.isfinite(options.exposure_range_m) and options.exposure_range_m > 0):
        raise InputError(f"--exposure-range must be a positive number of metres, got {options.exposure_range_m}")


def run_selector(name: str, inp: SelectionInput) -> Selection:
    """Run the registered selector ``name`` on ``inp``."""
    return get_selector(name).run(inp)
