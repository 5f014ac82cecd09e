"""Surface sampling: the point cloud of every room and hallway of a layout, S3DIS style.

Like S3DIS, each region's cloud covers its own floor, ceiling and the inner faces of its
walls, with holes at doors and where hallway segments meet; a room's floor runs
through its door opening up to the hallway; furniture stands in rooms; walls on the
building's exterior carry windows. Vectorised; deterministic for a seeded generator.
"""
from __future__ import annotations

import numpy as np

from .layout import SIDES, Layout, Rect, Region, door_width, wall_thickness

door_height = 2.05  # [m] top of a door opening above the floor
door_leaf_height = 2.0  # [m]
noise_normal = 0.002  # [m] std of point noise across a surface
window_period = 4.0  # [m] along an exterior wall
window_band = (1.2, 2.8)  # [m] of each period that is glass
window_sill, window_head = 0.9, 2.2  # [m] above the floor

COLORS = {
    "floor": (150, 140, 125), "ceiling": (235, 235, 230), "wall": (200, 190, 170), "window": (120, 160, 200),
    "door": (140, 90, 50), "table": (170, 120, 70), "chair": (60, 60, 70), "sofa": (120, 40, 40),
    "bookcase": (110, 80, 50), "board": (245, 245, 245), "clutter": (90, 130, 90), "column": (185, 185, 185),
    "beam": (190, 190, 190),
}
TYPE_FLOOR = {"hallway": (165, 160, 150), "WC": (210, 210, 215), "conferenceRoom": (120, 100, 90),
              "lobby": (180, 170, 150), "pantry": (200, 190, 160)}


class Sampler:
    """Vectorised surface sampling with jitter and colour noise (``z0``: floor height [m])."""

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
        from the floor up to hmax [m].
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


