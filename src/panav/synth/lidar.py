"""A lidar SLAM map of a synthetic building: what FAST-LIO or LIO-SAM saves after a walk through every room.

The building's dense surfaces (:func:`panav.synth.generate_building`) are voxelised (:data:`voxel_m`); a
trajectory at the sensor's mount height visits every room (a greedy tour of the rooms' free centres, each leg the
shortest walk over the floor, :func:`trajectory`); at every :data:`pose_step_m` along it the sensor's beams are cast through
the voxels (compiled 3-D DDA, first returns only) out to the sensor's range. Each return gets range noise and an
intensity from its angle of incidence. The map is what SLAM keeps: the returns merged in one frame and thinned by a
voxel filter (``map_voxel_m``, one point per voxel, as the map's downsampling does), optionally cropped under the
ceiling. Conditions of real maps: a dark floor (``floor_keep``), glass fronts (``glass``: specular panes that
return only the rays square to them and let the others through) and partition screens (``screens``: translucent,
open above, returning a few of the rays at any angle). The sensors (:data:`SENSORS`): a 16-beam spinning lidar
(Velodyne VLP-16, +-15 deg), a 64-beam one (Ouster OS1-64, +-22.5 deg) and the Livox Mid-360's field (-7 to
52 deg). Seeded: the same arguments give the same map.

Ground truth is the building's (``truth.json``: rooms, doors); the trajectory can be written as a TUM file
(``t x y z qx qy qz qw``), as FAST-LIO and LIO-SAM users export it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._arrays import column_max, column_min
from .._lazy import lazy_module

voxel_m = 0.05  # [m] the building's surfaces as voxels (its points are 4 cm apart: closed sheets)
pose_step_m = 1.0  # [m] between the scans along the trajectory
map_voxel_default_m = 0.12  # [m] the map's voxel filter
intensity_noise = 6.0  # [0-255] spread of a return's intensity
floor_hit_band_m = 0.1  # [m] a ray ending on a horizontal face this near the floor is a floor return (for floor_keep)


@dataclass(frozen=True)
class Sensor:
    """A lidar: its beams' elevations [deg], horizontal step [deg], range [m], range noise [m] and the height it is
    usually mounted at [m]."""

    name: str
    elevations_deg: tuple[float, ...]
    azimuth_step_deg: float
    max_range_m: float
    noise_m: float
    mount_m: float


SENSORS = {
    "vlp16": Sensor("Velodyne VLP-16", tuple(np.linspace(-15.0, 15.0, 16)), 0.4, 100.0, 0.02, 0.45),
    "os1-64": Sensor("Ouster OS1-64", tuple(np.linspace(-22.5, 22.5, 64)), 0.7, 120.0, 0.02, 0.6),
    "mid360": Sensor("Livox Mid-360", tuple(np.linspace(-7.0, 52.0, 40)), 0.6, 40.0, 0.02, 0.3),
}


@dataclass(frozen=True)
class LidarMap:
    """A simulated lidar SLAM map: points (float32 (N, 3) [m], the building's frame), intensity (float32 (N,),
    0-255), the trajectory's positions (float64 (P, 3) [m]) and the sensor."""

    xyz: np.ndarray
    intensity: np.ndarray
    poses: np.ndarray
    sensor: Sensor

    def write_pcd(self, path: str | Path) -> Path:
        """Write the map as FAST-LIO saves it: a binary PCD with ``x y z intensity`` (float32), atomically."""
        from .._io import write_bytes_atomic

        n = len(self.xyz)
        head = (f"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\n"
                f"TYPE F F F F\nCOUNT 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n"
                "DATA binary\n").encode()
        rec = np.column_stack([self.xyz.astype("<f4"), self.intensity.astype("<f4")])
        write_bytes_atomic(path, head + rec.tobytes())
        return Path(path)

    def write_tum(self, path: str | Path, *, speed_m_s: float = 0.5) -> Path:
        """Write the trajectory as a TUM file (``t x y z qx qy qz qw``, t [s] at ``speed_m_s``, heading along the
        path), atomically."""
        from .._io import write_text_atomic

        p = self.poses
        step = np.diff(p[:, :2], axis=0, append=p[-1:, :2] + (p[-1:, :2] - p[-2:-1, :2] if len(p) > 1 else 1e-9))
        yaw = np.arctan2(step[:, 1], step[:, 0])
        t = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))] / speed_m_s
        rows = [f"{ti:.3f} {x:.4f} {y:.4f} {z:.4f} 0 0 {math.sin(a / 2):.6f} {math.cos(a / 2):.6f}"
                for ti, (x, y, z), a in zip(t, p, yaw)]
        write_text_atomic(path, "# timestamp tx ty tz qx qy qz qw\n" + "\n".join(rows) + "\n")
        return Path(path)


