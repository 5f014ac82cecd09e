"""The built-in selectors, registered by name (:mod:`.registry`).

* ``shortest``: candidate 0 (the shortest route).
* ``privacy``: the offline rule: the candidate route with the least exposure integrated
  along it (the exposure layer with the rule's room weights, :mod:`.privacy`).
* ``vlm``: the paper's selection: a vision-language model votes among the candidate
  pictures (:mod:`.vlm`).
* ``privacy-path``: not a pick among the k routes but one least-cost path on length +
  lambda x exposure (rule weights), added as a candidate of kind ``privacy-path``.
* ``privacy-path-vlm``: the same path with the room weights a VLM gives (one request with
  one labelled top view per sample; the median over samples).
"""
from __future__ import annotations

import base64

import numpy as np

from ..errors import InputError, VLMError
from ..planning import (PRIVACY_PATH, Candidate, budgeted_privacy_path, max_detour_searches, path_exposure,
                        privacy_path)
from .backend import public_url
from .parse import json_objects
from .privacy import WEIGHTS, room_weights
from .base import FAIL_ERROR, REGISTRY, Selection, SelectionInput, register  # noqa: F401 (REGISTRY: re-exported with the built-ins in it)
from .vlm import build_messages, collect_samples, load_prompts, quorum_failure, run_votes, vote_record


@register("shortest", help="the shortest candidate route")
def select_shortest(inp: SelectionInput) -> Selection:
    best = min(inp.plan.routes, key=lambda c: (c.path.length_m, c.id))
    return Selection("shortest", best.id)


def _rule_exposure(inp: SelectionInput):
    kind, w = room_weights(inp.room_types, inp.plan.instruction)
    return kind, w, inp.exposure(w)


@register("privacy", help="offline rule: the route least exposed to occupied rooms (no model)")
def select_privacy(inp: SelectionInput) -> Selection:
    kind, _, E = _rule_exposure(inp)
    res = inp.maps.grid.resolution
    scores = {c.id: path_exposure(E, c.path.cells, res) for c in inp.plan.routes}
    best = min(inp.plan.routes, key=lambda c: (round(scores[c.id], 9), c.path.length_m, c.id))
    return Selection("privacy", best.id, {"privacy": {
        "object": kind, "weights": WEIGHTS[kind], "exposure_range_m": inp.options.exposure_range_m,
        "scores": [{"id": c.id, "score": round(scores[c.id], 4)} for c in inp.plan.routes]}})


def _fallback(inp: SelectionInput, failure: str, what: str) -> Selection:
    opts = inp.options
    where = public_url(opts.vlm.base_url) or "the OpenAI API"
    if opts.on_vlm_failure == FAIL_ERROR:
        raise VLMError(f"{what} failed ({opts.vlm.model} at {where}): {failure}",
                       hint="check --vlm-base-url and --vlm-model, or use --on-vlm-failure privacy|shortest")
    return REGISTRY[opts.on_vlm_failure].run(inp)  # a built-in needing no model (checked with the options)


@register("vlm", help="the paper's method: a vision-language model votes among the route pictures", needs_vlm=True)
def select_vlm(inp: SelectionInput) -> Selection:
    plan, opts = inp.plan, inp.options
    if opts.vlm is None:
        raise InputError("--selector vlm needs a model", hint="use --vlm-model NAME or set PANAV_VLM_MODEL")
    routes = plan.routes
    if len(inp.images) != len(routes):
        raise InputError(f"{len(inp.images)} pictures for {len(routes)} candidates")
    system, user = load_prompts(opts.vlm.prompt_file)
    ids = [c.id for c in routes]
    messages = build_messages(system=system, user_template=user, instruction=plan.instruction, start=plan.start,
                              goal=plan.goal, ids=ids, images=inp.images, mime=inp.mime, context=opts.context)
    prompt_text = system + "\n" + user + "\n" + plan.instruction + plan.start + plan.goal + opts.context
    result = run_votes(inp.vlm_backend(), opts.vlm, messages=messages, prompt_text=prompt_text, images=inp.images,
                       candidate_ids=ids, lengths={c.id: c.path.length_m for c in routes}, cache=inp.answer_cache(),
                       limiters=inp.request_limits())
    record = vote_record(result, opts.vlm)
    if result.failure is None:
        return Selection("vlm", result.winner, record)
    fb = _fallback(inp, result.failure, "VLM selection")
    return Selection(fb.selector, fb.selected, {**record, **dict(fb.record)},
                     {"selector": fb.selector, "reason": result.failure}, fb.candidate)


def _privacy_path_selection(inp: SelectionInput, name: str, weights: np.ndarray, record: dict) -> Selection:
    plan, opts = inp.plan, inp.options
    E = inp.exposure(weights)
    budget = {}
    lam = opts.privacy_weight
    if opts.max_detour is None:
        path = privacy_path(inp.planner(), plan.start, plan.goal, E, privacy_weight=lam, transit=opts.transit,
                            through=plan.through_rooms, costmap=inp.step_costmap())
    else:  # the detour budget: lambda searched (a bounded number of A* runs, recorded)
        found = budgeted_privacy_path(inp.planner(), plan.start, plan.goal, E, max_detour=opts.max_detour,
                                      transit=opts.transit, through=plan.through_rooms,
                                      costmap=inp.step_costmap())
        path, lam = found.path, found.privacy_weight
        budget = {"max_detour": found.max_detour, "length_ratio": round(found.length_ratio, 4),
                  "shortest_length_m": round(found.shortest_m, 3), "searches": found.searches,
                  "max_searches": max_detour_searches,
                  "lambdas_tried": [round(float(t[0]), 4) for t in found.tried]}
    cid = max((c.id for c in plan.candidates), default=-1) + 1
    cand = Candidate(cid, path, PRIVACY_PATH)
    names = [r.name for r in inp.maps.rooms]
    rec = {"privacy_path": {**record, "privacy_weight": lam, **budget,
                            "exposure_range_m": opts.exposure_range_m,
                            "exposure": round(path_exposure(E, path.cells, inp.maps.grid.resolution), 4),
                            "room_weights": {n: round(float(w), 4) for n, w in zip(names, weights) if w > 0}}}
    return Selection(name, cid, rec, None, cand)


