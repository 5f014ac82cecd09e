"""Layout geometry of a synthetic floor: rectangles for rooms, hallway segments and voids, doors.

A layout is plain geometry, no points: every region is an axis-aligned interior
rectangle [m]. Rooms sit :data:`wall_thickness` away from the hallway they open onto;
hallway segments of one corridor touch (no wall between them) at junctions and
corners; ``void`` regions are unscanned space inside the building (shafts, plant,
stairs, corner blocks), so a wall facing a void is an inner wall, not an exterior one.

The four wall sides are described once, in :data:`SIDES`; everything that needs a side
(door placement, wall sampling, the exterior test) reads that table.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

wall_thickness = 0.2  # [m]
door_width = 0.95  # [m]
corner_margin = 0.35  # [m] a door keeps this far from a room's corners
hall_gap_m = 3.5  # [m] hallway clouds closer than this are joined (the topology's default rule)
eps = 1e-6  # [m] geometric tolerance


@dataclass(frozen=True)
class Side:
    """One wall side of a rectangle.

    ``axis``: the coordinate that varies along the wall (0 = x, 1 = y); ``fixed``: which
    rectangle bound the wall lies on (``x0``, ``x1``, ``y0``, ``y1``); ``normal``: the
    outward unit normal; ``opposite``: the side of a neighbour that faces this one.
    """

    name: str
    axis: int
    fixed: str
    normal: tuple[int, int]
    opposite: str


SIDES: dict[str, Side] = {
    "S": Side("S", 0, "y0", (0, -1), "N"),
    "N": Side("N", 0, "y1", (0, 1), "S"),
    "W": Side("W", 1, "x0", (-1, 0), "E"),
    "E": Side("E", 1, "x1", (1, 0), "W"),
}


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle [m]: ``x0 < x1``, ``y0 < y1``."""

    x0: float
    x1: float
    y0: float
    y1: float

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0

    @property
    def area(self) -> float:
        return self.width * self.height

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)

    def span(self, axis: int) -> tuple[float, float]:
        """The extent along ``axis`` (0 = x, 1 = y) [m]."""
        return (self.x0, self.x1) if axis == 0 else (self.y0, self.y1)

    def line(self, side: str) -> float:
        """The coordinate of the wall line of ``side`` [m]."""
        return getattr(self, SIDES[side].fixed)

    def gap(self, other: "Rect") -> float:
        """Euclidean distance between the two rectangles [m] (0 when they touch or overlap)."""
        dx = max(other.x0 - self.x1, self.x0 - other.x1, 0.0)
        dy = max(other.y0 - self.y1, self.y0 - other.y1, 0.0)
        return float(np.hypot(dx, dy))

    def mirrored(self, axis: int, about: float) -> "Rect":
        if axis == 0:
            return Rect(2 * about - self.x1, 2 * about - self.x0, self.y0, self.y1)
        return Rect(self.x0, self.x1, 2 * about - self.y1, 2 * about - self.y0)

    def shifted(self, dx: float, dy: float) -> "Rect":
        return Rect(self.x0 + dx, self.x1 + dx, self.y0 + dy, self.y1 + dy)

    def footprint(self) -> list[list[float]]:
        """Corners, counter-clockwise from the lower-left one [m] (rounded to mm)."""
        r = [round(v, 3) for v in (self.x0, self.x1, self.y0, self.y1)]
        return [[r[0], r[2]], [r[1], r[2]], [r[1], r[3]], [r[0], r[3]]]


def facing(a: Rect, side: str, b: Rect, gap: float) -> tuple[float, float] | None:
    """The interval [m] along ``side`` of ``a`` where ``b`` lies ``gap`` metres beyond it.

    ``b``'s opposite wall must be at exactly that distance (within :data:`eps`); returns
    the overlap of the two rectangles' spans along the wall, or None.
    """
    s = SIDES[side]
    sign = s.normal[0] + s.normal[1]
    if abs((b.line(s.opposite) - a.line(side)) * sign - gap) > 1e-4:
        return None
    lo = max(a.span(s.axis)[0], b.span(s.axis)[0])
    hi = min(a.span(s.axis)[1], b.span(s.axis)[1])
    return (lo, hi) if hi - lo > eps else None


