"""Typed records of the files panav writes and reads back: ``plan.json``, ``episode.json``, ``results.json``.

These records are the contract between the stages that write a file and the code that
reads it (the report, the CLI, a user's notebook): plain frozen dataclasses with
``to_dict`` / ``from_dict``, no numpy, importing no pipeline stage. Every file carries a
``version``; the readers take every version panav has written:

============  =======  ================================================================
file          version  layout
============  =======  ================================================================
plan.json     1        panav 0.1: the selector's record merged into the top level; an
                       evaluated plan also has ``selections``, ``risk``,
                       ``pareto_front``, ``privacy_sweep`` at the top
plan.json     2        0.2: the selector's record under ``selection``; an evaluated
                       plan's results under ``evaluation``
results.json  1        0.1 (no ``version`` member)
results.json  2        0.2: ``version`` added; same members otherwise
============  =======  ================================================================
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping

from .errors import DataFormatError, InputError

PLAN_VERSION = 2  #: version of the plan.json panav writes
RESULTS_VERSION = 2  #: version of the results.json panav writes
BASELINE, ORACLE = "astar", "oracle"  #: the method names of the A* baseline and the candidate oracle
choice_threshold = 0.10  # [share of P_risk] a building "offers a discreet alternative" when the oracle saves this


def _r(v: float | None, nd: int) -> float | None:
    return None if v is None else round(float(v), nd)


# --------------------------------------------------------------------------- one episode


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

    @classmethod
    def from_dict(cls, d: Mapping) -> "SweepPoint":
        return cls(float(d["privacy_weight"]), float(d["p_risk"]), int(d["length_cells"]), float(d["length_m"]))


@dataclass(frozen=True)
class VoteStats:
    """One VLM selection's figures for the leaderboard: votes asked and valid, whether the fallback was
    used, vote agreement, tokens, latencies [s] of answered (not cached) votes, cost (None: no price)."""

    votes: int
    valid: int
    fallback: bool
    vote_agreement: float | None
    prompt_tokens: int
    completion_tokens: int
    cost: float | None
    latencies_s: tuple[float, ...] = ()

    def to_dict(self) -> dict:
        return {"votes": self.votes, "valid": self.valid, "fallback": self.fallback,
                "vote_agreement": self.vote_agreement, "prompt_tokens": self.prompt_tokens,
                "completion_tokens": self.completion_tokens, "cost": self.cost,
                "latencies_s": list(self.latencies_s)}

    @classmethod
    def from_dict(cls, d: Mapping) -> "VoteStats":
        return cls(int(d.get("votes", 0)), int(d.get("valid", 0)), bool(d.get("fallback", False)),
                   d.get("vote_agreement"), int(d.get("prompt_tokens", 0)), int(d.get("completion_tokens", 0)),
                   d.get("cost"), tuple(float(x) for x in d.get("latencies_s", ())))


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
    vlm: Mapping[str, VoteStats] = field(default_factory=dict)  # per VLM selector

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
            d["vlm"] = {k: v.to_dict() for k, v in self.vlm.items()}
        if self.plan is not None:
            d["plan"] = self.plan
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> "EpisodeResult":
        return cls(str(d["area"]), str(d["start"]), str(d["goal"]), str(d.get("instruction", "")),
                   {m: MethodResult.from_dict(v) for m, v in d["methods"].items()}, d.get("choice"),
                   tuple((int(c["id"]), float(c["length_m"]), float(c["p_risk"])) for c in d.get("candidates", [])),
                   tuple(int(i) for i in d.get("pareto_front", [])),
                   tuple(SweepPoint.from_dict(p) for p in d.get("privacy_sweep", [])),
                   d.get("plan"), {k: VoteStats.from_dict(v) for k, v in (d.get("vlm") or {}).items()})


# --------------------------------------------------------------------------- the summary of an evaluation


@dataclass(frozen=True)
class MethodTotals:
    """One method over one area's episodes: P_risk summed, lengths summed [cells] and [m], the number of
    episodes, and the ratios to the A* baseline and to the candidate oracle (None where those are 0)."""

    p_risk: float
    length_cells: int
    length_m: float
    episodes: int
    p_risk_vs_astar: float | None = None
    p_risk_vs_oracle: float | None = None
    distance_vs_astar: float | None = None

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: Mapping) -> "MethodTotals":
        return cls(float(d["p_risk"]), int(d["length_cells"]), float(d["length_m"]), int(d["episodes"]),
                   d.get("p_risk_vs_astar"), d.get("p_risk_vs_oracle"), d.get("distance_vs_astar"))


@dataclass(frozen=True)
class SweepTotals:
    """privacy-path at one lambda over an area's episodes: P_risk, length [cells], ratios to A*."""

    privacy_weight: float
    p_risk: float
    length_cells: int
    p_risk_vs_astar: float | None
    distance_vs_astar: float | None

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: Mapping) -> "SweepTotals":
        return cls(float(d["privacy_weight"]), float(d["p_risk"]), int(d["length_cells"]), d.get("p_risk_vs_astar"),
                   d.get("distance_vs_astar"))


