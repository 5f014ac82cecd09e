"""The selector protocol: what a selector is told, what it returns, and the table it registers in.

A selector is a plain function ``(SelectionInput) -> Selection``: it reads the plan, the
maps and the options and returns an immutable record of its choice; it never changes the
plan (:meth:`panav.planning.Plan.with_selection` makes a new one). ``@register(name)`` puts it
in :data:`REGISTRY`; :mod:`.registry` looks names up (with the built-ins of :mod:`.selectors`
loaded), so a new selector is one registered function. This module imports no selector.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Mapping

import numpy as np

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
    context: str = ""  # what is happening now (panav plan --at: the time, meetings, people expected): the VLM reads it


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


def register(name: str, *, help: str, needs_vlm: bool = False):
    """Decorator: register ``fn`` as the selector ``name``."""

    def deco(fn: Callable[[SelectionInput], Selection]):
        if name in REGISTRY:
            raise ValueError(f"selector {name!r} registered twice")
        REGISTRY[name] = SelectorSpec(name, help, fn, needs_vlm)
        return fn

    return deco