@dataclass(frozen=True)
class Region:
    """A room, a hallway segment or a void (unscanned space inside the building).

    ``door_sides``: for rooms, the sides a door may be put on, in order of preference;
    ``doors``: how many doors the room gets (conference rooms and open spaces may have two).
    """

    name: str
    type: str
    rect: Rect
    door_sides: tuple[str, ...] = ()
    doors: int = 1

    @property
    def kind(self) -> str:
        return {"hallway": "hallway", "void": "void"}.get(self.type, "room")


@dataclass(frozen=True)
class Door:
    """A door from ``room`` onto ``hallway`` in the room's ``side`` wall, over ``interval_m`` [m]."""

    room: str
    hallway: str
    side: str
    interval_m: tuple[float, float]

    def center_m(self, room: Rect) -> tuple[float, float]:
        """The middle of the opening, halfway through the wall [m]."""
        s = SIDES[self.side]
        along = (self.interval_m[0] + self.interval_m[1]) / 2
        across = room.line(self.side) + (s.normal[0] + s.normal[1]) * wall_thickness / 2
        return (along, across) if s.axis == 0 else (across, along)


@dataclass(frozen=True)
class Layout:
    """One floor: regions (rooms, hallway segments, voids) and doors; ``corridor_width_m`` is the mean."""

    archetype: str
    regions: tuple[Region, ...]
    doors: tuple[Door, ...] = ()
    notes: dict = field(default_factory=dict)

    def by_kind(self, kind: str) -> list[Region]:
        return [r for r in self.regions if r.kind == kind]

    def region(self, name: str) -> Region:
        for r in self.regions:
            if r.name == name:
                return r
        raise KeyError(name)

    def inside(self, xy: np.ndarray) -> np.ndarray:
        """Which points (N, 2) [m] lie in some region, voids included (bool (N,))."""
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        box = np.array([(r.rect.x0, r.rect.x1, r.rect.y0, r.rect.y1) for r in self.regions], np.float64).reshape(-1, 4)
        out = np.zeros(len(xy), bool)
        step = max(1, (1 << 20) // max(1, len(box)))  # points per chunk: about a million point-region pairs
        for i in range(0, len(xy), step):
            x, y = xy[i:i + step, :1], xy[i:i + step, 1:]
            out[i:i + step] = ((x >= box[:, 0]) & (x <= box[:, 1]) & (y >= box[:, 2]) & (y <= box[:, 3])).any(1)
        return out

    def shifted(self, dx: float, dy: float) -> "Layout":
        regions = tuple(replace(r, rect=r.rect.shifted(dx, dy)) for r in self.regions)
        doors = tuple(replace(d, interval_m=tuple(v + (dx if SIDES[d.side].axis == 0 else dy) for v in d.interval_m))
                      for d in self.doors)
        return replace(self, regions=regions, doors=doors)

    def mirrored(self, axis: int) -> "Layout":
        """The layout mirrored across its middle line along ``axis`` (before doors are placed)."""
        if self.doors:
            raise ValueError("mirror a layout before placing its doors")
        lo = min(r.rect.span(axis)[0] for r in self.regions)
        hi = max(r.rect.span(axis)[1] for r in self.regions)
        about = (lo + hi) / 2
        flip = {"W": "E", "E": "W"} if axis == 0 else {"S": "N", "N": "S"}
        return replace(self, regions=tuple(
            replace(r, rect=r.rect.mirrored(axis, about), door_sides=tuple(flip.get(s, s) for s in r.door_sides))
            for r in self.regions))

    # ------------------------------------------------------------------ derived geometry

    def hallway_contacts(self) -> list[tuple[str, str, str, tuple[float, float]]]:
        """Where two hallway segments touch: (a, b, side of a, interval along that side [m])."""
        halls = self.by_kind("hallway")
        out = []
        for i, a in enumerate(halls):
            for b in halls[i + 1:]:
                for side in SIDES:
                    iv = facing(a.rect, side, b.rect, 0.0)
                    if iv:
                        out.append((a.name, b.name, side, iv))
        return out

    def openings(self, region: Region) -> dict[str, list[tuple[float, float, float | None]]]:
        """Holes in each wall side of ``region``: (a0, a1 [m] along the side, ``"door"`` or ``"open"``).

        Doors leave a door-high hole in the room's wall and in the hallway's wall; where
        two hallway segments touch there is no wall at all.
        """
        holes: dict[str, list] = {s: [] for s in SIDES}
        for d in self.doors:
            if d.room == region.name:
                holes[d.side].append((*d.interval_m, "door"))
            elif d.hallway == region.name:
                holes[SIDES[d.side].opposite].append((*d.interval_m, "door"))
        if region.kind == "hallway":
            for a, b, side, iv in self.hallway_contacts():
                if a == region.name:
                    holes[side].append((*iv, "open"))
                elif b == region.name:
                    holes[SIDES[side].opposite].append((*iv, "open"))
        return holes

    def validate(self) -> None:
        """Check the invariants the ground truth relies on; raises ValueError naming the fault."""
        regs = list(self.regions)
        for i, a in enumerate(regs):
            if a.rect.width <= 0 or a.rect.height <= 0:
                raise ValueError(f"{a.name}: empty rectangle")
            for b in regs[i + 1:]:
                ov_x = min(a.rect.x1, b.rect.x1) - max(a.rect.x0, b.rect.x0)
                ov_y = min(a.rect.y1, b.rect.y1) - max(a.rect.y0, b.rect.y0)
                if ov_x > 1e-4 and ov_y > 1e-4:
                    raise ValueError(f"{a.name} overlaps {b.name}")
        names = [r.name for r in regs if r.kind != "void"]
        if len(set(names)) != len(names):
            raise ValueError("duplicate region names")
        fault = hallway_conflict(self.by_kind("hallway"))
        if fault:
            raise ValueError(fault)
        for d in self.doors:
            room, hall = self.region(d.room).rect, self.region(d.hallway).rect
            iv = facing(room, d.side, hall, wall_thickness)
            if iv is None or d.interval_m[0] < iv[0] - eps or d.interval_m[1] > iv[1] + eps:
                raise ValueError(f"door of {d.room} does not open onto {d.hallway}")


def hallway_conflict(halls: list[Region]) -> str | None:
    """Why these hallway segments break the junction rule, or None.

    Two segments closer than :data:`hall_gap_m` must touch or both touch a third one (a
    junction), and no pair may be within 0.3 m of the rule's threshold either way, so
    the topology found from the point clouds is unambiguous.
    """
    touching = set()
    for i, a in enumerate(halls):
        for b in halls[i + 1:]:
            if any(facing(a.rect, side, b.rect, 0.0) for side in SIDES):
                touching |= {(a.name, b.name), (b.name, a.name)}
    for i, a in enumerate(halls):
        for b in halls[i + 1:]:
            g = a.rect.gap(b.rect)
            if g < hall_gap_m and (a.name, b.name) not in touching:
                if not any((a.name, c.name) in touching and (b.name, c.name) in touching for c in halls):
                    return f"hallways {a.name} and {b.name} are {g:.2f} m apart without a junction"
            if hall_gap_m - 0.3 < g < hall_gap_m + 0.3:
                return (f"hallways {a.name} and {b.name} are {g:.2f} m apart: too close to the "
                        f"{hall_gap_m} m junction rule to be unambiguous")
    return None
