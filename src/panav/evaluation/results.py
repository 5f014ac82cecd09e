"""Typed records of an evaluation: one method's outcome in one episode, and one episode's result.

They are what :func:`~panav.evaluation.run_episode` returns and what ``episode.json`` and
``results.json`` hold (``to_dict`` / ``from_dict``).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Mapping


@dataclass(frozen=True)
class MethodResult:
    """A method's path in one episode: P_risk (dimensionless), length [cells] and [m], the candidate id
    (None for the A* baseline) and its kind (``route`` or ``privacy-path``)."""

    p_risk: float
    length_cells: int
    length_m: float
    path_id: int | None
    kind: str = "route"

    def to_dict(self) -> dict:
        return {"p_risk": round(float(self.p_risk), 6), "length_cells": int(self.length_cells),
                "length_m": round(float(self.length_m), 3), "path_id": self.path_id, "kind": self.kind}

    @classmethod
    def from_dict(cls, d: Mapping) -> "MethodResult":
        return cls(float(d["p_risk"]), int(d["length_cells"]), float(d["length_m"]), d.get("path_id"),
                   str(d.get("kind", "route")))


@dataclass(frozen=True)
class SweepPoint:
    """privacy-path at one lambda [m per m at exposure 1]: its P_risk and length [cells], [m]."""

    privacy_weight: float
    p_risk: float
    length_cells: int
    length_m: float

    def to_dict(self) -> dict:
        return {"privacy_weight": self.privacy_weight, "length_m": round(self.length_m, 3),
                "length_cells": self.length_cells, "p_risk": round(self.p_risk, 6)}


@dataclass(frozen=True)
class EpisodeResult:
    """One episode: every method's result, the candidates' (id, length [m], P_risk), their Pareto front,
    ``choice`` (1 - oracle / A* P_risk; None when A* has none), the lambda sweep, and ``plan`` (plan.json's
    path relative to the output folder)."""

    area: str
    start: str
    goal: str
    instruction: str
    methods: Mapping[str, MethodResult]
    choice: float | None
    candidates: tuple[tuple[int, float, float], ...] = ()
    pareto_front: tuple[int, ...] = ()
    privacy_sweep: tuple[SweepPoint, ...] = ()
    plan: str | None = None
    vlm: Mapping[str, Mapping] = field(default_factory=dict)  # per VLM selector: votes, tokens, latencies, cost

    def with_(self, **kw) -> "EpisodeResult":
        return replace(self, **kw)

    def to_dict(self) -> dict:
        d = {"area": self.area, "start": self.start, "goal": self.goal, "instruction": self.instruction,
             "methods": {m: v.to_dict() for m, v in self.methods.items()}, "choice": self.choice,
             "candidates": [{"id": i, "length_m": round(lm, 3), "p_risk": round(r, 6)} for i, lm, r in self.candidates],
             "pareto_front": list(self.pareto_front)}
        if self.privacy_sweep:
            d["privacy_sweep"] = [p.to_dict() for p in self.privacy_sweep]
        if self.vlm:
            d["vlm"] = {k: dict(v) for k, v in self.vlm.items()}
        if self.plan is not None:
            d["plan"] = self.plan
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> "EpisodeResult":
        return cls(str(d["area"]), str(d["start"]), str(d["goal"]), str(d.get("instruction", "")),
                   {m: MethodResult.from_dict(v) for m, v in d["methods"].items()}, d.get("choice"),
                   tuple((int(c["id"]), float(c["length_m"]), float(c["p_risk"])) for c in d.get("candidates", [])),
                   tuple(int(i) for i in d.get("pareto_front", [])),
                   tuple(SweepPoint(float(p["privacy_weight"]), float(p["p_risk"]), int(p["length_cells"]),
                                    float(p["length_m"])) for p in d.get("privacy_sweep", [])),
                   d.get("plan"), dict(d.get("vlm", {})))
