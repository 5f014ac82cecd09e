"""Ground truth of a synthetic floor, derived from its layout alone (never from its points).

* rooms: name, type, footprint (interior rectangle corners [m]);
* edges: a door joins a room to the hallway it opens onto; two hallway segments are
  joined when their rectangles come within :data:`~panav.synth.layout.hall_gap_m` (the
  topology's rule; layouts guarantee that only segments meeting at a junction do);
* doors, junctions (where two segments touch), voids (unscanned space inside the
  building) and the archetype.
"""
from __future__ import annotations

from .layout import Layout, door_width, hall_gap_m


def derive_truth(layout: Layout) -> dict:
    """The truth dict written as ``truth.json`` (without the sampling fields)."""
    rooms = sorted((r for r in layout.regions if r.kind != "void"), key=lambda r: r.name)
    edges = {tuple(sorted((d.room, d.hallway))) for d in layout.doors}
    halls = layout.by_kind("hallway")
    for i, a in enumerate(halls):
        for b in halls[i + 1:]:
            if a.rect.gap(b.rect) < hall_gap_m:
                edges.add(tuple(sorted((a.name, b.name))))
    junctions = []
    for a, b, side, (lo, hi) in layout.hallway_contacts():
        rect = layout.region(a).rect
        mid, line = (lo + hi) / 2, rect.line(side)
        c = (mid, line) if side in "SN" else (line, mid)
        junctions.append({"center_m": [round(c[0], 3), round(c[1], 3)], "hallways": sorted((a, b))})
    doors = []
    for d in layout.doors:
        c = d.center_m(layout.region(d.room).rect)
        doors.append({"room": d.room, "hallway": d.hallway, "side": d.side,
                      "interval_m": [round(d.interval_m[0], 4), round(d.interval_m[1], 4)],
                      "center_m": [round(c[0], 3), round(c[1], 3)], "width_m": door_width})
    return {
        "archetype": layout.archetype,
        "rooms": [{"name": r.name, "type": r.type, "footprint_m": r.rect.footprint()} for r in rooms],
        "edges": [list(e) for e in sorted(edges)],
        "doors": sorted(doors, key=lambda d: (d["room"], d["interval_m"])),
        "junctions": sorted(junctions, key=lambda j: j["hallways"]),
        "voids_m": [r.rect.footprint() for r in layout.by_kind("void")],
    }
