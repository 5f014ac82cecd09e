"""A robot's own map of a floor, made from a scan's maps as slam_toolbox would see it: for registration tests.

The scan's walls become thin occupied surfaces (the wall's inside unknown, as a lidar sees a
wall), drawn on a map_server grid of another resolution, in another frame (a rigid turn and
shift), with speckle, clutter blobs (people, furniture the scan did not have) and a part of the
floor the robot never entered. Written as ``map.yaml`` + ``map.pgm`` (trinary). Seeded.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._io import write_bytes_atomic, write_text_atomic


@dataclass(frozen=True)
class RobotMap:
    """What :func:`robot_map` wrote: the YAML's path and the true transform local (the maps' frame) -> robot map
    (``x_m``, ``y_m`` [m], ``yaw_rad`` [rad]: map = R(yaw) local + (x, y))."""

    yaml: Path
    x_m: float
    y_m: float
    yaw_rad: float


def robot_map(maps, out_dir, *, yaw_rad: float, shift_m: tuple[float, float], resolution: float = 0.05,
              speckle: float = 0.02, blobs: int = 25, missing: float = 0.25, seed: int = 0,
              name: str = "map") -> RobotMap:
    """Write the robot's map of ``maps`` (a bundle's :class:`~panav.maps.MetricMaps`) into ``out_dir``.

    Parameters
    ----------
    yaw_rad, shift_m : keyword-only
        The true transform [rad], [m] from the maps' frame to the robot map's.
    resolution : float, keyword-only
        The robot map's cell [m].
    speckle : float, keyword-only
        Share of free cells turned occupied at random.
    blobs : int, keyword-only
        Occupied discs (0.15-0.4 m radius) dropped on free cells.
    missing : float, keyword-only
        Share of the floor (the scan's free space with the largest x in its frame) the robot never saw: unknown.
    """
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    T = maps.traversable
    occ = ~np.isnan(maps.height) & ~T
    reach = max(1, int(round(resolution / maps.grid.resolution)))
    occ &= ndimage.binary_dilation(T, iterations=reach)  # surfaces only: the wall's inside is unknown
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)

    def turn(xy):
        return xy @ np.array([[c, s], [-s, c]]) + np.asarray(shift_m, np.float64)

    fr, fc = np.nonzero(T)
    fx, fy = maps.grid.cell_to_world(fr, fc)
    cut = np.quantile(fx, 1.0 - missing) if missing > 0 else np.inf
    seen = fx <= cut
    free_w = turn(np.column_stack([fx[seen], fy[seen]]))
    orr, occ_c = np.nonzero(occ)
    ox_, oy_ = maps.grid.cell_to_world(orr, occ_c)
    keep = ox_ <= cut + 0.1
    occ_w = turn(np.column_stack([ox_[keep], oy_[keep]]))
    allw = np.vstack([free_w, occ_w])
    lo = np.floor((allw.min(axis=0) - 1.0) / resolution) * resolution
    hi = allw.max(axis=0) + 1.0
    W, H = (int(math.ceil(v)) for v in (hi - lo) / resolution)

    def cells(xy):
        col = np.floor((xy[:, 0] - lo[0]) / resolution).astype(np.int64)
        row = H - 1 - np.floor((xy[:, 1] - lo[1]) / resolution).astype(np.int64)
        return np.clip(row, 0, H - 1), np.clip(col, 0, W - 1)

    img = np.full((H, W), 205, np.uint8)  # unknown
    img[cells(free_w)] = 254
    img[cells(occ_w)] = 0
    free_cells = np.flatnonzero(img.ravel() == 254)
    if speckle > 0 and free_cells.size:
        img.ravel()[rng.choice(free_cells, int(speckle * free_cells.size), replace=False)] = 0
    if blobs and free_cells.size:
        rr, cc = np.indices((H, W))
        for k in rng.choice(free_cells, blobs, replace=False):  # loop over blobs (25), vectorised over cells
            r0, c0 = divmod(int(k), W)
            rad = rng.uniform(0.15, 0.4) / resolution
            box = (slice(max(0, r0 - 9), r0 + 10), slice(max(0, c0 - 9), c0 + 10))
            disc = (rr[box] - r0) ** 2 + (cc[box] - c0) ** 2 <= rad * rad
            img[box][disc] = 0
    yaml = write_map(img, out_dir, resolution=resolution, origin_m=(float(lo[0]), float(lo[1])), name=name)
    return RobotMap(yaml, float(shift_m[0]), float(shift_m[1]), float(yaw_rad))


def write_map(img: np.ndarray, out_dir, *, resolution: float, origin_m: tuple[float, float], name: str = "map") -> Path:
    """Write a map_server map, trinary (``img``: uint8 (H, W), 0 occupied, 205 unknown, 254 free, row 0 north), as
    ``name.pgm`` + ``name.yaml`` in ``out_dir``, each atomically; returns the YAML's path. ``origin_m``: the world
    x, y [m] of the lower-left corner."""
    import io

    from PIL import Image

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    Image.fromarray(img, mode="L").save(buf, format="PPM")
    write_bytes_atomic(out / f"{name}.pgm", buf.getvalue())
    yaml = out / f"{name}.yaml"
    write_text_atomic(yaml, f"image: {name}.pgm\nmode: trinary\nresolution: {resolution}\n"
                            f"origin: [{origin_m[0]:.6f}, {origin_m[1]:.6f}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
                            "free_thresh: 0.196\n")
    return yaml
