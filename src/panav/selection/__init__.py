"""Stage 5, selection: choose one candidate of a :class:`~panav.planning.Plan`.

Selectors: ``shortest`` (candidate 0), ``privacy`` (the offline exposure rule,
:mod:`.privacy`) and ``vlm`` (a vision-language model votes, :mod:`.vlm`).
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError, VLMError
from ..planning.plan import Plan
from .backend import BackendError, ChatBackend, Completion, OpenAICompatibleBackend, public_url
from .cache import AnswerCache
from .parse import Answer, parse_answer, parse_id
from .privacy import WEIGHTS, RoomDoors, exposure_scores, object_kind, radius_default
from .vlm import VLMOptions, Vote, build_messages, load_prompts, majority, run_votes, vote_record

SELECTORS = ("shortest", "privacy", "vlm")
FALLBACKS = ("error", "privacy", "shortest")


def room_doors(rooms, edges) -> list[RoomDoors]:
    """Door points of each room from the topology's edge portals (its centre when none is known)."""
    doors: dict[str, list] = {r.name: [] for r in rooms}
    for e in edges:
        p = e.get("portal_m")
        if p is not None:
            for end in (e["a"], e["b"]):
                if end in doors:
                    doors[end].append(p)
    return [RoomDoors(r.name, r.type, np.asarray(doors[r.name] or [r.center_m], float).reshape(-1, 2))
            for r in rooms]


def select_shortest(plan: Plan) -> Plan:
    """Pick the shortest candidate (ties: the lower id)."""
    best = min(plan.candidates, key=lambda c: (c.path.length_m, c.id))
    plan.selector, plan.selected = "shortest", best.id
    return plan


def select_privacy(plan: Plan, rooms: list[RoomDoors], *, radius_m: float = radius_default) -> Plan:
    """Pick the candidate least exposed to occupied rooms (see :mod:`panav.selection.privacy`)."""
    kind = object_kind(plan.instruction)
    weights = WEIGHTS[kind]
    grid = plan.grid
    paths = [np.column_stack(grid.cell_to_world(c.path.cells[:, 0], c.path.cells[:, 1])) for c in plan.candidates]
    scores = exposure_scores(paths, rooms, exclude={plan.start, plan.goal}, weights=weights,
                             resolution=grid.resolution, radius_m=radius_m)
    best = min(range(len(plan.candidates)),
               key=lambda i: (scores[i]["score"], plan.candidates[i].path.length_m, plan.candidates[i].id))
    plan.selector, plan.selected = "privacy", plan.candidates[best].id
    plan.selection["privacy"] = {"object": kind, "radius_m": radius_m, "weights": weights,
                                 "scores": [{"id": c.id, **s} for c, s in zip(plan.candidates, scores)]}
    return plan


def select_vlm(plan: Plan, images: list[bytes], mime: str, backend: ChatBackend, opts: VLMOptions, *,
               on_failure: str = "error", rooms: list[RoomDoors] | None = None,
               cache: AnswerCache | None = None) -> Plan:
    """Let the VLM vote among the candidates (pictures in candidate order).

    Raises
    ------
    VLMError
        Too few valid votes (or no server) and ``on_failure='error'``. Otherwise the
        fallback selector is applied and recorded in ``plan.selection['fallback']``.
    """
    if on_failure not in FALLBACKS:
        raise InputError(f"unknown --on-vlm-failure '{on_failure}'", hint=f"one of {', '.join(FALLBACKS)}")
    if len(images) != len(plan.candidates):
        raise InputError(f"{len(images)} pictures for {len(plan.candidates)} candidates")
    system, user = load_prompts(opts.prompt_file)
    ids = [c.id for c in plan.candidates]
    messages = build_messages(system=system, user_template=user, instruction=plan.instruction, start=plan.start,
                              goal=plan.goal, ids=ids, images=images, mime=mime)
    prompt_text = system + "\n" + user + "\n" + plan.instruction + plan.start + plan.goal
    if cache is None and opts.use_cache:
        cache = AnswerCache()
    result = run_votes(backend, opts, messages=messages, prompt_text=prompt_text, images=images, candidate_ids=ids,
                       lengths={c.id: c.path.length_m for c in plan.candidates}, cache=cache if opts.use_cache else None)
    plan.selection.update(vote_record(result, opts))
    if result.failure is None:
        plan.selector, plan.selected = "vlm", result.winner
        return plan
    where = public_url(opts.base_url) or "the OpenAI API"
    if on_failure == "error":
        raise VLMError(f"VLM selection failed ({opts.model} at {where}): {result.failure}",
                       hint="check --vlm-base-url and --vlm-model, or use --on-vlm-failure privacy|shortest")
    if on_failure == "privacy":
        select_privacy(plan, rooms or [])
    else:
        select_shortest(plan)
    plan.selection["fallback"] = {"selector": plan.selector, "reason": result.failure}
    return plan


__all__ = ["Answer", "AnswerCache", "BackendError", "ChatBackend", "Completion", "FALLBACKS", "OpenAICompatibleBackend",
           "RoomDoors", "SELECTORS", "VLMOptions", "Vote", "WEIGHTS", "build_messages", "exposure_scores", "load_prompts",
           "majority", "object_kind", "parse_answer", "parse_id", "room_doors", "run_votes", "select_privacy",
           "select_shortest", "select_vlm"]
