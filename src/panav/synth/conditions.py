"""Real scan conditions applied to a synthetic floor: tilt, noise, thinning, no colour, people,
closed doors, a glass wall, a second storey.

Each function takes a cloud (``xyz`` float64 (N, 3) [m], ``rgb`` uint8 (N, 3)) and returns
the changed cloud; the floor's ``truth.json`` (:func:`panav.synth.synthesize`) says where
its doors and rooms are. All draws are seeded. For the segmentation benchmark's conditions
table and the tests of :mod:`panav.maps.level` and :mod:`panav.maps.glass`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

person_radius_m = 0.22  # [m]
person_height_m = (1.6, 1.95)  # [m] a standing adult (some reach the obstacle band)
door_leaf_height_m = 2.05  # [m]
glass_head_m = 2.25  # [m] above the floor: a glass partition's head (the wall above it stays)
glass_margin_m = 0.15  # [m] of the door wall kept solid either side of the door (its jambs) beside a glass partition


def read_cloud(path) -> tuple[np.ndarray, np.ndarray]:
    """A PLY scan's points and colours: xyz float64 (N, 3) [m], rgb uint8 (N, 3) (the floor a condition changes)."""
    from plyfile import PlyData

    v = PlyData.read(str(path))["vertex"].data
    return (np.column_stack([v["x"], v["y"], v["z"]]).astype(np.float64),
            np.column_stack([v["red"], v["green"], v["blue"]]).astype(np.uint8))


def write_cloud(path, xyz: np.ndarray, rgb: np.ndarray | None = None, intensity: np.ndarray | None = None) -> Path:
    """Write a cloud as a binary PLY: x y z float64 [m], with ``red green blue`` uint8 and ``intensity`` uint16
    when given (neither: a colourless scan). Returns the path."""
    from plyfile import PlyData, PlyElement

    dt = [("x", "f8"), ("y", "f8"), ("z", "f8")]
    dt += [("red", "u1"), ("green", "u1"), ("blue", "u1")] if rgb is not None else []
    dt += [("intensity", "u2")] if intensity is not None else []
    v = np.empty(len(xyz), dt)
    v["x"], v["y"], v["z"] = np.asarray(xyz).T
    if rgb is not None:
        v["red"], v["green"], v["blue"] = np.asarray(rgb).T
    if intensity is not None:
        v["intensity"] = intensity
    PlyData([PlyElement.describe(v, "vertex")]).write(str(path))
    return Path(path)


def rotation(roll_deg: float, pitch_deg: float) -> np.ndarray:
    """The rotation (3, 3) of a roll about x, then a pitch about y [deg]."""
    a, b = np.radians(roll_deg), np.radians(pitch_deg)
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    return ry @ rx


def tilt(xyz: np.ndarray, rgb: np.ndarray, *, roll_deg: float = 0.0, pitch_deg: float = 0.0, about=None):
    """The cloud turned by a roll and a pitch about ``about`` (x, y, z) [m] (default: its centre)."""
    c = np.mean(xyz, axis=0) if about is None else np.asarray(about, np.float64)
    return (xyz - c) @ rotation(roll_deg, pitch_deg).T + c, rgb


def noise(xyz, rgb, *, sigma_m: float, seed: int = 0):
    """Gaussian noise of ``sigma_m`` [m] on every coordinate."""
    return xyz + np.random.default_rng(seed).normal(0.0, sigma_m, xyz.shape), rgb


def thin(xyz, rgb, *, spacing_m: float, from_spacing_m: float, seed: int = 0):
    """A random share (from / to spacing)^2 of the points: a cloud of about ``spacing_m`` [m] spacing."""
    keep = np.random.default_rng(seed).random(len(xyz)) < min(1.0, (from_spacing_m / spacing_m) ** 2)
    return xyz[keep], rgb[keep]


def _surface(rng, n, sampler):
    return sampler(rng.random(n), rng.random(n))


def people(xyz, rgb, truth: dict, *, n: int = 12, spacing_m: float = 0.04, seed: int = 0):
    """``n`` people standing in the corridors (cylinders of :data:`person_radius_m`, heights in
    :data:`person_height_m`), at random points of the hallways' footprints."""
    from matplotlib.path import Path as MplPath

    rng = np.random.default_rng(seed)
    halls = [np.asarray(r["footprint_m"], np.float64) for r in truth["rooms"] if r["type"] == "hallway"]
    floor = float(truth["floor_z"])
    spots = []
    while len(spots) < n and halls:
        poly = halls[int(rng.integers(len(halls)))]
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        p = lo + rng.random(2) * (hi - lo)
        if MplPath(poly).contains_point(p):
            spots.append(p)
    pts, cols = [xyz], [rgb]
    for p in spots:  # loop over people (a dozen), vectorised over each one's points
        h = rng.uniform(*person_height_m)
        k = int(2 * np.pi * person_radius_m * h / spacing_m ** 2)
        t, z = rng.random(k) * 2 * np.pi, rng.random(k) * h
        pts.append(np.column_stack([p[0] + person_radius_m * np.cos(t), p[1] + person_radius_m * np.sin(t),
                                    floor + z]))
        cols.append(np.tile(rng.integers(40, 200, 3).astype(np.uint8), (k, 1)))
    return np.concatenate(pts), np.concatenate(cols)