VLM_COLUMNS = ("vote_agreement", "valid_votes", "fallbacks", "prompt_tokens", "completion_tokens", "latency_p50_s",
               "latency_p95_s", "cost")


@dataclass(frozen=True)
class LeaderboardRow:
    """One selector over every episode of an evaluation.

    P_risk and distance relative to A* and P_risk relative to the oracle (sums over all
    episodes), the share of episodes choosing the oracle's candidate (None for a selector
    with paths of its own); for VLM selectors also the vote agreement, the share of valid
    votes, fallbacks, tokens, latency percentiles [s] and cost (None: not a VLM selector
    or no price given).
    """

    selector: str
    episodes: int
    p_risk_vs_astar: float | None
    p_risk_vs_oracle: float | None
    distance_vs_astar: float | None
    oracle_agreement: float | None
    vote_agreement: float | None = None
    valid_votes: float | None = None
    fallbacks: int | None = None
    prompt_tokens: int | None = None
    completion_tokens: int | None = None
    latency_p50_s: float | None = None
    latency_p95_s: float | None = None
    cost: float | None = None

    @property
    def asks_vlm(self) -> bool:
        return self.prompt_tokens is not None

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        return d if self.asks_vlm else {k: v for k, v in d.items() if k not in VLM_COLUMNS}

    @classmethod
    def from_dict(cls, d: Mapping) -> "LeaderboardRow":
        return cls(**{f.name: d.get(f.name) for f in fields(cls)})


@dataclass(frozen=True)
class Summary:
    """results.json's ``summary``: per area and method the :class:`MethodTotals`; per area the choice
    (1 - oracle / A* P_risk) and whether it offers a discreet alternative; the leaderboard; the lambda
    sweep per area; each route selector's agreement with the oracle."""

    areas: Mapping[str, Mapping[str, MethodTotals]]
    choice: Mapping[str, float | None]
    leaderboard: tuple[LeaderboardRow, ...] = ()
    discreet_alternative: Mapping[str, bool] = field(default_factory=dict)
    privacy_sweep: Mapping[str, tuple[SweepTotals, ...]] = field(default_factory=dict)
    oracle_agreement: Mapping[str, float | None] = field(default_factory=dict)

    def choice_line(self, area: str) -> str:
        """One sentence: does ``area`` offer a discreet alternative, at what distance."""
        c = self.choice.get(area)
        o = self.areas[area][ORACLE]
        if c is None:
            return "choice n/a: the A* path has no P_risk, so there is nothing to avoid"
        if c >= choice_threshold:
            return (f"choice {c:.2f}: a discreet alternative exists (best candidate at {100 * (1 - c):.0f}% of "
                    f"A*'s P_risk, {o.distance_vs_astar:.2f}x its distance)")
        return f"choice {c:.2f}: no discreet alternative (every route passes about as many occupied rooms as A*)"

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"areas": {a: {m: t.to_dict() for m, t in per.items()} for a, per in self.areas.items()},
                             "choice": dict(self.choice), "leaderboard": [r.to_dict() for r in self.leaderboard],
                             "discreet_alternative": dict(self.discreet_alternative)}
        if self.privacy_sweep:
            d["privacy_sweep"] = {a: [p.to_dict() for p in pts] for a, pts in self.privacy_sweep.items()}
        if self.oracle_agreement:
            d["oracle_agreement"] = dict(self.oracle_agreement)
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> "Summary":
        return cls({a: {m: MethodTotals.from_dict(t) for m, t in per.items()} for a, per in d["areas"].items()},
                   dict(d.get("choice", {})), tuple(LeaderboardRow.from_dict(r) for r in d.get("leaderboard", [])),
                   dict(d.get("discreet_alternative", {})),
                   {a: tuple(SweepTotals.from_dict(p) for p in pts) for a, pts in (d.get("privacy_sweep") or {}).items()},
                   dict(d.get("oracle_agreement") or {}))


