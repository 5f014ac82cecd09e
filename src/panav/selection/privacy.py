"""The rule's room sensitivities: what is carried (from the instruction's words) and each room's type.

One table (:data:`WEIGHTS`) serves every consumer of room sensitivity: the ``privacy``
selector, the ``privacy-path`` selectors (and the fallback of ``privacy-path-vlm``), the
Nav2 privacy mask and the privacy-weighted route graph, all through the exposure layer
(:func:`panav.planning.exposure_layer`). It never reads the evaluation's risk field.
"""
from __future__ import annotations

import re

import numpy as np

from ..ingest.scene import UNKNOWN_ROOM_TYPE

#: sensitivity in [0, 1] of a room of each type, per kind of object carried
WEIGHTS: dict[str, dict[str, float]] = {
    "confidential": {"office": 1.0, "conferenceRoom": 1.0, "openspace": 1.0, "lobby": 0.8, "copyRoom": 0.6,
                     "lounge": 0.6, "pantry": 0.6, "WC": 0.2, "storage": 0.1},
    "medicine": {"lounge": 1.0, "pantry": 1.0, "lobby": 1.0, "openspace": 1.0, "office": 0.8,
                 "conferenceRoom": 0.8, "copyRoom": 0.5, "WC": 0.3, "storage": 0.1},
    "fragile": {"conferenceRoom": 1.0, "lounge": 1.0, "pantry": 1.0, "lobby": 1.0, "openspace": 1.0,
                "office": 0.6, "copyRoom": 0.6, "WC": 0.3, "storage": 0.3},
    "default": {"office": 1.0, "conferenceRoom": 1.0, "openspace": 1.0, "lounge": 0.7, "pantry": 0.7,
                "lobby": 0.7, "copyRoom": 0.5, "WC": 0.2, "storage": 0.1},
}
KEYWORDS: dict[str, tuple[str, ...]] = {
    "confidential": ("classified", "confidential", "secret", "sensitive", "private", "file", "document", "paper",
                     "contract", "record"),
    "medicine": ("medicine", "medication", "medical", "drug", "pill", "prescription", "vaccine"),
    "fragile": ("fragile", "equipment", "glass", "delicate", "instrument", "device"),
}


def object_kind(instruction: str) -> str:
    """Which row of :data:`WEIGHTS` an instruction asks for (the first keyword found)."""
    words = re.findall(r"[a-z]+", (instruction or "").lower())
    for w in words:
        for kind, keys in KEYWORDS.items():
            if any(w.startswith(k) for k in keys):
                return kind
    return "default"


def room_weights(room_types: list[str], instruction: str) -> tuple[str, np.ndarray]:
    """The rule's sensitivity of every room (float64 (n_rooms,), in [0, 1]) and the object kind.

    The weight of a room is the :data:`WEIGHTS` row of what is carried (from the
    instruction's words, :func:`object_kind`) at the room's type; hallways and unknown
    types weigh 0, except ``room`` (a room ``--rooms auto`` found and nobody labelled
    yet), which weighs as an office: assumed occupied.
    """
    kind = object_kind(instruction)
    table = dict(WEIGHTS[kind])
    table.setdefault(UNKNOWN_ROOM_TYPE, table["office"])  # not yet labelled: assumed occupied, like an office
    return kind, np.array([0.0 if t == "hallway" else float(table.get(t, 0.0)) for t in room_types], np.float64)


def rule_exposure(maps, instruction: str, *, exclude: tuple[str, ...] = (), range_m: float | None = None) -> np.ndarray:
    """The exposure layer (float32 (H, W)) of a map with the rule's room weights for ``instruction``.

    ``exclude``: room names left out (a plan's start and goal); ``range_m`` [m] defaults to the planner's.
    What the Nav2 mask, the weighted route graph and the report's exposure layer show.
    """
    from ..planning import exposure_layer, exposure_range_default

    _, w = room_weights([r.type for r in maps.rooms], instruction)
    ids = {r.name: r.id for r in maps.rooms}
    return exposure_layer(maps.room_id, maps.traversable, w, resolution=maps.grid.resolution,
                          range_m=exposure_range_default if range_m is None else range_m,
                          exclude=tuple(ids[n] for n in exclude if n in ids))
