"""A lidar SLAM run's trajectory: the sensor's positions, as FAST-LIO, LIO-SAM and evo export them.

Two text formats are read, told apart by their column count:

- **TUM** (``t x y z qx qy qz qw``, 8 numbers a row; FAST-LIO's and LIO-SAM's pose exports, ``evo_traj
  --save_as_tum``);
- **KITTI** (a 3 x 4 pose matrix row-major, 12 numbers a row; its translation is the 4th, 8th and 12th
  number). panav takes a KITTI file's poses in the map's own frame (z up), as lidar SLAM tools write
  them, not in KITTI's camera frame.

Lines starting with ``#`` and blank lines are skipped; a malformed row (a word, a wrong count, a number
beyond :data:`panav.ingest.raw.max_coordinate_m`) is skipped and counted, with the file and line in a
warning. Only the positions are used (free space is carved along horizontal rays from each), so the
orientation columns are read but not kept.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import EmptyDataError, InputError, PanavWarning

max_bytes = 256 * 1024 * 1024  # [bytes] a trajectory file larger than this is refused (a pose a row: ~80 bytes)
COLUMNS = {8: "tum", 12: "kitti"}


class TrajectoryRowsWarning(PanavWarning):
    """Rows of a trajectory file were malformed and skipped (file and first line named)."""


def read_trajectory(path: str | os.PathLike) -> np.ndarray:
    """The sensor's positions [m] of a TUM or KITTI pose file.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    ndarray of float64, shape (P, 3)
        x, y, z [m] of each pose, in the file's order (the map's frame).

    Raises
    ------
    InputError
        No such file, a file over :data:`max_bytes`, or rows of neither format.
    EmptyDataError
        No pose in the file.

    Warns
    -----
    TrajectoryRowsWarning
        Malformed rows, skipped: their count and the first one's line.
    """
    import warnings

    from .raw import max_coordinate_m

    p = Path(path)
    if not p.is_file():
        raise InputError(f"no such trajectory file: {p}", hint="give a TUM (t x y z qx qy qz qw) or KITTI pose file")
    if p.stat().st_size > max_bytes:
        raise InputError(f"{p}: {p.stat().st_size:,} bytes, more than a trajectory's {max_bytes:,}")
    rows: list[list[float]] = []
    lines: list[int] = []
    bad: list[int] = []
    with open(p, "rb") as f:
        for i, raw in enumerate(f, 1):
            text = raw.decode("utf-8", "replace").strip()
            if not text or text.startswith("#"):
                continue
            try:
                vals = [float(v) for v in text.replace(",", " ").split()]
            except ValueError:
                bad.append(i)
                continue
            if len(vals) not in COLUMNS or not all(np.isfinite(vals)) or max(map(abs, vals)) > max_coordinate_m:
                bad.append(i)
                continue
            rows.append(vals)
            lines.append(i)
    counts = {len(r) for r in rows}
    if len(counts) > 1:  # a mix: the commoner count is the format; the others are malformed
        keep = max(counts, key=lambda c: sum(len(r) == c for r in rows))
        bad += [ln for r, ln in zip(rows, lines) if len(r) != keep]
        rows = [r for r in rows if len(r) == keep]
    if bad:
        warnings.warn(TrajectoryRowsWarning(
            f"{p}: {len(bad)} malformed row(s) skipped (first at line {min(bad)}); a TUM row is 't x y z qx qy qz qw',"
            " a KITTI row the 12 numbers of a 3 x 4 pose"), stacklevel=2)
    if not rows:
        raise EmptyDataError(f"{p}: no pose read", hint="a TUM (t x y z qx qy qz qw) or KITTI (12 numbers) row each")
    a = np.asarray(rows, np.float64)
    return a[:, 1:4].copy() if a.shape[1] == 8 else a[:, [3, 7, 11]].copy()