@dataclass(frozen=True)
class AreaRef:
    """A map folder of an evaluation: its path and the SHA-256 [hex] of its maps.npz and scene.json."""

    path: str
    maps_sha256: str = ""


@dataclass(frozen=True)
class Results:
    """The content of ``results.json``: the run's key, the map folders by label, every episode, the summary,
    the methods in table order and the risk settings (``sensitive_types``, ``sigma_d``)."""

    run_key: str
    areas: Mapping[str, AreaRef]
    episodes: tuple[EpisodeResult, ...]
    summary: Summary
    methods: tuple[str, ...]
    risk: Mapping[str, Any] = field(default_factory=dict)
    version: int = RESULTS_VERSION

    def to_dict(self) -> dict:
        return {"version": RESULTS_VERSION, "run_key": self.run_key,
                "areas": {n: {"path": a.path, "maps_sha256": a.maps_sha256} for n, a in self.areas.items()},
                "episodes": [e.to_dict() for e in self.episodes], "summary": self.summary.to_dict(),
                "methods": list(self.methods), "risk": dict(self.risk)}

    @classmethod
    def from_dict(cls, d: Mapping) -> "Results":
        version = int(d.get("version", 1))
        if version > RESULTS_VERSION:
            raise DataFormatError(f"results.json version {version} is newer than this panav reads "
                                  f"({RESULTS_VERSION})", hint="upgrade panav")
        return cls(str(d.get("run_key", "")),
                   {n: AreaRef(str(a.get("path", n)), str(a.get("maps_sha256", ""))) for n, a in
                    (d.get("areas") or {}).items()},
                   tuple(EpisodeResult.from_dict(e) for e in d["episodes"]), Summary.from_dict(d["summary"]),
                   tuple(d["methods"]), dict(d.get("risk") or {}), version)


def read_results(path: str | os.PathLike) -> Results:
    """Read a ``results.json`` of any version (or the folder holding it); InputError when it is not one."""
    return _read(path, "results.json", Results.from_dict, "rerun `panav evaluate`")


# --------------------------------------------------------------------------- plan.json


@dataclass(frozen=True)
class CandidateRecord:
    """A candidate of a plan.json: id, kind, rooms, length [m], waypoints [m] in the map frame and, in an
    evaluated plan, its P_risk."""

    id: int
    kind: str
    rooms: tuple[str, ...]
    length_m: float
    waypoints_m: tuple[tuple[float, float], ...]
    p_risk: float | None = None

    @classmethod
    def from_dict(cls, d: Mapping) -> "CandidateRecord":
        return cls(int(d["id"]), str(d.get("kind", "route")), tuple(d.get("rooms", ())), float(d["length_m"]),
                   tuple((float(x), float(y)) for x, y in d.get("waypoints_m", ())), _r(d.get("p_risk"), 6))


@dataclass(frozen=True)
class EvaluationRecord:
    """What ``panav evaluate`` adds to an episode's plan.json: every selector's choice (``selections``),
    the risk settings, the candidates' Pareto front (ids) and the lambda sweep."""

    selections: Mapping[str, Mapping[str, Any]]
    risk: Mapping[str, Any]
    pareto_front: tuple[int, ...] = ()
    privacy_sweep: tuple[Mapping[str, Any], ...] = ()

    def to_dict(self) -> dict:
        d = {"selections": {k: dict(v) for k, v in self.selections.items()}, "risk": dict(self.risk),
             "pareto_front": list(self.pareto_front)}
        if self.privacy_sweep:
            d["privacy_sweep"] = [dict(p) for p in self.privacy_sweep]
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> "EvaluationRecord":
        return cls({k: dict(v) for k, v in (d.get("selections") or {}).items()}, dict(d.get("risk") or {}),
                   tuple(int(i) for i in d.get("pareto_front", ())), tuple(dict(p) for p in d.get("privacy_sweep", ())))


