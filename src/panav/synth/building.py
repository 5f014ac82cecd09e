"""Synthetic office buildings with the structure of S3DIS areas.

Layout: a lattice of corridors (``nx + 1`` vertical, ``ny + 1`` horizontal) with
``nx * ny`` blocks between them, so the hallway network has loops. Each block holds two
rows of rooms back to back; a room opens by a door onto the corridor in front of it
(rooms at a row's end sometimes onto the side corridor). Corridors are split into
hallway segments at the junctions, where they touch with no wall between.

Like S3DIS, each room's cloud covers its own floor, ceiling and the inner faces of its
walls (0.2 m thick), with holes at doors and junctions; a room's floor runs through
its door opening up to the hallway; furniture stands in rooms. Deterministic for a
seed.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..ingest.scene import CLASS_INDEX, Room, Scene

corridor_width = 2.0  # [m]
wall_thickness = 0.2  # [m]
door_width = 0.95  # [m]
door_height = 2.05  # [m] top of a door opening above the floor
door_leaf_height = 2.0  # [m]
corner_margin = 0.35  # [m] door keeps this far from a room's corners
noise_normal = 0.002  # [m] std of point noise across a surface


@dataclass(frozen=True)
class Preset:
    """Size of a synthetic building."""

    blocks_x: int
    blocks_y: int
    rooms_per_row: int
    description: str


PRESETS: dict[str, Preset] = {
    "small": Preset(1, 1, 3, "about 10 rooms: one ring corridor (tests)"),
    "area3": Preset(2, 1, 4, "about 25 rooms, like S3DIS Area_3"),
    "area4": Preset(2, 2, 4, "about 45 rooms, like S3DIS Area_4"),
    "area5a": Preset(3, 2, 4, "about 65 rooms, like S3DIS Area_5a"),
}


@dataclass
class SynthObject:
    """One annotated object: ``<cls>_<index>`` of a room (points float32 (N, 3) [m])."""

    cls: str
    points: np.ndarray
    colors: np.ndarray


@dataclass
class SynthRoom:
    name: str
    type: str
    rect: tuple[float, float, float, float]  # interior x0, x1, y0, y1 [m]
    objects: list[SynthObject] = field(default_factory=list)

    def to_room(self) -> Room:
        pts = np.concatenate([o.points for o in self.objects])
        cols = np.concatenate([o.colors for o in self.objects])
        labels = np.concatenate([np.full(len(o.points), CLASS_INDEX[o.cls], np.int8) for o in self.objects])
        return Room(self.name, self.type, pts, cols, labels)


@dataclass
class SynthBuilding:
    """A generated building: rooms with their annotated objects, and the ground truth."""

    area: str
    rooms: list[SynthRoom]
    truth: dict

    def scene(self) -> Scene:
        rooms = tuple(sorted((r.to_room() for r in self.rooms), key=lambda r: r.name))
        return Scene(self.area, rooms, source="synthetic")

    @property
    def n_points(self) -> int:
        return int(sum(len(o.points) for r in self.rooms for o in r.objects))


# ----------------------------------------------------------------------------- sampling


class _Sampler:
    """Vectorised surface sampling with jitter and colour noise."""

    def __init__(self, rng: np.random.Generator, spacing: float, z0: float):
        self.rng = rng
        self.s = spacing
        self.z0 = z0

    def _axis(self, a0: float, a1: float) -> np.ndarray:
        n = max(1, int(round((a1 - a0) / self.s)))
        return a0 + (np.arange(n) + 0.5) * (a1 - a0) / n

    def _jitter(self, v: np.ndarray, lo: float, hi: float) -> np.ndarray:
        return np.clip(v + self.rng.uniform(-0.3, 0.3, v.shape) * self.s, lo, hi)

    def colors(self, n: int, base, spread: float = 12.0) -> np.ndarray:
        c = np.asarray(base, np.float64) + self.rng.normal(0, spread, (n, 3))
        return np.clip(c, 0, 255).astype(np.uint8)

    def horizontal(self, x0, x1, y0, y1, h) -> np.ndarray:
        """Points on the horizontal rectangle [x0, x1] x [y0, y1] at height h [m]."""
        xs, ys = np.meshgrid(self._axis(x0, x1), self._axis(y0, y1), indexing="xy")
        xs = self._jitter(xs.ravel(), x0, x1)
        ys = self._jitter(ys.ravel(), y0, y1)
        zs = self.z0 + h + self.rng.normal(0, noise_normal, xs.shape)
        return np.column_stack([xs, ys, zs]).astype(np.float32)

    def vertical(self, p0, p1, h0, h1, holes=()) -> np.ndarray:
        """Points on the vertical rectangle over segment p0-p1 (x, y) [m] from h0 to h1 [m].

        ``holes``: (a0, a1, hmax) intervals along the segment (metres from p0) left open
        from the floor up to hmax.
        """
        p0 = np.asarray(p0, np.float64)
        p1 = np.asarray(p1, np.float64)
        length = float(np.linalg.norm(p1 - p0))
        if length <= 0 or h1 <= h0:
            return np.empty((0, 3), np.float32)
        a, z = np.meshgrid(self._axis(0.0, length), self._axis(h0, h1), indexing="xy")
        a = self._jitter(a.ravel(), 0.0, length)
        z = self._jitter(z.ravel(), h0, h1)
        keep = np.ones(a.shape, bool)
        for a0, a1, hmax in holes:
            keep &= ~((a >= a0) & (a <= a1) & (z < hmax))
        a, z = a[keep], z[keep]
        d = (p1 - p0) / length
        normal = np.array([-d[1], d[0]])
        off = self.rng.normal(0, noise_normal, a.shape)
        xy = p0[None, :] + a[:, None] * d[None, :] + off[:, None] * normal[None, :]
        return np.column_stack([xy, self.z0 + z]).astype(np.float32)

    def box(self, x0, x1, y0, y1, h0, h1, *, top=True) -> np.ndarray:
        """Points on the top and the four sides of an axis-aligned box [m]."""
        parts = [self.vertical((x0, y0), (x1, y0), h0, h1), self.vertical((x1, y0), (x1, y1), h0, h1),
                 self.vertical((x1, y1), (x0, y1), h0, h1), self.vertical((x0, y1), (x0, y0), h0, h1)]
        if top:
            parts.append(self.horizontal(x0, x1, y0, y1, h1))
        return np.concatenate(parts)


# ----------------------------------------------------------------------------- layout

_COLORS = {
    "floor": (150, 140, 125), "ceiling": (235, 235, 230), "wall": (200, 190, 170), "window": (120, 160, 200),
    "door": (140, 90, 50), "table": (170, 120, 70), "chair": (60, 60, 70), "sofa": (120, 40, 40),
    "bookcase": (110, 80, 50), "board": (245, 245, 245), "clutter": (90, 130, 90), "column": (185, 185, 185),
    "beam": (190, 190, 190),
}
_TYPE_FLOOR = {"hallway": (165, 160, 150), "WC": (210, 210, 215), "conferenceRoom": (120, 100, 90),
               "lobby": (180, 170, 150), "pantry": (200, 190, 160)}


def _room_types(n: int, rng: np.random.Generator) -> list[str]:
    """Room types for ``n`` non-hallway rooms: mostly offices, always some meeting rooms and WCs."""
    extra = ["conferenceRoom"] * max(1, n // 14) + ["WC"] * max(1 if n < 8 else 2, n // 16)
    extra += ["storage", "pantry", "copyRoom", "lounge", "lobby", "openspace"][: max(1, (n - len(extra)) // 5)]
    types = extra + ["office"] * (n - len(extra))
    rng.shuffle(types)
    # Every building gets at least two offices for the paper's office-to-X episodes.
    if types.count("office") < 2:
        for i, t in enumerate(types):
            if t not in ("office", "conferenceRoom", "WC") and types.count("office") < 2:
                types[i] = "office"
    return types[:n]


def _partition(total: float, n: int, rng: np.random.Generator, min_w: float = 3.0) -> np.ndarray:
    free = total - n * min_w
    return min_w + free * rng.dirichlet(np.full(n, 4.0))


def generate_building(preset: str | Preset = "small", *, seed: int = 0, spacing_m: float = 0.04,
                      area: str = "Area_1", furniture: bool = True) -> SynthBuilding:
    """Generate a synthetic building.

    Parameters
    ----------
    preset : str or Preset
        One of :data:`PRESETS` ('small', 'area3', 'area4', 'area5a').
    seed : int, keyword-only
        Random seed; the same seed gives the same building, point for point.
    spacing_m : float, keyword-only
        Point spacing on surfaces [m].
    area : str, keyword-only
        Area name (``Area_<x>``).
    furniture : bool, keyword-only
        Put furniture in the rooms.

    Returns
    -------
    SynthBuilding
        Rooms with their annotated objects, and ``truth`` (room types, footprints,
        the door/junction graph).
    """
    if isinstance(preset, str):
        if preset not in PRESETS:
            from ..errors import InputError

            raise InputError(f"unknown preset '{preset}'", hint=f"one of {', '.join(PRESETS)}")
        preset = PRESETS[preset]
    if not spacing_m > 0:
        from ..errors import InputError

        raise InputError(f"spacing must be > 0 m, got {spacing_m}")
    rng = np.random.default_rng(seed)
    nx, ny, per_row = preset.blocks_x, preset.blocks_y, preset.rooms_per_row
    wc, t = corridor_width, wall_thickness
    ceiling = float(rng.uniform(2.8, 3.2))  # [m]
    z0 = float(np.round(rng.uniform(-1.0, 2.0), 3))  # [m] floor height: not at 0
    ox, oy = float(np.round(rng.uniform(-30, 10), 2)), float(np.round(rng.uniform(-20, 20), 2))
    block_w = [float(rng.uniform(per_row * 3.6, per_row * 4.6)) for _ in range(nx)]
    depth = [(float(rng.uniform(4.0, 5.2)), float(rng.uniform(4.0, 5.2))) for _ in range(ny)]
    xs = [ox]
    for i in range(nx):
        xs.append(xs[-1] + wc + t + block_w[i] + t)
    ys = [oy]
    for j in range(ny):
        ys.append(ys[-1] + wc + t + depth[j][0] + t + depth[j][1] + t)
    smp = _Sampler(rng, spacing_m, z0)

    # -- rooms (interior rectangles) and their doors
    slots = []  # (i, j, row, k, rect)
    for j in range(ny):
        for i in range(nx):
            bx0 = xs[i] + wc + t
            for row in (0, 1):
                y0 = ys[j] + wc + t if row == 0 else ys[j] + wc + t + depth[j][0] + t
                y1 = y0 + depth[j][row]
                n = per_row - (1 if rng.random() < 0.3 else 0)
                widths = _partition(block_w[i] - (n - 1) * t, n, rng)
                x = bx0
                for k, w in enumerate(widths):
                    slots.append((i, j, row, k, n, (x, x + w, y0, y1)))
                    x += w + t
    types = _room_types(len(slots), rng)
    # meeting rooms take the widest slots
    order = np.argsort([-(s[5][1] - s[5][0]) for s in slots], kind="stable")
    n_conf = types.count("conferenceRoom")
    rest = [ty for ty in types if ty != "conferenceRoom"]
    types = [""] * len(slots)
    for idx in order[:n_conf]:
        types[idx] = "conferenceRoom"
    it = iter(rest)
    for idx in range(len(slots)):
        if not types[idx]:
            types[idx] = next(it)
    counters: dict[str, int] = {}
    perm = rng.permutation(len(slots))
    names = [""] * len(slots)
    for idx in perm:
        counters[types[idx]] = counters.get(types[idx], 0) + 1
        names[idx] = f"{types[idx]}_{counters[types[idx]]}"

    # -- hallway segments
    halls = []  # (name, rect, kind, key)
    for j in range(ny + 1):
        for k in range(nx):
            x1 = xs[k + 1] if k < nx - 1 else xs[nx] + wc
            halls.append(("h", j, k, (xs[k], x1, ys[j], ys[j] + wc)))
    for i in range(nx + 1):
        for j in range(ny):
            halls.append(("v", i, j, (xs[i], xs[i] + wc, ys[j] + wc, ys[j + 1])))
    hperm = rng.permutation(len(halls))
    hname = {}
    for n_, idx in enumerate(hperm):
        hname[halls[idx][:3]] = f"hallway_{n_ + 1}"

    def hall_of_h(j, x):  # horizontal segment of corridor j holding x
        k = min(int(np.searchsorted(xs, x, side="right")) - 1, nx - 1)
        return hname[("h", j, max(k, 0))]

    doors = []  # dict(room, hallway, side, interval)
    room_objs: dict[str, SynthRoom] = {}
    hall_holes: dict[tuple, list] = {}  # (kind, a, b, side) -> [(a0, a1, hmax) in world coord along axis]
    for (i, j, row, k, n, rect), ty, name in zip(slots, types, names):
        x0, x1, y0, y1 = rect
        side = "S" if row == 0 else "N"
        if k == 0 and rng.random() < 0.25:
            side = "W"
        elif k == n - 1 and rng.random() < 0.25:
            side = "E"
        n_doors = 2 if ty == "conferenceRoom" and (x1 - x0) > 2 * (door_width + 2 * corner_margin) + 0.5 else 1
        span = (x0, x1) if side in "NS" else (y0, y1)
        ints = []
        seg = (span[1] - span[0]) / n_doors
        for d in range(n_doors):
            lo = span[0] + d * seg + corner_margin
            hi = span[0] + (d + 1) * seg - corner_margin - door_width
            a0 = float(rng.uniform(lo, max(lo, hi)))
            ints.append((a0, a0 + door_width))
        for a0, a1 in ints:
            if side == "S":
                hall, key, yw = hall_of_h(j, a0), ("h", j, "N"), y0
            elif side == "N":
                hall, key, yw = hall_of_h(j + 1, a0), ("h", j + 1, "S"), y1
            elif side == "W":
                hall, key = hname[("v", i, j)], ("v", i, "E")
            else:
                hall, key = hname[("v", i + 1, j)], ("v", i + 1, "W")
            hall_holes.setdefault(key, []).append((a0, a1, door_height))
            if side in "NS":
                c = ((a0 + a1) / 2, y0 - t / 2 if side == "S" else y1 + t / 2)
            else:
                c = (x0 - t / 2 if side == "W" else x1 + t / 2, (a0 + a1) / 2)
            doors.append({"room": name, "hallway": hall, "side": side, "interval_m": [a0, a1],
                          "center_m": [round(c[0], 3), round(c[1], 3)], "width_m": door_width})
        room_objs[name] = SynthRoom(name, ty, rect)

    # -- point clouds of rooms
    tint_all = rng.normal(0, 10, (len(slots) + len(halls), 3))
    for idx, ((i, j, row, k, n, rect), name) in enumerate(zip(slots, names)):
        r = room_objs[name]
        x0, x1, y0, y1 = rect
        my_doors = [d for d in doors if d["room"] == name]
        base_floor = _TYPE_FLOOR.get(r.type, _COLORS["floor"])
        floor = [smp.horizontal(x0, x1, y0, y1, 0.0)]
        for d in my_doors:  # the floor runs through the door opening
            a0, a1 = d["interval_m"]
            if d["side"] == "S":
                floor.append(smp.horizontal(a0, a1, y0 - t, y0, 0.0))
            elif d["side"] == "N":
                floor.append(smp.horizontal(a0, a1, y1, y1 + t, 0.0))
            elif d["side"] == "W":
                floor.append(smp.horizontal(x0 - t, x0, a0, a1, 0.0))
            else:
                floor.append(smp.horizontal(x1, x1 + t, a0, a1, 0.0))
        fp = np.concatenate(floor)
        r.objects.append(SynthObject("floor", fp, smp.colors(len(fp), base_floor)))
        cp = smp.horizontal(x0, x1, y0, y1, ceiling)
        r.objects.append(SynthObject("ceiling", cp, smp.colors(len(cp), _COLORS["ceiling"], 5)))
        wall_col = np.asarray(_COLORS["wall"]) + tint_all[idx]
        sides = {"S": ((x0, y0), (x1, y0), x0), "E": ((x1, y0), (x1, y1), y0),
                 "N": ((x1, y1), (x0, y1), None), "W": ((x0, y1), (x0, y0), None)}
        for s, (p0, p1, _) in sides.items():
            holes = []
            for d in my_doors:
                if d["side"] != s:
                    continue
                a0, a1 = d["interval_m"]
                if s == "S":
                    holes.append((a0 - x0, a1 - x0, door_height))
                elif s == "E":
                    holes.append((a0 - y0, a1 - y0, door_height))
                elif s == "N":
                    holes.append((x1 - a1, x1 - a0, door_height))
                else:
                    holes.append((y1 - a1, y1 - a0, door_height))
            wp = smp.vertical(p0, p1, 0.0, ceiling, holes)
            r.objects.append(SynthObject("wall", wp, smp.colors(len(wp), wall_col)))
        for d in my_doors:  # an open door leaf, swung into the room along the hinge side
            a0, a1 = d["interval_m"]
            if d["side"] == "S":
                p0, p1 = (a0, y0 + 0.02), (a0, y0 + 0.02 + door_width)
            elif d["side"] == "N":
                p0, p1 = (a1, y1 - 0.02), (a1, y1 - 0.02 - door_width)
            elif d["side"] == "W":
                p0, p1 = (x0 + 0.02, a0), (x0 + 0.02 + door_width, a0)
            else:
                p0, p1 = (x1 - 0.02, a1), (x1 - 0.02 - door_width, a1)
            lp = smp.vertical(p0, p1, 0.0, door_leaf_height)
            r.objects.append(SynthObject("door", lp, smp.colors(len(lp), _COLORS["door"])))
        if furniture:
            _furnish(r, my_doors, smp, rng)

    # -- point clouds of hallways
    for hidx, (kind, a, b, rect) in enumerate(halls):
        name = hname[(kind, a, b)]
        r = SynthRoom(name, "hallway", rect)
        x0, x1, y0, y1 = rect
        fp = smp.horizontal(x0, x1, y0, y1, 0.0)
        r.objects.append(SynthObject("floor", fp, smp.colors(len(fp), _TYPE_FLOOR["hallway"])))
        cp = smp.horizontal(x0, x1, y0, y1, ceiling)
        r.objects.append(SynthObject("ceiling", cp, smp.colors(len(cp), _COLORS["ceiling"], 5)))
        wall_col = np.asarray(_COLORS["wall"]) + tint_all[len(slots) + hidx]
        walls = []  # (p0, p1, holes along from p0, outer)
        if kind == "h":
            j = a
            openings_n = [(xs[i], xs[i] + wc, ceiling + 1) for i in range(nx + 1) if j < ny]
            openings_s = [(xs[i], xs[i] + wc, ceiling + 1) for i in range(nx + 1) if j > 0]
            for side, yw, opens in (("S", y0, openings_s), ("N", y1, openings_n)):
                holes = [(o0, o1, hm) for o0, o1, hm in opens] + hall_holes.get(("h", j, side), [])
                local = [(h0 - x0, h1 - x0, hm) for h0, h1, hm in holes if h1 > x0 and h0 < x1]
                outer = (side == "S" and j == 0) or (side == "N" and j == ny)
                walls.append(((x0, yw), (x1, yw), local, outer))
            if abs(x0 - xs[0]) < 1e-9:
                walls.append(((x0, y1), (x0, y0), [], True))
            if abs(x1 - (xs[nx] + wc)) < 1e-9:
                walls.append(((x1, y0), (x1, y1), [], True))
        else:
            i = a
            for side, xw in (("W", x0), ("E", x1)):
                holes = hall_holes.get(("v", i, side), [])
                local = [(h0 - y0, h1 - y0, hm) for h0, h1, hm in holes if h1 > y0 and h0 < y1]
                outer = (side == "W" and i == 0) or (side == "E" and i == nx)
                walls.append(((xw, y0), (xw, y1), local, outer))
        for p0, p1, local, outer in walls:
            wp = smp.vertical(p0, p1, 0.0, ceiling, local)
            cls = np.full(len(wp), "wall", dtype=object)
            if outer:  # windows in the outer walls
                length = float(np.hypot(p1[0] - p0[0], p1[1] - p0[1]))
                d = (np.asarray(p1) - np.asarray(p0)) / max(length, 1e-9)
                along = (wp[:, :2] - np.asarray(p0, np.float32)) @ d.astype(np.float32)
                h = wp[:, 2] - z0
                win = (np.mod(along, 4.0) > 1.2) & (np.mod(along, 4.0) < 2.8) & (h > 0.9) & (h < 2.2)
                cls[win] = "window"
            for c in ("wall", "window"):
                m = cls == c
                if m.any():
                    col = wall_col if c == "wall" else _COLORS["window"]
                    r.objects.append(SynthObject(c, wp[m], smp.colors(int(m.sum()), col)))
        if kind == "h" and furniture:  # a ceiling beam across the corridor, a column at some ends
            bx = float(rng.uniform(x0 + 1.0, max(x0 + 1.0, x1 - 1.0)))
            bp = smp.box(bx, bx + 0.3, y0, y1, ceiling - 0.35, ceiling - 0.01, top=False)
            r.objects.append(SynthObject("beam", bp, smp.colors(len(bp), _COLORS["beam"])))
        if kind == "v" and furniture and rng.random() < 0.5:
            cy = float(rng.uniform(y0 + 0.5, max(y0 + 0.5, y1 - 1.0)))
            cp = smp.box(x0, x0 + 0.3, cy, cy + 0.3, 0.0, ceiling, top=False)
            r.objects.append(SynthObject("column", cp, smp.colors(len(cp), _COLORS["column"])))
        room_objs[name] = r

    # -- ground truth
    edges = set()
    for d in doors:
        edges.add(tuple(sorted((d["room"], d["hallway"]))))
    junctions = []
    for j in range(ny + 1):
        for i in range(nx + 1):
            inc = set()
            if i >= 1:
                inc.add(hname[("h", j, i - 1)])
            inc.add(hname[("h", j, min(i, nx - 1))])
            if j >= 1:
                inc.add(hname[("v", i, j - 1)])
            if j < ny:
                inc.add(hname[("v", i, j)])
            inc = sorted(inc)
            for p in range(len(inc)):
                for q in range(p + 1, len(inc)):
                    edges.add((inc[p], inc[q]))
            junctions.append({"center_m": [round(xs[i] + wc / 2, 3), round(ys[j] + wc / 2, 3)], "hallways": inc})
    rooms_sorted = sorted(room_objs.values(), key=lambda r: r.name)
    truth = {
        "area": area, "preset": next((k for k, v in PRESETS.items() if v == preset), "custom"), "seed": seed,
        "spacing_m": spacing_m, "floor_z": z0, "ceiling_height_m": round(ceiling, 3),
        "wall_thickness_m": t, "corridor_width_m": wc,
        "rooms": [{"name": r.name, "type": r.type,
                   "footprint_m": [[round(r.rect[0], 3), round(r.rect[2], 3)], [round(r.rect[1], 3), round(r.rect[2], 3)],
                                   [round(r.rect[1], 3), round(r.rect[3], 3)], [round(r.rect[0], 3), round(r.rect[3], 3)]]}
                  for r in rooms_sorted],
        "edges": [list(e) for e in sorted(edges)],
        "doors": doors,
        "junctions": junctions,
    }
    return SynthBuilding(area, rooms_sorted, truth)


def _furnish(r: SynthRoom, doors: list[dict], smp: _Sampler, rng: np.random.Generator) -> None:
    """Put furniture in a room, clear of its doors and walls."""
    x0, x1, y0, y1 = r.rect
    placed: list[tuple[float, float, float, float]] = []
    door_pts = [np.asarray(d["center_m"]) for d in doors]

    def place(w, d, *, margin=0.3, clear=1.3):
        for _ in range(30):
            if x1 - x0 - 2 * margin < w or y1 - y0 - 2 * margin < d:
                return None
            bx = float(rng.uniform(x0 + margin, x1 - margin - w))
            by = float(rng.uniform(y0 + margin, y1 - margin - d))
            box = (bx, bx + w, by, by + d)
            c = np.array([(box[0] + box[1]) / 2, (box[2] + box[3]) / 2])
            if any(np.linalg.norm(c - p) < clear + max(w, d) / 2 for p in door_pts):
                continue
            if any(not (box[1] < b[0] - 0.2 or box[0] > b[1] + 0.2 or box[3] < b[2] - 0.2 or box[2] > b[3] + 0.2)
                   for b in placed):
                continue
            placed.append(box)
            return box
        return None

    def add(cls, pts):
        r.objects.append(SynthObject(cls, pts, smp.colors(len(pts), _COLORS[cls])))

    def table(w, d):
        b = place(w, d)
        if b:
            add("table", smp.box(*b, 0.70, 0.75))

    def chair():
        b = place(0.5, 0.5)
        if b:
            add("chair", np.concatenate([smp.box(*b, 0.0, 0.45), smp.vertical((b[0], b[3]), (b[1], b[3]), 0.45, 0.9)]))

    def bookcase():
        b = place(0.9, 0.35, margin=0.02)
        if b:
            add("bookcase", smp.box(*b, 0.0, 1.9))

    def clutter(hmax=0.8):
        b = place(float(rng.uniform(0.3, 0.7)), float(rng.uniform(0.3, 0.7)), margin=0.05)
        if b:
            add("clutter", smp.box(*b, 0.0, float(rng.uniform(0.3, hmax))))

    ty = r.type
    if ty == "office":
        for _ in range(int(rng.integers(1, 3))):
            table(1.4, 0.7)
            chair()
        bookcase()
        clutter()
    elif ty == "conferenceRoom":
        table(min(2.6, x1 - x0 - 1.8), 1.1)
        for _ in range(6):
            chair()
        # a whiteboard on the north wall
        bx = (x0 + x1) / 2 - 0.9
        add("board", smp.vertical((bx, y1 - 0.02), (bx + 1.8, y1 - 0.02), 1.0, 2.0))
    elif ty in ("lounge", "lobby", "openspace"):
        b = place(2.0, 0.8)
        if b:
            add("sofa", np.concatenate([smp.box(*b, 0.0, 0.45), smp.vertical((b[0], b[3]), (b[1], b[3]), 0.45, 0.85)]))
        table(1.0, 0.6)
        chair()
    elif ty in ("storage", "copyRoom", "pantry"):
        bookcase()
        bookcase()
        clutter(1.2)
    elif ty == "WC":
        clutter(0.9)
        clutter(0.9)
