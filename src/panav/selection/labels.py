"""``panav label``: a VLM gives each found room a type from a crop of the top view.

One request per room (its crop, :func:`panav.render.room_crop_image`, and its area,
width and door count), ``votes`` samples through the same client, cache, retries,
deadlines and rate limits as the selection (:func:`panav.selection.vlm.collect_samples`);
the type most valid samples name wins (ties: the first in :data:`LABEL_TYPES` order). A
room whose samples fall short of the quorum keeps its type, and says why.
"""
from __future__ import annotations

import base64
import re
from collections import Counter
from dataclasses import dataclass, field
from importlib import resources

from ..ingest.scene import ROOM_TYPES, UNKNOWN_ROOM_TYPE
from .parse import json_objects
from .vlm import RateLimiters, VLMOptions, _run_concurrently, collect_samples, quorum_failure

#: what a room may be labelled (hallways are found by geometry and never relabelled)
LABEL_TYPES: tuple[str, ...] = tuple(t for t in ROOM_TYPES if t != "hallway") + (UNKNOWN_ROOM_TYPE,)
rooms_in_flight = 4  # rooms asked at once (each asks its samples at once; the rate limiter caps the total)


def _norm(text: str) -> str:
    return re.sub(r"[^a-z]", "", text.lower())


_BY_NORM = {_norm(t): t for t in LABEL_TYPES} | {"conference": "conferenceRoom", "meetingroom": "conferenceRoom",
                                                 "toilet": "WC", "restroom": "WC", "bathroom": "WC",
                                                 "kitchen": "pantry", "copy": "copyRoom", "printroom": "copyRoom",
                                                 "unknown": UNKNOWN_ROOM_TYPE}


def parse_room_type(text: str | None) -> tuple[str | None, str | None, str, str]:
    """Read ``{"type": ...}`` from an answer: (type, error, observation, reasoning).

    The type is matched to :data:`LABEL_TYPES` ignoring case, spaces and punctuation
    (``"Conference room"`` is ``conferenceRoom``); anything else is an invalid sample.
    """
    if not text or not text.strip():
        return None, "empty answer", "", ""
    for obj in json_objects(text):
        t = obj.get("type", obj.get("room_type"))
        if not isinstance(t, str):
            continue
        got = _BY_NORM.get(_norm(t))
        obs, why = str(obj.get("observation", "")), str(obj.get("reasoning", ""))
        if got is None:
            return None, f"type '{t[:40]}' is not one of the room types", obs, why
        return got, None, obs, why
    return None, "no type in the answer", "", ""


@dataclass(frozen=True)
class RoomFacts:
    """What the request tells about a room besides its picture."""

    name: str
    area_m2: float
    width_m: float
    doors: int


@dataclass
class RoomLabel:
    """One room's outcome: ``type`` is None when no quorum was reached (``failure`` says why)."""

    name: str
    type: str | None
    votes: dict = field(default_factory=dict)
    valid: int = 0
    asked: int = 0
    reasoning: str = ""
    failure: str | None = None
    samples: list = field(default_factory=list)


def load_label_prompts() -> tuple[str, str]:
    pkg = resources.files("panav") / "data"
    return ((pkg / "prompt_label_system.txt").read_text(encoding="utf-8"),
            (pkg / "prompt_label_user.txt").read_text(encoding="utf-8"))


