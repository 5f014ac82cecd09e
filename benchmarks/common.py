"""Benchmark helpers: timing, the result record, the shared 10-million-point building."""
from __future__ import annotations

import functools
import time
from dataclasses import asdict, dataclass, field


@dataclass
class Result:
    """One benchmark figure against its target.

    ``ratio`` is always measured against a baseline run in the same process, so that a
    noisy machine moves both sides together.
    """

    issue: int
    name: str
    value: float
    unit: str
    target: str
    ok: bool
    baseline: str = ""
    ratio: float | None = None
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


def best_of(fn, repeat: int = 3) -> float:
    """Best wall time of ``repeat`` calls [s]."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


#: the speed benchmarks' floor plan: panav 0.1's lattice, so that their figures stay comparable across releases
#: (grid cells per point depend on the plan; the privacy benchmark covers every archetype)
SPEED_ARCHETYPE = "ring"


@functools.lru_cache(maxsize=4)
def building(preset: str, spacing_m: float, seed: int = 11):
    from panav.synth import generate_building

    return generate_building(preset, archetype=SPEED_ARCHETYPE, seed=seed, spacing_m=spacing_m)


@functools.lru_cache(maxsize=4)
def scene(preset: str, spacing_m: float, seed: int = 11):
    return building(preset, spacing_m, seed).scene()
