"""``--selector privacy``: a transparent rule that needs no model and no network.

Each candidate is scored by its exposure to occupied rooms: for every room other than
the start and the goal, the metres of the path that run within ``radius_m`` (2 m) of
one of its doors, times a weight for the room's type. The weights depend on what is
carried (a small table, chosen from the instruction's words). The lowest score wins;
ties go to the shorter candidate. The rule never reads the evaluation's risk field.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

radius_default = 2.0  # [m] a path this close to a door is exposed to the room

#: weight of passing one metre near a door of a room of each type, per kind of object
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


@dataclass(frozen=True)
class RoomDoors:
    """A room and the (x, y) [m] points where it opens (door portals, or its centre)."""

    name: str
    type: str
    doors_m: np.ndarray


def exposure_scores(paths_m: list[np.ndarray], rooms: list[RoomDoors], *, exclude: set[str], weights: dict[str, float],
                    resolution: float, radius_m: float = radius_default) -> list[dict]:
    """Per path (cell centres (K, 2) [m]): the total score and the exposure [m] per room.

    A loop over rooms, vectorised over the path's cells: the metres within ``radius_m``
    of any door of the room, weighted by ``weights[room type]``.
    """
    scored = [r for r in rooms if r.name not in exclude and weights.get(r.type, 0.0) > 0 and len(r.doors_m)]
    out = []
    for path in paths_m:
        per: dict[str, float] = {}
        score = 0.0
        if len(path):
            tree = cKDTree(path)
            for r in scored:
                near = np.unique(np.concatenate([np.asarray(tree.query_ball_point(d, r=radius_m), dtype=np.int64)
                                                 for d in np.asarray(r.doors_m, float)]))
                if near.size:
                    per[r.name] = round(float(near.size * resolution), 2)
                    score += weights[r.type] * near.size * resolution
        out.append({"score": round(score, 3), "rooms": dict(sorted(per.items()))})
    return out