def label_rooms(crops: dict[str, bytes], facts: dict[str, RoomFacts], opts: VLMOptions, *, backend=None,
                cache=None, progress=None, limiters=None) -> list[RoomLabel]:
    """Ask the VLM for the type of every room in ``crops`` (room name -> JPEG bytes).

    Parameters
    ----------
    crops : dict of str to bytes
        The picture of each room to label.
    facts : dict of str to RoomFacts
    opts : VLMOptions
    backend : ChatBackend, optional, keyword-only
        Default: an OpenAI-compatible client for ``opts``.
    cache : AnswerCache, optional, keyword-only
    progress : callable, optional, keyword-only
        ``progress("label rooms", done, total)``.
    limiters : RateLimiters, optional, keyword-only
        The request limits shared by every room's samples (default: one set for this call).

    Returns
    -------
    list of RoomLabel
        In the order of ``crops``.
    """
    import threading

    opts.validate()
    if backend is None:
        from .backend import OpenAICompatibleBackend

        backend = OpenAICompatibleBackend(opts.model, base_url=opts.base_url, api_key=opts.api_key())
    system, user = load_label_prompts()
    limiters = limiters if limiters is not None else RateLimiters()
    types = ", ".join(LABEL_TYPES)
    done = [0]
    lock = threading.Lock()

    def one(name: str) -> RoomLabel:
        f = facts[name]
        img = crops[name]
        text = user.format(name=name, area=f.area_m2, width=f.width_m, doors=f.doors, types=types)
        messages = [{"role": "system", "content": system},
                    {"role": "user", "content": [
                        {"type": "text", "text": text},
                        {"type": "image_url",
                         "image_url": {"url": "data:image/jpeg;base64," + base64.b64encode(img).decode()}}]}]
        votes = collect_samples(backend, opts, messages=messages, prompt_text=system + "\n" + text, images=[img],
                                parse=parse_room_type, cache=cache, limiters=limiters)
        tally = Counter(v.value for v in votes if v.valid)
        failure = quorum_failure(votes, opts)
        winner = None
        reason = ""
        if failure is None and tally:
            top = max(tally.values())
            winner = min((t for t, n in tally.items() if n == top), key=LABEL_TYPES.index)
            reason = next((v.reasoning or v.observation for v in votes if v.valid and v.value == winner), "")
        samples = [{"sample": v.sample, "valid": v.valid, "type": v.value, "observation": v.observation,
                    "reasoning": v.reasoning, "error": v.error, "latency_s": v.latency_s, "usage": v.usage,
                    "attempts": v.attempts, "cached": v.cached} for v in votes]
        with lock:
            done[0] += 1
            if progress:
                progress("label rooms", done[0], len(crops))
        return RoomLabel(name, winner, dict(tally), sum(v.valid for v in votes), len(votes), reason, failure,
                         samples)

    names = list(crops)
    if progress:
        progress("label rooms", 0, len(names))
    # daemon threads, waited on in slices: Ctrl-C stops the command at once (as the selection's votes)
    return _run_concurrently(lambda i: one(names[i]), len(names), workers=rooms_in_flight)


def _typical_width_m(maps, room_id: int) -> float:
    """Twice the 95th percentile of the distance [m] from the room's free cells to its edge (as the segmentation's)."""
    import numpy as np
    from scipy import ndimage

    rows, cols = np.nonzero(maps.room_id == room_id)
    if rows.size == 0:
        return 0.0
    sl = (slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1))
    mask = (maps.room_id[sl] == room_id) & maps.traversable[sl]
    if not mask.any():
        return 0.0
    d = ndimage.distance_transform_edt(np.pad(mask, 1)) * maps.grid.resolution
    return float(2 * np.percentile(d[1:-1, 1:-1][mask], 95))


@dataclass
class LabelOutcome:
    """What ``panav label`` did to a map folder."""

    labels: list[RoomLabel]
    changed: dict[str, tuple[str, str]]  # room -> (old type, new type)
    kept_user_types: list[str]  # rooms whose type the user set (not asked; --relabel asks them too)
    not_on_map: list[str]  # rooms of rooms.yaml the map does not have (renamed: rebuild first)
    written: list[str]