def wall_segment(rect: Rect, side: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """End points (low end first along the side's axis) of a wall side [m]."""
    s = SIDES[side]
    c = rect.line(side)
    lo, hi = rect.span(s.axis)
    return ((lo, c), (hi, c)) if s.axis == 0 else ((c, lo), (c, hi))


def door_strip(rect: Rect, side: str, a0: float, a1: float) -> tuple[float, float, float, float]:
    """The floor rectangle (x0, x1, y0, y1) [m] through a door's wall opening."""
    s = SIDES[side]
    c = rect.line(side)
    c2 = c + (s.normal[0] + s.normal[1]) * wall_thickness
    lo, hi = min(c, c2), max(c, c2)
    return (a0, a1, lo, hi) if s.axis == 0 else (lo, hi, a0, a1)


def sample_region(region: Region, layout: Layout, smp: Sampler, ceiling: float, tint: np.ndarray,
                  rng: np.random.Generator, *, furniture: bool = True) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The annotated objects (class, points float32 (N, 3) [m], colours uint8 (N, 3)) of one region."""
    objs: list[tuple[str, np.ndarray, np.ndarray]] = []

    def add(cls, pts, base=None, spread=12.0):
        if len(pts):
            objs.append((cls, pts, smp.colors(len(pts), COLORS[cls] if base is None else base, spread)))

    r = region.rect
    holes = layout.openings(region)
    floor = [smp.horizontal(r.x0, r.x1, r.y0, r.y1, 0.0)]
    if region.kind == "room":
        for side, hs in holes.items():
            floor += [smp.horizontal(*door_strip(r, side, a0, a1), 0.0) for a0, a1, kind in hs if kind == "door"]
    add("floor", np.concatenate(floor), TYPE_FLOOR.get(region.type, COLORS["floor"]))
    add("ceiling", smp.horizontal(r.x0, r.x1, r.y0, r.y1, ceiling), spread=5)
    wall_col = np.asarray(COLORS["wall"]) + tint
    for side, hs in holes.items():
        p0, p1 = wall_segment(r, side)
        lo = r.span(SIDES[side].axis)[0]
        local = [(a0 - lo, a1 - lo, door_height if kind == "door" else ceiling + 1.0) for a0, a1, kind in hs]
        wp = smp.vertical(p0, p1, 0.0, ceiling, local)
        if not len(wp):
            continue
        n = np.asarray(SIDES[side].normal, np.float64)
        outside = ~layout.inside(wp[:, :2].astype(np.float64) + n * (wall_thickness + 0.1))
        along = wp[:, SIDES[side].axis] - lo
        h = wp[:, 2] - smp.z0
        per = np.mod(along, window_period)
        win = outside & (per > window_band[0]) & (per < window_band[1]) & (h > window_sill) & (h < window_head)
        add("wall", wp[~win], wall_col)
        add("window", wp[win])
    if region.kind == "room":
        for side, hs in holes.items():  # an open door leaf, swung into the room along the hinge side
            s = SIDES[side]
            inward = -np.asarray(s.normal, np.float64)
            for a0, _, kind in hs:
                if kind != "door":
                    continue
                base = np.array([a0, r.line(side)] if s.axis == 0 else [r.line(side), a0]) + inward * 0.02
                add("door", smp.vertical(base, base + inward * door_width, 0.0, door_leaf_height))
        if furniture:
            doors = [np.asarray(d.center_m(r)) for d in layout.doors if d.room == region.name]
            for cls, pts in furnish(r, region.type, doors, smp, rng):
                add(cls, pts)
    elif furniture:  # a ceiling beam across a corridor, a column at some ends
        axis = 0 if r.width >= r.height else 1
        lo, hi = r.span(axis)
        b = float(rng.uniform(lo + 1.0, max(lo + 1.0, hi - 1.0)))
        box = (b, b + 0.3, r.y0, r.y1) if axis == 0 else (r.x0, r.x1, b, b + 0.3)
        add("beam", smp.box(*box, ceiling - 0.35, ceiling - 0.01, top=False))
        if rng.random() < 0.3:
            c = float(rng.uniform(lo + 0.5, max(lo + 0.5, hi - 1.0)))
            box = (c, c + 0.3, r.y0, r.y0 + 0.3) if axis == 0 else (r.x0, r.x0 + 0.3, c, c + 0.3)
            add("column", smp.box(*box, 0.0, ceiling, top=False))
    return objs


def furnish(r: Rect, ty: str, door_pts: list[np.ndarray], smp: Sampler,
            rng: np.random.Generator) -> list[tuple[str, np.ndarray]]:
    """Furniture of a room of type ``ty``, clear of its doors and walls: (class, points) pairs."""
    x0, x1, y0, y1 = r.x0, r.x1, r.y0, r.y1
    placed: list[tuple[float, float, float, float]] = []
    out: list[tuple[str, np.ndarray]] = []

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

    def table(w, d):
        b = place(w, d)
        if b:
            out.append(("table", smp.box(*b, 0.70, 0.75)))

    def chair():
        b = place(0.5, 0.5)
        if b:
            out.append(("chair", np.concatenate([smp.box(*b, 0.0, 0.45),
                                                 smp.vertical((b[0], b[3]), (b[1], b[3]), 0.45, 0.9)])))

    def bookcase():
        b = place(0.9, 0.35, margin=0.02)
        if b:
            out.append(("bookcase", smp.box(*b, 0.0, 1.9)))

    def clutter(hmax=0.8):
        b = place(float(rng.uniform(0.3, 0.7)), float(rng.uniform(0.3, 0.7)), margin=0.05)
        if b:
            out.append(("clutter", smp.box(*b, 0.0, float(rng.uniform(0.3, hmax)))))

    if ty == "office":
        for _ in range(int(rng.integers(1, 3))):
            table(1.4, 0.7)
            chair()
        bookcase()
        clutter()
    elif ty in ("conferenceRoom", "auditorium"):
        table(min(2.6, x1 - x0 - 1.8), 1.1)
        for _ in range(6):
            chair()
        bx = (x0 + x1) / 2 - 0.9  # a whiteboard on the north wall
        out.append(("board", smp.vertical((bx, y1 - 0.02), (bx + 1.8, y1 - 0.02), 1.0, 2.0)))
    elif ty in ("lounge", "lobby", "openspace"):
        b = place(2.0, 0.8)
        if b:
            out.append(("sofa", np.concatenate([smp.box(*b, 0.0, 0.45),
                                                smp.vertical((b[0], b[3]), (b[1], b[3]), 0.45, 0.85)])))
        table(1.0, 0.6)
        chair()
    elif ty in ("storage", "copyRoom", "pantry"):
        bookcase()
        bookcase()
        clutter(1.2)
    elif ty == "WC":
        clutter(0.9)
        clutter(0.9)
    return out