_EVALUATION_KEYS = ("selections", "risk", "pareto_front", "privacy_sweep")
PLAN_CORE_KEYS = frozenset({"version", "start", "goal", "instruction", "selector", "selected", "candidates",
                            "baseline_astar", "grid", "search", "params", "timings", "map_dir", "selection",
                            "evaluation"})


@dataclass(frozen=True)
class PlanFile:
    """A plan.json as its readers (the report, a notebook) see it, whatever its version.

    ``selection`` is the selector's record (votes, tally, model, scores, fallback, ...);
    ``evaluation`` is None for a plan of ``panav plan``; ``baseline_length_m`` and
    ``baseline_p_risk`` describe the A* baseline, ``baseline_waypoints_m`` its polyline [m].
    """

    start: str
    goal: str
    instruction: str
    selector: str | None
    selected: int | None
    candidates: tuple[CandidateRecord, ...]
    selection: Mapping[str, Any] = field(default_factory=dict)
    evaluation: EvaluationRecord | None = None
    baseline_length_m: float | None = None
    baseline_p_risk: float | None = None
    baseline_waypoints_m: tuple[tuple[float, float], ...] = ()
    map_dir: str | None = None
    version: int = PLAN_VERSION
    time: Mapping[str, Any] | None = None  # ``panav plan --at``'s record (params.time): the time, the wait, ...
    route_note: str | None = None  # why the candidates are not routes through transit rooms alone (search.fallback)

    def candidate(self, cid: int | None) -> CandidateRecord | None:
        return next((c for c in self.candidates if c.id == cid), None)

    @classmethod
    def from_dict(cls, d: Mapping) -> "PlanFile":
        version = int(d.get("version", 1))
        if version > PLAN_VERSION:
            raise DataFormatError(f"plan.json version {version} is newer than this panav reads ({PLAN_VERSION})",
                                  hint="upgrade panav")
        d = plan_dict_v2(d)  # 0.1's layout nested as 0.2 writes it
        selection, ev = dict(d.get("selection") or {}), d.get("evaluation")
        base = d.get("baseline_astar") or {}
        return cls(str(d["start"]), str(d["goal"]), str(d.get("instruction", "")), d.get("selector"),
                   None if d.get("selected") is None else int(d["selected"]),
                   tuple(CandidateRecord.from_dict(c) for c in d["candidates"]), selection,
                   None if ev is None else EvaluationRecord.from_dict(ev),
                   _r(base.get("length_m"), 3) if base else None, _r(base.get("p_risk"), 6) if base else None,
                   tuple((float(x), float(y)) for x, y in base.get("waypoints_m", ())), d.get("map_dir"), version,
                   (d.get("params") or {}).get("time") if isinstance(d.get("params"), dict) else None,
                   (d.get("search") or {}).get("fallback") if isinstance(d.get("search"), dict) else None)


def plan_dict_v2(d: Mapping) -> dict:
    """A plan.json dict of any version in the layout of version 2 (the selection and evaluation nested)."""
    if int(d.get("version", 1)) >= 2:
        return dict(d)
    out = {k: v for k, v in d.items() if k in PLAN_CORE_KEYS}
    out["version"] = PLAN_VERSION
    out["selection"] = {k: v for k, v in d.items() if k not in PLAN_CORE_KEYS and k not in _EVALUATION_KEYS}
    ev = {k: d[k] for k in _EVALUATION_KEYS if k in d}
    if ev:
        out["evaluation"] = ev
    return out


def read_plan_file(path: str | os.PathLike) -> PlanFile:
    """Read a ``plan.json`` of any version (or the folder holding it); InputError when it is not one."""
    return _read(path, "plan.json", PlanFile.from_dict, "plan again with `panav plan`")


def _read(path, name: str, parse, hint: str):
    path = Path(path)
    if path.is_dir():
        path = path / name
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"no such file: {path}", hint=hint) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"{path}: not readable ({type(exc).__name__})", hint=hint) from None
    try:
        d = json.loads(text, parse_constant=lambda c: math.nan)
        if not isinstance(d, dict):
            raise TypeError("not a JSON object")
        return parse(d)
    except (ValueError, KeyError, TypeError, IndexError, RecursionError) as exc:
        raise DataFormatError(f"{path}: not a panav {name} ({type(exc).__name__}: {exc})", hint=hint) from None