@register("privacy-path", help="offline: one least-cost path on length + lambda x exposure (rule weights)")
def select_privacy_path(inp: SelectionInput) -> Selection:
    kind, w = room_weights(inp.room_types, inp.plan.instruction)
    return _privacy_path_selection(inp, "privacy-path", w, {"object": kind, "weights_source": "rule"})


def _load_weight_prompts() -> tuple[str, str]:
    from importlib import resources

    pkg = resources.files("panav") / "data"
    return ((pkg / "prompt_weights_system.txt").read_text(encoding="utf-8"),
            (pkg / "prompt_weights_user.txt").read_text(encoding="utf-8"))


def parse_sensitivities(text: str | None, names: list[str]) -> tuple[dict | None, str | None, str, str]:
    """Read ``{"sensitivity": {room: w}}`` from an answer: (weights, error, observation, reasoning).

    Weights must be finite numbers in [0, 1] (a number given as a string is read); unknown
    room names are ignored; an answer naming no known room is invalid.
    """
    if not text or not text.strip():
        return None, "empty answer", "", ""
    known = set(names)
    for obj in json_objects(text):
        sens = obj.get("sensitivity", obj.get("sensitivities"))
        if not isinstance(sens, dict):
            continue
        out = {}
        for k, v in sens.items():
            if k not in known or isinstance(v, bool):
                continue
            if isinstance(v, str) and len(v) > 32:
                continue
            try:
                f = float(v)
            except (TypeError, ValueError, OverflowError):  # 1 followed by 400 zeros: no weight
                continue
            if np.isfinite(f) and 0.0 <= f <= 1.0:
                out[k] = f
        if out:
            return out, None, str(obj.get("observation", "")), str(obj.get("reasoning", ""))
        return None, "no valid sensitivity for a known room", "", ""
    return None, "no sensitivity object", "", ""


@register("privacy-path-vlm", help="one least-cost path with room weights a VLM gives (one image per request)",
          needs_vlm=True)
def select_privacy_path_vlm(inp: SelectionInput) -> Selection:
    from .. import render

    plan, opts = inp.plan, inp.options
    if opts.vlm is None:
        raise InputError("--selector privacy-path-vlm needs a model", hint="use --vlm-model NAME or set PANAV_VLM_MODEL")
    rooms = [r for r in inp.maps.rooms if r.type != "hallway" and r.name not in (plan.start, plan.goal)]
    names = [r.name for r in rooms]
    system, user = _load_weight_prompts()
    img = render.encode(render.labelled_top_view(inp.maps), "jpeg")
    text = user.format(instruction=plan.instruction or "(none given)", start=plan.start, goal=plan.goal, n=len(rooms),
                       rooms="\n".join(f"- {r.name}: {r.type}" for r in rooms))
    messages = [{"role": "system", "content": system},
                {"role": "user", "content": [
                    {"type": "text", "text": text},
                    {"type": "image_url", "image_url": {"url": "data:image/jpeg;base64," + base64.b64encode(img).decode()}}]}]
    votes = collect_samples(inp.vlm_backend(), opts.vlm, messages=messages, prompt_text=system + "\n" + text, images=[img],
                            parse=lambda t: parse_sensitivities(t, names), cache=inp.answer_cache(),
                            limiters=inp.request_limits())
    kind, rule = room_weights(inp.room_types, plan.instruction)
    failure = quorum_failure(votes, opts.vlm)
    samples = [{"sample": v.sample, "valid": v.valid, "sensitivity": v.value, "observation": v.observation,
                "reasoning": v.reasoning, "error": v.error, "latency_s": v.latency_s, "usage": v.usage,
                "attempts": v.attempts, "cached": v.cached} for v in votes]
    record = {"object": kind, "model": opts.vlm.model, "samples": samples,
              "vlm": {"base_url": public_url(opts.vlm.base_url), "temperature": opts.vlm.temperature,
                      "votes": opts.vlm.votes, "quorum": opts.vlm.needed,
                      "valid_votes": sum(v.valid for v in votes)}}
    if failure is not None:
        if opts.on_vlm_failure == "privacy-path":  # the same path with the rule's weights
            sel = _privacy_path_selection(inp, "privacy-path-vlm", rule,
                                          {**record, "weights_source": "rule (fallback)"})
            return Selection(sel.selector, sel.selected, sel.record, {"selector": "privacy-path", "reason": failure},
                             sel.candidate)
        fb = _fallback(inp, failure, "VLM room weights")  # exit 4 with 'error', else the selector asked for
        return Selection(fb.selector, fb.selected, {**record, **dict(fb.record)},
                         {"selector": fb.selector, "reason": failure}, fb.candidate)
    weights = rule.copy()
    source = {}
    for r in rooms:
        vals = [v.value[r.name] for v in votes if v.valid and r.name in v.value]
        if vals:
            weights[r.id] = float(np.median(vals))
            source[r.name] = "vlm"
        else:
            source[r.name] = "rule"
    return _privacy_path_selection(inp, "privacy-path-vlm", weights,
                                   {**record, "weights_source": "vlm (median over valid samples)",
                                    "weight_source_per_room": source})