def _door_line(d: dict):
    """(x0, y0), (x1, y1) [m] of a door's opening, along its wall."""
    (a, b), (cx, cy) = d["interval_m"], d["center_m"]
    return ((a, cy), (b, cy)) if d["side"] in ("N", "S") else ((cx, a), (cx, b))


def close_doors(xyz, rgb, truth: dict, rooms: list[str], *, spacing_m: float = 0.02, seed: int = 0):
    """Door leaves filling the doorways of ``rooms`` (a vertical plane from the floor to
    :data:`door_leaf_height_m`). Returns the cloud and the doors closed."""
    rng = np.random.default_rng(seed)
    floor = float(truth["floor_z"])
    pts, cols, closed = [xyz], [rgb], []
    for d in truth["doors"]:  # loop over doors
        if d["room"] not in rooms:
            continue
        (x0, y0), (x1, y1) = _door_line(d)
        length = float(np.hypot(x1 - x0, y1 - y0))
        k = int(length * door_leaf_height_m / spacing_m ** 2)
        t, z = rng.random(k), rng.random(k) * door_leaf_height_m
        pts.append(np.column_stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0), floor + z]))
        cols.append(np.tile(np.array([120, 80, 50], np.uint8), (k, 1)))
        closed.append(d)
    return np.concatenate(pts), np.concatenate(cols), closed


def _glass_span(xyz: np.ndarray, truth: dict, room: str, margin_m: float, *, low_m: float = -np.inf,
                high_m: float = glass_head_m):
    """The points of ``room``'s door wall that a glass partition beside the door replaces (bool (N,)): on the wall,
    from ``low_m`` (default: all the way down) up to ``high_m`` above the floor, the door and ``margin_m`` [m] either side of it kept;
    and the wall's geometry (north-south wall?, its centre line [m], half thickness [m], its ends [m], the glass
    spans along it [m])."""
    d = next(d for d in truth["doors"] if d["room"] == room)
    r = next(r for r in truth["rooms"] if r["name"] == room)
    fp = np.asarray(r["footprint_m"], np.float64)
    h = xyz[:, 2] - float(truth["floor_z"])
    half = float(truth.get("wall_thickness_m", 0.2)) / 2 + 0.03
    (a, b), (cx, cy) = d["interval_m"], d["center_m"]
    ns = d["side"] in ("N", "S")
    lo, hi = (fp[:, 0].min(), fp[:, 0].max()) if ns else (fp[:, 1].min(), fp[:, 1].max())
    along, across, c = (xyz[:, 0], xyz[:, 1], cy) if ns else (xyz[:, 1], xyz[:, 0], cx)
    spans = [(lo + margin_m, a - margin_m), (b + margin_m, hi - margin_m)]
    beside = np.zeros(len(xyz), bool)
    for s0, s1 in spans:
        beside |= (along > s0) & (along < s1)
    return (h >= low_m) & (h < high_m) & (np.abs(across - c) < half) & beside, (ns, c, half, lo, hi, spans)


def glass_wall(xyz, rgb, truth: dict, room: str, *, margin_m: float = glass_margin_m, spacing_m: float = 0.04,
               seed: int = 0):
    """The wall of ``room`` that holds its door, made a glass partition beside the door (the door and
    ``margin_m`` either side of it kept): every point of the wall below :data:`glass_head_m` goes, the
    floor runs on under the glass, and a bottom frame (a 4 cm rail up to 15 cm high) stands on its
    centre line; the head above stays.
    Returns the cloud and the glass's end points [m]."""
    rng = np.random.default_rng(seed)
    drop, (ns, c, half, lo, hi, spans) = _glass_span(xyz, truth, room, margin_m)
    floor = float(truth["floor_z"])
    pts, cols = [xyz[~drop]], [rgb[~drop]]
    for s0, s1 in spans:  # the floor under the glass and the bottom rail, per side of the door
        if s1 <= s0:
            continue
        k = int((s1 - s0) * 2 * half / spacing_m ** 2)
        t, u = s0 + rng.random(k) * (s1 - s0), c + (rng.random(k) * 2 - 1) * half
        f = np.column_stack([t, u]) if ns else np.column_stack([u, t])
        pts.append(np.column_stack([f, np.full(k, floor)]))
        cols.append(np.tile(np.array([150, 140, 125], np.uint8), (k, 1)))
        k = int((s1 - s0) * 0.15 / (spacing_m / 2) ** 2)
        t, u, z = s0 + rng.random(k) * (s1 - s0), c + (rng.random(k) * 2 - 1) * 0.02, rng.random(k) * 0.15
        f = np.column_stack([t, u]) if ns else np.column_stack([u, t])
        pts.append(np.column_stack([f, floor + z]))
        cols.append(np.tile(np.array([90, 90, 95], np.uint8), (k, 1)))
    ends = ((lo, c), (hi, c)) if ns else ((c, lo), (c, hi))
    return np.concatenate(pts), np.concatenate(cols), ends


def second_storey(xyz, rgb, *, storey_height_m: float = 3.2):
    """The floor twice: a copy ``storey_height_m`` [m] above the first."""
    return np.vstack([xyz, xyz + [0.0, 0.0, storey_height_m]]), np.vstack([rgb, rgb])