def _voxels(xyz: np.ndarray, kind: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The voxels of points ``xyz`` [m] (uint8 (X, Y, Z): 0 empty, ``SOLID``, or ``GLASS`` / ``SCREEN`` where every
    point of the voxel is of that kind, uint8 (N,) ``kind``: 0 solid, ``GLASS``, ``SCREEN``, :data:`_NO_VOXEL` for a
    point that makes none) and the grid's corner [m]."""
    from ._lidar_kernels import SOLID

    lo = column_min(xyz) - 2 * voxel_m
    ijk = np.floor((xyz - lo) / voxel_m).astype(np.int64)
    shape = tuple(int(v) + 3 for v in column_max(ijk))
    occ = np.zeros(shape, np.uint8)
    if kind is not None:
        for k in np.unique(kind[(kind > 0) & (kind != _NO_VOXEL)]).tolist():
            g = ijk[kind == k]
            occ[g[:, 0], g[:, 1], g[:, 2]] = k
        ijk = ijk[kind == 0]
    occ[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = SOLID
    return occ, lo


_NO_VOXEL = 255  # a point of the building the rays never meet (a wall taken away above a screen)


walk_cell_m = 0.1  # [m] the grid the walk is planned on
walk_clearance_m = 0.18  # [m] the walk keeps this far from walls and furniture where it can


def _walkable(dense: np.ndarray, floor_z: float) -> tuple[np.ndarray, np.ndarray]:
    """The floor a sensor can be carried over (bool (H, W) at :data:`walk_cell_m`) and the grid's corner [m]."""
    from scipy import ndimage

    lo = column_min(dense[:, :2]) - walk_cell_m
    ij = np.floor((dense[:, :2] - lo) / walk_cell_m).astype(np.int64)
    H, W = int(ij[:, 1].max()) + 2, int(ij[:, 0].max()) + 2
    h = dense[:, 2] - floor_z
    floor = np.zeros((H, W), bool)
    obst = np.zeros((H, W), bool)
    f, o = np.abs(h) < 0.05, (h > 0.1) & (h < 1.8)
    floor[ij[f, 1], ij[f, 0]] = True
    obst[ij[o, 1], ij[o, 0]] = True
    clear = ndimage.distance_transform_edt(~obst) * walk_cell_m
    return floor & (clear >= walk_clearance_m), lo


def _leg(free: np.ndarray, a: int, b: int) -> np.ndarray | None:
    """The shortest 8-connected walk (flat cell indices) from cell ``a`` to ``b`` over ``free``, or None."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    H, W = free.shape
    idx = np.flatnonzero(free.ravel())
    node = np.full(H * W, -1, np.int64)
    node[idx] = np.arange(len(idx))
    r, c = np.divmod(idx, W)
    rows, cols, w = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):  # each edge once; the graph is undirected
        rr, cc = r + dr, c + dc
        ok = (rr < H) & (cc >= 0) & (cc < W)
        nb = np.full(len(idx), -1, np.int64)
        nb[ok] = node[rr[ok] * W + cc[ok]]
        ok &= nb >= 0
        rows.append(node[idx[ok]])
        cols.append(nb[ok])
        w.append(np.full(int(ok.sum()), math.hypot(dr, dc)))
    g = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(len(idx),) * 2).tocsr()
    dist, pred = dijkstra(g, directed=False, indices=int(node[a]), return_predecessors=True)
    t = int(node[b])
    if not np.isfinite(dist[t]):
        return None
    out = [t]
    while out[-1] != node[a]:
        out.append(int(pred[out[-1]]))
    return idx[np.asarray(out[::-1])]


def trajectory(building, *, dense: np.ndarray | None = None) -> np.ndarray:
    """The sensor's path (float64 (P, 2) [m]) through every room of ``building`` it can walk into: from a
    hallway's free centre to each room's free centre in a greedy nearest-first tour, each leg the shortest walk
    over the floor kept :data:`walk_clearance_m` from walls and furniture, resampled every :data:`pose_step_m`."""
    from scipy import ndimage

    if dense is None:  # the building's points (float64 (N, 3) [m]), when the caller has them not already
        dense = np.concatenate([r.points for r in building.scene().rooms]).astype(np.float64)
    free, lo = _walkable(dense, float(building.truth["floor_z"]))
    lab, _ = ndimage.label(free, structure=np.ones((3, 3), bool))
    H, W = free.shape
    targets = []
    for r in building.truth["rooms"]:  # each room's free cell nearest its centre
        fp = np.asarray(r["footprint_m"], np.float64)
        (x0, y0), (x1, y1) = fp.min(axis=0), fp.max(axis=0)
        c0, r0 = np.floor((np.array([x0, y0]) - lo) / walk_cell_m).astype(int)
        c1, r1 = np.floor((np.array([x1, y1]) - lo) / walk_cell_m).astype(int)
        box = free[max(0, r0):r1 + 1, max(0, c0):c1 + 1]
        if not box.any():
            continue
        rr, cc = np.nonzero(box)
        mid = ((r0 + r1) / 2 - max(0, r0), (c0 + c1) / 2 - max(0, c0))
        k = int(np.argmin((rr - mid[0]) ** 2 + (cc - mid[1]) ** 2))
        targets.append((r["type"] != "hallway", (rr[k] + max(0, r0)) * W + cc[k] + max(0, c0)))
    if not targets:
        raise ValueError("the building has no free room centre to visit")
    targets.sort()
    here = targets[0][1]
    todo = [t for _, t in targets[1:] if lab.ravel()[t] == lab.ravel()[here]]
    cells = [np.array([here])]
    while todo:  # greedy: the nearest room next (straight-line), walked on the floor
        hr, hc = divmod(here, W)
        k = int(np.argmin([(t // W - hr) ** 2 + (t % W - hc) ** 2 for t in todo]))
        nxt = todo.pop(k)
        leg = _leg(free, here, nxt)
        if leg is None:
            continue
        cells.append(leg)
        here = nxt
    rc = np.concatenate(cells)
    xy = np.column_stack([lo[0] + (rc % W + 0.5) * walk_cell_m, lo[1] + (rc // W + 0.5) * walk_cell_m])
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]
    at = np.arange(0.0, s[-1] + 1e-9, pose_step_m)
    return np.column_stack([np.interp(at, s, xy[:, 0]), np.interp(at, s, xy[:, 1])])


glass_low_m = 0.02  # [m] a glass partition runs from this above the floor (a flush frame) to the ceiling
glass_return_default = 0.5  # share of the rays meeting a pane within glass_cone_deg of its normal that it returns
glass_cone_deg = 5.0  # [deg] glass is specular: it returns only rays this near its normal, every other passes
screen_height_m = 2.2  # [m] a partition screen's top above the floor: the wall above it is open (the real FAST-LIO
                       # office map's partition has returns up to 2.3 m, its walls up to 3 m)
screen_low_m = 0.02  # [m] its foot
screen_return_default = 0.005  # share of the rays meeting a translucent screen, at any angle, that it returns
screen_seed_salt = 7919  # the screened rooms are drawn with the seed plus this (apart from the glazed ones)


def glass_rooms(building, share: float, *, seed: int = 0) -> list[str]:
    """The rooms (``share`` of those with a door, WCs and storage left solid; seeded) whose door wall is a glass
    partition in :func:`simulate`, sorted."""
    doors = {d["room"] for d in building.truth["doors"]}
    fronts = sorted(r["name"] for r in building.truth["rooms"]
                    if r["name"] in doors and r["type"] not in ("hallway", "WC", "storage"))
    k = int(round(share * len(fronts)))
    rng = np.random.default_rng([seed, 4099])
    return sorted(fronts[i] for i in rng.choice(len(fronts), k, replace=False)) if k else []


def _walk(building, height_m: float, glass: list[str] | tuple[str, ...] = (),
          screens: list[str] | tuple[str, ...] = ()):
    """What every simulated sensor needs: the building's dense points (float64 (N, 3) [m]), the sensor's poses along
    :func:`trajectory` at ``height_m`` above the floor (float64 (P, 3) [m]), and the voxels rays are cast through
    (the door walls of the rooms ``glass`` glazed beside their doors, as :func:`panav.synth.conditions.glass_wall`
    does, from :data:`glass_low_m` above the floor to as far under the ceiling; those of the rooms ``screens`` a
    translucent screen beside their doors from as low up to :data:`screen_height_m`, open above)."""
    from ._lidar_kernels import GLASS, SCREEN
    from .conditions import _glass_span, glass_margin_m

    dense = np.concatenate([r.points for r in building.scene().rooms]).astype(np.float64)
    xy = trajectory(building, dense=dense)
    poses = np.column_stack([xy, np.full(len(xy), float(building.truth["floor_z"]) + height_m)])
    kind = np.zeros(len(dense), np.uint8)
    ceiling = float(building.truth["ceiling_height_m"]) - glass_low_m
    for room in glass:  # loop over glazed rooms (a few)
        kind[_glass_span(dense, building.truth, room, glass_margin_m, low_m=glass_low_m, high_m=ceiling)[0]] = GLASS
    h = dense[:, 2] - float(building.truth["floor_z"])
    for room in screens:  # loop over screened rooms (a few): the screen, the wall below and above it taken away
        span = _glass_span(dense, building.truth, room, glass_margin_m, low_m=glass_low_m, high_m=ceiling)[0]
        kind[span] = np.where((h[span] >= screen_low_m) & (h[span] < screen_height_m), SCREEN, _NO_VOXEL)
    occ, lo = _voxels(dense, kind)
    return dense, poses, occ, lo


def simulate(building, sensor: str | Sensor = "vlp16", *, mount_m: float | None = None,
             map_voxel_m: float = map_voxel_default_m, ceiling_crop_m: float | None = None,
             max_range_m: float | None = None, noise_m: float | None = None, floor_keep: float = 1.0,
             glass: float = 0.0, glass_return: float = glass_return_default, screens: float = 0.0,
             screen_return: float = screen_return_default, seed: int = 0) -> LidarMap:
    """The lidar SLAM map of ``building`` (a :class:`~panav.synth.building.SynthBuilding`) seen by ``sensor``.

    Parameters
    ----------
    sensor : str or Sensor
        A key of :data:`SENSORS` or a sensor of your own.
    mount_m, max_range_m, noise_m : float, optional, keyword-only
        The sensor's height above the floor [m], range [m] and range noise [m] (default: the sensor's).
    map_voxel_m : float, keyword-only
        The map's voxel filter [m].
    ceiling_crop_m : float, optional, keyword-only
        Drop the returns higher than this above the floor [m] (a map cropped under its ceiling).
    floor_keep : float, keyword-only
        Share of the floor's returns kept, drawn at random (a dark or glossy floor, a SLAM front end that thins the
        ground; a real FAST-LIO office map has returns on about 5 % of its floor). 1 keeps them all.
    glass : float, keyword-only
        Share of the rooms whose door wall is a glass partition beside the door (:func:`glass_rooms`), floor to
        ceiling. Glass is specular: a pane returns ``glass_return`` of the rays that meet it within
        :data:`glass_cone_deg` of its normal and lets every other ray through, so the map holds it as short
        stretches of points where the sensor passed square to it and sees the room through it (the real FAST-LIO
        office map's meeting rooms). 0 glazes none.
    glass_return : float, keyword-only
        Share of the rays square to a pane that it returns.
    screens : float, keyword-only
        Share of the rooms whose door wall is a partition screen beside the door (:func:`glass_rooms`, drawn apart
        from the glazed ones; a room drawn for both is glazed), from the floor up to :data:`screen_height_m`, open
        above. A screen is translucent (frosted glass, a slatted or perforated panel): it returns ``screen_return``
        of the rays that meet it at any angle and lets the others through, so the map holds it as returns
        scattered at every height up to its top (the real FAST-LIO office map's partition south of its west
        corridor). 0 screens none.
    screen_return : float, keyword-only
        Share of the rays meeting a screen that it returns.
    seed : int, keyword-only
        Seeds the noise, the intensities, the glazed and screened rooms and the panes' and screens' returns.
    """
    from ..errors import InputError

    for name, v in (("floor_keep", floor_keep), ("glass", glass), ("glass_return", glass_return),
                    ("screens", screens), ("screen_return", screen_return)):
        if not 0.0 <= v <= 1.0:
            raise InputError(f"{name}={v:g}: a share, from 0 to 1")
    s = SENSORS[sensor] if isinstance(sensor, str) else sensor
    mount = s.mount_m if mount_m is None else mount_m
    rng_max = s.max_range_m if max_range_m is None else max_range_m
    sigma = s.noise_m if noise_m is None else noise_m
    glazed = glass_rooms(building, glass, seed=seed)
    screened = [r for r in glass_rooms(building, screens, seed=seed + screen_seed_salt) if r not in glazed]
    dense, poses, occ, lo = _walk(building, mount, glazed, screened)
    floor_z = float(building.truth["floor_z"])
    el = np.radians(np.asarray(s.elevations_deg, np.float64))
    az = np.radians(np.arange(0.0, 360.0, s.azimuth_step_deg))
    dirs = np.column_stack([np.outer(np.cos(el), np.cos(az)).ravel(), np.outer(np.cos(el), np.sin(az)).ravel(),
                            np.repeat(np.sin(el), len(az))])
    rng = np.random.default_rng(seed)
    spin = rng.uniform(0, math.radians(s.azimuth_step_deg), len(poses))  # each scan starts at its own azimuth
    _k = lazy_module("panav.synth._lidar_kernels")
    pts, face, cosi = _k.cast(occ, lo, voxel_m, poses, dirs, spin, rng_max, float(glass_return),
                              math.cos(math.radians(glass_cone_deg)), float(screen_return), int(seed))
    keep = np.flatnonzero(np.isfinite(pts[:, 0]))  # the rays that hit; ray i is pose i // len(dirs)'s
    pts, face, cosi = pts[keep], face[keep], cosi[keep]
    if floor_keep < 1.0:  # the floor's returns: rays that ended on a horizontal face at the floor
        on_floor = (face == 2) & (pts[:, 2] < floor_z + floor_hit_band_m)
        kept = ~on_floor | (rng.random(len(pts)) < floor_keep)
        pts, face, cosi, keep = pts[kept], face[kept], cosi[kept], keep[kept]
    rays = pts - poses[keep // len(dirs)]
    rn = np.linalg.norm(rays, axis=1, keepdims=True)
    pts = pts + rays / np.maximum(rn, 1e-9) * rng.normal(0, sigma, (len(pts), 1))
    inten = np.clip(40 + 180 * cosi + rng.normal(0, intensity_noise, len(cosi)), 0, 255)
    if ceiling_crop_m is not None:
        low = pts[:, 2] <= floor_z + ceiling_crop_m
        pts, inten = pts[low], inten[low]
    key = np.floor(pts / map_voxel_m).astype(np.int64)  # the map's voxel filter, its grid anchored at 0
    key -= column_min(key)
    ny, nz = int(key[:, 1].max()) + 1, int(key[:, 2].max()) + 1
    _, first = np.unique((key[:, 0] * ny + key[:, 1]) * nz + key[:, 2], return_index=True)
    first = np.sort(first)
    return LidarMap(pts[first].astype(np.float32), inten[first].astype(np.float32), poses, s)


planar_height_m = 0.25  # [m] a 2-D lidar's height on a base (a TurtleBot's, a Nav2 robot's)
planar_range_m = 12.0  # [m] its range
planar_step_deg = 0.5  # [deg] between its beams


def robot_grid_map(building, out_dir, *, resolution: float = 0.05, speckle: float = 0.01, seed: int = 0,
                   range_noise_m: float = 0.0, name: str = "map") -> Path:
    """Write the 2-D map a robot's laser SLAM (slam_toolbox, GMapping, Cartographer 2-D) would save of ``building``:
    a planar lidar at :data:`planar_height_m` carried along :func:`trajectory`; every cell a beam crossed is free,
    every cell it ended on occupied, the rest unknown; ``speckle`` of the free cells left unknown (single pixels,
    as SLAM maps have them); each return's range off by ``range_noise_m`` [m] (one sigma, along its beam: a wall's
    hits scatter across it). ``name.yaml`` + ``name.pgm`` (map_server's trinary, unknown 205, atomically) in
    ``out_dir``; returns the YAML's path. Seeded."""
    dense, poses, occ, lo = _walk(building, planar_height_m)
    az = np.radians(np.arange(0.0, 360.0, planar_step_deg))
    dirs = np.column_stack([np.cos(az), np.sin(az), np.zeros(len(az))])
    rng = np.random.default_rng(seed)
    _k = lazy_module("panav.synth._lidar_kernels")
    pts, _, _ = _k.cast(occ, lo, voxel_m, poses, dirs, rng.uniform(0, math.radians(planar_step_deg), len(poses)),
                        planar_range_m, 0.0, 1.0, 0.0, 0)
    start = np.repeat(poses[:, :2], len(dirs), axis=0)
    hit = np.isfinite(pts[:, 0])
    if range_noise_m > 0:  # along the beam: the hit moves nearer or farther, the ray's free cells with it
        ray = pts[hit, :2] - start[hit]
        rng_m = np.linalg.norm(ray, axis=1)
        off = rng.normal(0.0, float(range_noise_m), len(rng_m))
        pts[hit, :2] = start[hit] + ray * (np.maximum(rng_m + off, 0.0) / np.maximum(rng_m, 1e-9))[:, None]
    end = np.where(hit[:, None], pts[:, :2], start + np.tile(dirs[:, :2], (len(poses), 1)) * planar_range_m)
    o = np.floor((np.minimum(column_min(dense[:, :2]), column_min(end)) - 0.5) / resolution) * resolution
    top = np.maximum(column_max(dense[:, :2]), column_max(end)) + 0.5
    W, H = (int(math.ceil(v)) for v in (top - o) / resolution)
    free = np.zeros((H, W), np.bool_)
    _k.trace_all(free, np.ascontiguousarray(start - o), np.ascontiguousarray(end - o), resolution, H)
    img = np.full((H, W), 205, np.uint8)
    img[free] = 254
    col = np.floor((pts[hit, 0] - o[0]) / resolution).astype(np.int64)
    row = H - 1 - np.floor((pts[hit, 1] - o[1]) / resolution).astype(np.int64)
    ok = (row >= 0) & (row < H) & (col >= 0) & (col < W)
    img[row[ok], col[ok]] = 0
    cells = np.flatnonzero(img.ravel() == 254)
    if speckle > 0 and cells.size:
        img.ravel()[rng.choice(cells, int(speckle * cells.size), replace=False)] = 205
    from .robotmap import write_map

    return write_map(img, out_dir, resolution=resolution, origin_m=(float(o[0]), float(o[1])), name=name)