def label_map(mapdir, opts: VLMOptions, *, relabel: bool = False, only: list[str] | None = None, backend=None,
              cache=None, progress=None) -> LabelOutcome:
    """Label the rooms of a map folder built with ``--rooms auto`` and write the types back.

    A room is asked when its type in ``MAPDIR/rooms.yaml`` is one panav wrote: ``room``,
    the segmentation's guess, or an earlier label; a type the user set is kept unless
    ``relabel``. The answers go into rooms.yaml (each with its reason as a
    ``# panav label:`` comment above the type; nothing else in the file changes), into
    scene.json (so ``panav plan`` uses them without a rebuild) and, with every sample,
    into ``MAPDIR/labels.json``.

    Raises
    ------
    InputError
        No rooms.yaml in ``mapdir``, or ``only`` names a room it does not have.
    VLMError
        No room reached a quorum.
    """
    from pathlib import Path

    from .. import render
    from .._io import check_can_write, write_json_atomic, write_text_atomic
    from ..errors import InputError, VLMError
    from ..ingest.scan import LABEL_COMMENT, load_rooms_file, retype_rooms_file
    from ..maps import load_bundle, update_scene_json
    from .backend import public_url

    mapdir = Path(mapdir)
    bundle = load_bundle(mapdir)
    rooms_path = mapdir / "rooms.yaml"
    if not rooms_path.is_file():
        raise InputError(f"{mapdir} has no rooms.yaml to label",
                         hint="build the map with `panav build SCAN --rooms auto -o MAPDIR`")
    check_can_write(mapdir, ["labels.json"], what="panav label")  # before asking any VLM
    rooms = load_rooms_file(rooms_path)
    seg = bundle.segmentation or {}
    wrote = {r["name"]: r["type"] for r in seg.get("regions", [])} | dict(bundle.labels)
    on_map = {r.name: r for r in bundle.rooms}
    if only:
        unknown = sorted(set(only) - {r.name for r in rooms})
        if unknown:
            raise InputError(f"rooms.yaml has no room {unknown[0]}", hint="see `panav rooms MAPDIR`")
    todo, kept, missing = [], [], []
    for r in rooms:  # loop over rooms of the file
        if r.type == "hallway" or (only and r.name not in only):
            continue
        if r.name not in on_map:
            missing.append(r.name)
            continue
        ours = r.type == UNKNOWN_ROOM_TYPE or wrote.get(r.name) == r.type
        if ours or relabel:
            todo.append(r)
        else:
            kept.append(r.name)
    seg_regions = {r["name"]: r for r in seg.get("regions", [])}
    res = bundle.grid.resolution
    facts, crops = {}, {}
    for r in todo:  # loop over the rooms to ask
        info = on_map[r.name]
        s = seg_regions.get(r.name, {})
        doors = sum(1 for e in bundle.edges if r.name in (e.a, e.b))
        width = s.get("width_m")
        if width is None:  # a map built from a rooms file: measured on its room map
            width = _typical_width_m(bundle.maps, info.id)
        facts[r.name] = RoomFacts(r.name, float(s.get("area_m2", info.n_cells * res * res)), float(width), doors)
        crops[r.name] = render.encode(render.room_crop_image(bundle.maps, r.name), "jpeg")
    labels = label_rooms(crops, facts, opts, backend=backend, cache=cache, progress=progress) if todo else []
    if todo and not any(lb.type for lb in labels):
        why = next((lb.failure for lb in labels if lb.failure), "no valid answer")
        raise VLMError(f"no room could be labelled ({opts.model} at {public_url(opts.base_url) or 'OpenAI'}): {why}",
                       hint="check --vlm-base-url and --vlm-model")
    old = {r.name: r.type for r in rooms}
    changes, changed = {}, {}
    for lb in labels:
        if lb.type is None:
            continue
        was = old[lb.name]
        note = f"{lb.type} by {opts.model}, {lb.votes.get(lb.type, 0)}/{lb.asked} samples"
        if was != lb.type and not (was == UNKNOWN_ROOM_TYPE or wrote.get(lb.name) == was):
            note += f"; was {was}, set by hand"
        reason = " ".join(lb.reasoning.split())[:300]
        changes[lb.name] = (lb.type, note + (f"\n{reason}" if reason else ""))
        if was != lb.type:
            changed[lb.name] = (was, lb.type)
    # scene.json first: it records which types panav wrote, so a run killed before rooms.yaml is rewritten
    # leaves those rooms still "ours" (asked again next time, from the cache), never taken for the user's
    written = []
    new_text = retype_rooms_file(rooms_path.read_text(), changes) if changes else None  # refuses before any write
    new_types = {n: t for n, (t, _) in changes.items()}
    scene_rooms = [dict(r.to_dict(), type=new_types.get(r.name, r.type)) for r in bundle.rooms]
    update_scene_json(mapdir, rooms=scene_rooms, labels={**bundle.labels, **new_types})
    written.append(str(mapdir / "scene.json"))
    if new_text is not None:
        write_text_atomic(rooms_path, new_text)
        written.append(str(rooms_path))
    record = {"model": opts.model, "base_url": public_url(opts.base_url), "votes": opts.votes,
              "temperature": opts.temperature, "comment_tag": LABEL_COMMENT,
              "rooms": [{"name": lb.name, "type": lb.type, "was": old[lb.name], "tally": lb.votes, "valid": lb.valid,
                         "asked": lb.asked, "failure": lb.failure, "samples": lb.samples} for lb in labels],
              "kept_user_types": kept, "not_on_map": missing}
    check_can_write(mapdir, ["labels.json"], what="panav label")  # again: one may have appeared meanwhile
    write_json_atomic(mapdir / "labels.json", record)
    written.append(str(mapdir / "labels.json"))
    from .._io import add_to_manifest

    add_to_manifest(mapdir, ["labels.json"])  # panav's: a rebuild into the folder may replace it
    return LabelOutcome(labels, changed, kept, missing, written)
