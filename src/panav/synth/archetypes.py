"""Floor-plan archetypes modelled on real office typologies.

Each archetype turns room counts by type (``{"office": 10, "WC": 2, ...}``) and a
hallway count into a :class:`~panav.synth.layout.Layout`. What is common to real
office floors holds in all of them: exterior walls carry windows, never doors; every
room has one door (conference rooms, open spaces and lobbies may have two), always
onto a hallway; corridors are split into hallway segments at junctions and corners,
and long ones once more, as S3DIS does; service rooms (WC, storage, copy room, pantry)
cluster in a back-of-house zone or a core. Seeds vary room sizes, door positions,
corridor widths (1.5-2.5 m) and which side of the building the service zone is on.

* ``double-loaded``: a main corridor with offices and meeting rooms on both sides; a
  back corridor along one facade, reached by a cross corridor at each end, whose doors
  belong only to service rooms (the rest of that zone is plant, shafts and stairs).
* ``core``: offices along the whole exterior; a central core with the service rooms
  (and lift/stair shafts); one ring corridor between them.
* ``wings``: S3DIS-like: two long corridors joined by several cross corridors (the
  wings' spines), rooms on both sides of every corridor, one block of service rooms,
  lobbies at junctions with two doors.
* ``ring``: panav 0.1's layout: a lattice of corridors running along the facades with
  blocks of rooms between them (the low-choice case: every corridor is lined by offices).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .layout import (SIDES, Door, Layout, Rect, Region, corner_margin, door_width, facing, hallway_conflict,
                     wall_thickness)

t = wall_thickness
corridor_width_range = (1.5, 2.5)  # [m]
room_depth_range = (4.2, 5.4)  # [m] offices
service_depth_range = (3.8, 4.6)  # [m] service rooms in a back-of-house strip or a core
min_segment_m = 4.0  # [m] a hallway is split only into pieces at least this long
two_door_min_m = 2 * (door_width + 2 * corner_margin) + 0.5  # [m] a room this wide may get a second door

SERVICE_TYPES = ("WC", "storage", "copyRoom", "pantry")
#: width of a room of each type, as a multiple of a typical office (3.6 m)
WIDTH_FACTOR = {"office": 1.0, "conferenceRoom": 1.8, "lounge": 1.5, "lobby": 1.5, "openspace": 2.6,
                "auditorium": 3.0, "pantry": 0.9, "WC": 0.9, "storage": 0.7, "copyRoom": 0.8}
office_width_m = 3.6  # [m]
TWO_DOORS = ("conferenceRoom", "openspace", "lobby", "auditorium")


def _wc(rng) -> float:
    return float(rng.uniform(*corridor_width_range))


def _widths(types, rng) -> np.ndarray:
    """Desired widths [m] of rooms of these types (seeded variation of +-15 %)."""
    return np.array([office_width_m * WIDTH_FACTOR.get(ty, 1.0) * float(rng.uniform(0.85, 1.15)) for ty in types])


def _row(lo, hi, c0, c1, axis, types, sides, rng) -> list[Region]:
    """Rooms of ``types`` filling [lo, hi] along ``axis`` and [c0, c1] across it, ``t`` apart.

    ``sides``: door sides of every room, or a callable (index, n) -> sides.
    """
    if not types:
        return []
    w = _widths(types, rng)
    w *= (hi - lo - (len(types) - 1) * t) / w.sum()
    out, a = [], lo
    for k, (ty, wk) in enumerate(zip(types, w)):
        rect = Rect(a, a + wk, c0, c1) if axis == 0 else Rect(c0, c1, a, a + wk)
        ds = sides(k, len(types)) if callable(sides) else tuple(sides)
        out.append(Region("", ty, rect, ds, 2 if ty in TWO_DOORS else 1))
        a += wk + t
    return out


def _strip(lo, hi, c0, c1, axis, types, sides, rng) -> list[Region]:
    """Service rooms along [lo, hi] at their natural widths, the rest of the strip voids (plant, shafts)."""
    if not types:
        return [Region("", "void", Rect(lo, hi, c0, c1) if axis == 0 else Rect(c0, c1, lo, hi))]
    types = list(types)
    rng.shuffle(types)
    w = _widths(types, rng)
    room_len = w.sum() + (len(types) - 1) * t
    if room_len > hi - lo:
        return _row(lo, hi, c0, c1, axis, types, sides, rng)
    spare = hi - lo - room_len
    gaps = spare * rng.dirichlet(np.full(len(types) + 1, 1.0))
    small = gaps < 1.0 + 2 * t  # too thin for a void: give it to the neighbouring room
    w[0] += gaps[0] if small[0] else 0.0
    w[-1] += gaps[-1] if small[-1] else 0.0
    for k in range(1, len(types)):
        if small[k]:
            w[k - 1] += gaps[k] / 2
            w[k] += gaps[k] / 2
    out, a = [], lo
    for k, (ty, wk) in enumerate(zip(types, w)):
        if not small[k]:
            g = gaps[k]
            out.append(Region("", "void", Rect(a, a + g - t, c0, c1) if axis == 0 else Rect(c0, c1, a, a + g - t)))
            a += g
        rect = Rect(a, a + wk, c0, c1) if axis == 0 else Rect(c0, c1, a, a + wk)
        out.append(Region("", ty, rect, tuple(sides), 1))
        a += wk + t
    if not small[-1]:
        out.append(Region("", "void", Rect(a, hi, c0, c1) if axis == 0 else Rect(c0, c1, a, hi)))
    return out


def _split(counts: dict[str, int]) -> tuple[list[str], list[str]]:
    """(front-of-house types, service types), each a flat list."""
    front, service = [], []
    for ty, n in counts.items():
        if ty == "hallway":
            continue
        (service if ty in SERVICE_TYPES else front).extend([ty] * int(n))
    return front, service


# ----------------------------------------------------------------------------- archetypes


def double_loaded(counts: dict[str, int], rng: np.random.Generator) -> list[Region]:
    """Main corridor (offices both sides) and a back corridor behind a service strip."""
    front, service = _split(counts)
    rng.shuffle(front)
    w_main, w_back, w_x = _wc(rng), _wc(rng), _wc(rng)
    d_n, d_s = (float(rng.uniform(*room_depth_range)) for _ in range(2))
    d_v = float(rng.uniform(*service_depth_range))
    n_north = (len(front) + 1) // 2
    north, south = front[:n_north], front[n_north:]
    # y from the back facade: back corridor, service strip, south offices, main corridor, north offices
    y_back1 = w_back
    y_v0, y_v1 = y_back1 + t, y_back1 + t + d_v
    y_s0, y_s1 = y_v1 + t, y_v1 + t + d_s
    y_m0, y_m1 = y_s1 + t, y_s1 + t + w_main
    y_n0, y_n1 = y_m1 + t, y_m1 + t + d_n
    len_n = _widths(north, rng).sum() + (len(north) - 1) * t
    len_s = _widths(south, rng).sum() + (len(south) - 1) * t + 2 * (w_x + t)
    length = max(len_n, len_s, _widths(service, rng).sum() + 2 * (w_x + t) + 2.0)
    x_in0, x_in1 = w_x + t, length - w_x - t
    regions = [Region("", "hallway", Rect(0.0, length, y_m0, y_m1)),  # main corridor
               Region("", "hallway", Rect(0.0, length, 0.0, y_back1)),  # back corridor
               Region("", "hallway", Rect(0.0, w_x, y_back1, y_m0)),  # cross corridors at both ends
               Region("", "hallway", Rect(length - w_x, length, y_back1, y_m0))]
    regions += _row(0.0, length, y_n0, y_n1, 0, north, ("S",), rng)
    regions += _row(x_in0, x_in1, y_s0, y_s1, 0, south, ("N",), rng)
    regions += _strip(x_in0, x_in1, y_v0, y_v1, 0, service, ("S",), rng)
    return regions


def core(counts: dict[str, int], rng: np.random.Generator) -> list[Region]:
    """Offices along the exterior, a service core in the middle, a ring corridor between."""
    front, service = _split(counts)
    rng.shuffle(front)
    w = _wc(rng)
    d = float(rng.uniform(*room_depth_range))
    d_c = float(rng.uniform(*service_depth_range))
    total = _widths(front, rng).sum() + len(front) * t
    aspect = float(rng.uniform(1.0, 1.6))
    # perimeter rows: 2 * (lx + ly) ~ total, lx = aspect * ly; the core must hold two service strips
    ly = max(total / (2 * (1 + aspect)), 2 * d_c + 2 * w + 4 * t + 4.0)
    lx = max(total / 2 - ly, ly)
    n_x = int(round(len(front) * lx / (2 * (lx + ly))))
    n_y = (len(front) - 2 * n_x) // 2
    n_x = (len(front) - 2 * n_y) // 2
    rows = [front[:n_x], front[n_x:2 * n_x], front[2 * n_x:2 * n_x + n_y], front[2 * n_x + n_y:]]
    # the ring's outer boundary [0, lx] x [0, ly]; inner boundary inset by w
    regions = [Region("", "hallway", Rect(0.0, lx, ly - w, ly)), Region("", "hallway", Rect(0.0, lx, 0.0, w)),
               Region("", "hallway", Rect(0.0, w, w, ly - w)), Region("", "hallway", Rect(lx - w, lx, w, ly - w))]
    regions += _row(0.0, lx, ly + t, ly + t + d, 0, rows[0], ("S",), rng)  # north facade
    regions += _row(0.0, lx, -t - d, -t, 0, rows[1], ("N",), rng)  # south facade
    regions += _row(0.0, ly, -t - d, -t, 1, rows[2], ("E",), rng)  # west facade
    regions += _row(0.0, ly, lx + t, lx + t + d, 1, rows[3], ("W",), rng)  # east facade
    for cx, cy in ((-t - d, ly + t), (lx + t, ly + t), (-t - d, -t - d), (lx + t, -t - d)):  # corner stairs
        regions.append(Region("", "void", Rect(cx, cx + d, cy, cy + d)))
    cx0, cx1, cy0, cy1 = w + t, lx - w - t, w + t, ly - w - t
    half = (len(service) + 1) // 2
    regions += _strip(cx0, cx1, cy1 - d_c, cy1, 0, service[:half], ("N",), rng)
    regions += _strip(cx0, cx1, cy0, cy0 + d_c, 0, service[half:], ("S",), rng)
    if cy1 - d_c - t > cy0 + d_c + t:
        regions.append(Region("", "void", Rect(cx0, cx1, cy0 + d_c + t, cy1 - d_c - t)))  # lifts and shafts
    return regions


def wings(counts: dict[str, int], rng: np.random.Generator) -> list[Region]:
    """Two long corridors joined by cross corridors; rooms on both sides of every corridor."""
    front, service = _split(counts)
    rng.shuffle(front)
    lobbies = [ty for ty in front if ty == "lobby"]
    front = [ty for ty in front if ty != "lobby"]
    n = len(front) + len(lobbies) + len(service)
    nx = 2 if n <= 20 else 3 if n <= 45 else 4
    per = 2 if n <= 45 else 3  # rooms per block row
    core_block = int(rng.integers(nx))
    w_s, w_n = _wc(rng), _wc(rng)  # the two long corridors
    w_x = [_wc(rng) for _ in range(nx + 1)]  # cross corridors
    d_in = [float(rng.uniform(*room_depth_range)) for _ in range(2)]
    d_out = [float(rng.uniform(*room_depth_range)) for _ in range(2)]
    blocks: list[list[list[str]]] = []
    for i in range(nx):
        if i == core_block:
            half = (len(service) + 1) // 2
            blocks.append([service[:half], service[half:]])
        else:
            blocks.append([[front.pop() for _ in range(min(per, len(front)))] for _ in range(2)])
    office_rows = [row for i, b in enumerate(blocks) if i != core_block for row in b]
    for k, lob in enumerate(lobbies):  # lobbies at junctions: the first room of a block row
        (office_rows[k % len(office_rows)] if office_rows else front).insert(0, lob)
    outer = [front[::2], front[1::2]]
    block_w = [max(4.0, max(_widths(r, rng).sum() + (len(r) - 1) * t for r in b) if any(b) else 0.0) for b in blocks]
    span_blocks = sum(block_w) + sum(w_x) + 2 * t * nx
    span_outer = max(_widths(r, rng).sum() + (len(r) - 1) * t for r in outer) if any(outer) else 0.0
    if span_outer > span_blocks:
        block_w = [b + (span_outer - span_blocks) / nx for b in block_w]
    xs = [0.0]
    for i in range(nx):
        xs.append(xs[-1] + w_x[i] + t + block_w[i] + t)
    length = xs[-1] + w_x[-1]
    y_s1 = w_s
    y_r0 = y_s1 + t
    y_mid = y_r0 + d_in[0]
    y_n0 = y_mid + t + d_in[1] + t
    y_n1 = y_n0 + w_n
    regions = [Region("", "hallway", Rect(0.0, length, 0.0, y_s1)), Region("", "hallway", Rect(0.0, length, y_n0, y_n1))]
    regions += [Region("", "hallway", Rect(xs[i], xs[i] + w_x[i], y_s1, y_n0)) for i in range(nx + 1)]
    for i, (south_row, north_row) in enumerate(blocks):
        bx0, bx1 = xs[i] + w_x[i] + t, xs[i + 1] - t
        fill = _strip if i == core_block else _row

        def sides(main):
            return lambda k, m: (main, "W") if k == 0 else (main, "E") if k == m - 1 and m > 1 else (main,)

        regions += fill(bx0, bx1, y_r0, y_mid, 0, south_row, sides("S") if fill is _row else ("S",), rng)
        regions += fill(bx0, bx1, y_mid + t, y_n0 - t, 0, north_row, sides("N") if fill is _row else ("N",), rng)
    regions += _row(0.0, length, -t - d_out[0], -t, 0, outer[0], ("N",), rng)
    regions += _row(0.0, length, y_n1 + t, y_n1 + t + d_out[1], 0, outer[1], ("S",), rng)
    return regions


def ring(counts: dict[str, int], rng: np.random.Generator) -> list[Region]:
    """Corridors along the facades and between blocks of rooms back to back (the speed benchmarks' floor)."""
    front, service = _split(counts)
    types = front + service
    rng.shuffle(types)
    n = len(types)
    per = 3 if n <= 8 else 4
    n_blocks = max(1, int(np.ceil(n / (2 * per))))
    ny = 1 if n_blocks <= 3 else 2
    nx = int(np.ceil(n_blocks / ny))
    rows = [[] for _ in range(2 * nx * ny)]
    for k, ty in enumerate(types):
        rows[k % len(rows)].append(ty)
    wc = _wc(rng)
    row_len = [_widths(r, rng).sum() + (len(r) - 1) * t for r in rows]
    block_w = [max(max(row_len[2 * (j * nx + i) + r] for j in range(ny) for r in (0, 1)), per * 3.2)
               for i in range(nx)]
    depth = [(float(rng.uniform(*room_depth_range)), float(rng.uniform(*room_depth_range))) for _ in range(ny)]
    xs = [0.0]
    for i in range(nx):
        xs.append(xs[-1] + wc + t + block_w[i] + t)
    ys = [0.0]
    for j in range(ny):
        ys.append(ys[-1] + wc + t + depth[j][0] + t + depth[j][1] + t)
    regions = []
    for j in range(ny + 1):
        for k in range(nx):
            x1 = xs[k + 1] if k < nx - 1 else xs[nx] + wc
            regions.append(Region("", "hallway", Rect(xs[k], x1, ys[j], ys[j] + wc)))
    for i in range(nx + 1):
        for j in range(ny):
            regions.append(Region("", "hallway", Rect(xs[i], xs[i] + wc, ys[j] + wc, ys[j + 1])))
    for j in range(ny):
        for i in range(nx):
            bx0, bx1 = xs[i] + wc + t, xs[i + 1] - t
            for r in (0, 1):
                y0 = ys[j] + wc + t if r == 0 else ys[j] + wc + t + depth[j][0] + t
                main = "S" if r == 0 else "N"
                ends = [("W" if rng.random() < 0.25 else None), ("E" if rng.random() < 0.25 else None)]

                def sides(k, m, main=main, ends=ends):
                    if k == 0 and ends[0]:
                        return (ends[0], main)
                    if k == m - 1 and ends[1]:
                        return (ends[1], main)
                    return (main,)

                regions += _row(bx0, bx1, y0, y0 + depth[j][r], 0, rows[2 * (j * nx + i) + r], sides, rng)
    return regions


ARCHETYPES = {
    "double-loaded": double_loaded,
    "core": core,
    "wings": wings,
    "ring": ring,
}
ARCHETYPE_HELP = {
    "double-loaded": "main corridor lined by offices, back corridor reached at both ends past service rooms only",
    "core": "offices along the facades, service core in the middle, one ring corridor",
    "wings": "S3DIS-like: two long corridors joined by cross corridors, a service block, lobbies at junctions",
    "ring": "corridors along the facades, blocks of rooms between them (low choice: offices line every corridor)",
}


# ----------------------------------------------------------------------------- common steps


def _cut_positions(layout: Layout, hall: Region) -> list[float]:
    """Where ``hall`` may be cut across [m]: every 0.25 m, clear of its doors by :data:`corner_margin`."""
    r = hall.rect
    axis = 0 if r.width >= r.height else 1
    lo, hi = r.span(axis)
    cuts = np.arange(lo + min_segment_m, hi - min_segment_m + 1e-9, 0.25)
    for d in layout.doors:
        if d.hallway == hall.name and SIDES[d.side].axis == axis:
            cuts = cuts[(cuts < d.interval_m[0] - corner_margin) | (cuts > d.interval_m[1] + corner_margin)]
    return cuts.tolist()


def _opens_onto(layout: Layout, d: Door, rect: Rect) -> bool:
    iv = facing(layout.region(d.room).rect, d.side, rect, t)
    return iv is not None and iv[0] - 1e-6 <= d.interval_m[0] and d.interval_m[1] <= iv[1] + 1e-6


def split_hallways(layout: Layout, n: int, rng: np.random.Generator) -> Layout:
    """Split the longest hallway segments across their long axis until there are ``n``.

    As in S3DIS, a long corridor becomes several hallway segments. A cut keeps clear of
    doors (each door then opens onto the piece in front of it), leaves pieces of at least
    :data:`min_segment_m`, and keeps the junction rule unambiguous
    (:func:`~panav.synth.layout.hallway_conflict`). When no segment can be cut any more,
    fewer than ``n`` are returned.
    """
    blocked: set[str] = set()
    serial = 0
    while len(layout.by_kind("hallway")) < n:
        halls = sorted(((max(h.rect.width, h.rect.height), h.name) for h in layout.by_kind("hallway")
                        if h.name not in blocked), reverse=True)
        if not halls:
            break
        hall = layout.region(halls[0][1])
        r = hall.rect
        axis = 0 if r.width >= r.height else 1
        lo, hi = r.span(axis)
        mid = (lo + hi) / 2
        done = False
        for cut in sorted(_cut_positions(layout, hall), key=lambda c: abs(c - mid) + float(rng.uniform(0, 1.5))):
            ra, rb = (Rect(lo, cut, r.y0, r.y1), Rect(cut, hi, r.y0, r.y1)) if axis == 0 else \
                (Rect(r.x0, r.x1, lo, cut), Rect(r.x0, r.x1, cut, hi))
            serial += 1
            a, b = replace(hall, rect=ra), replace(hall, rect=rb, name=f"{hall.name}.{serial}")
            halls_new = [h for h in layout.by_kind("hallway") if h.name != hall.name] + [a, b]
            if hallway_conflict(halls_new) is not None:
                continue
            regions = [x for r_ in layout.regions for x in ((a, b) if r_.name == hall.name else (r_,))]
            doors = tuple(replace(d, hallway=b.name) if d.hallway == hall.name and _opens_onto(layout, d, rb) else d
                          for d in layout.doors)
            layout, blocked, done = replace(layout, regions=tuple(regions), doors=doors), set(), True
            break
        if not done:
            blocked.add(hall.name)
    return layout


def name_regions(layout: Layout, rng: np.random.Generator) -> Layout:
    """S3DIS names ``<type>_<n>``, numbered in a seeded random order (doors renamed alike)."""
    counters: dict[str, int] = {}
    rename: dict[str, str] = {}
    regions = list(layout.regions)
    for k in rng.permutation(len(regions)):
        r = regions[k]
        if r.kind == "void":
            new = f"void_{k}"
        else:
            counters[r.type] = counters.get(r.type, 0) + 1
            new = f"{r.type}_{counters[r.type]}"
        rename[r.name] = new
        regions[k] = replace(r, name=new)
    doors = tuple(replace(d, room=rename[d.room], hallway=rename[d.hallway]) for d in layout.doors)
    return replace(layout, regions=tuple(regions), doors=doors)


def place_doors(layout: Layout, rng: np.random.Generator) -> Layout:
    """Give every room its door(s) on the first of its ``door_sides`` that faces a hallway.

    A door keeps :data:`corner_margin` from the room's corners and lies entirely in front
    of one hallway segment. A room marked for two doors gets one on each of its first two
    usable sides, or two on one side when it is wide enough.
    """
    halls = layout.by_kind("hallway")
    doors = []
    for room in layout.by_kind("room"):
        usable = []
        for side in room.door_sides:
            lo_r, hi_r = room.rect.span(SIDES[side].axis)
            spans = []
            for h in halls:
                iv = facing(room.rect, side, h.rect, t)
                if iv:
                    lo, hi = max(iv[0], lo_r + corner_margin), min(iv[1], hi_r - corner_margin)
                    if hi - lo >= door_width:
                        spans.append((hi - lo, lo, hi, h.name))
            if spans:
                usable.append((side, sorted(spans, reverse=True)))
        if not usable:
            raise ValueError(f"{room.name} faces no hallway on {room.door_sides}")
        want = room.doors
        picks = []  # (side, lo, hi, hallway)
        if want >= 2 and len(usable) >= 2:
            picks = [(usable[0][0], *usable[0][1][0][1:]), (usable[1][0], *usable[1][1][0][1:])]
        else:
            side, spans = usable[0]
            _, lo, hi, hall = spans[0]
            if want >= 2 and hi - lo >= two_door_min_m:
                mid = (lo + hi) / 2
                picks = [(side, lo, mid - corner_margin / 2, hall), (side, mid + corner_margin / 2, hi, hall)]
            else:
                picks = [(side, lo, hi, hall)]
        for side, lo, hi, hall in picks:
            a0 = float(rng.uniform(lo, hi - door_width))
            doors.append(Door(room.name, hall, side, (a0, a0 + door_width)))
    return replace(layout, doors=tuple(doors))


def make_layout(archetype: str, counts: dict[str, int], n_hallways: int, rng: np.random.Generator) -> Layout:
    """A complete, validated layout: regions, doors, hallway segments, S3DIS names; mirrored by seed."""
    regions = ARCHETYPES[archetype](counts, rng)
    layout = Layout(archetype, tuple(replace(r, name=f"_{i}") for i, r in enumerate(regions)))
    if rng.random() < 0.5:  # which facade the service zone (or the first row) faces
        layout = layout.mirrored(1)
    if rng.random() < 0.5:
        layout = layout.mirrored(0)
    layout = place_doors(layout, rng)
    layout = split_hallways(layout, n_hallways, rng)
    layout = name_regions(layout, rng)
    layout.validate()
    return layout
