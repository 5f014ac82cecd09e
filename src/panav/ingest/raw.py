"""What a scan reader returns before rooms are assigned: points, colour or intensity, per-point fields."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

max_coordinate_m = 1e7  # [m] beyond any building (UTM northings stay below this): farther points are malformed
intensity_quantiles = (0.02, 0.98)  # intensities between these quantiles span black to white (robust to outliers)
intensity_sample = 1_000_000  # points sampled for the quantiles


@dataclass
class RawCloud:
    """A point cloud as a file holds it.

    Attributes
    ----------
    xyz : ndarray of float64, shape (N, 3)
        [m], the file's frame; NaN where a point has no valid coordinate.
    rgb : ndarray, shape (N, 3), or None
        Colour as stored (uint8, uint16 or float 0-1); None when the file has none.
    intensity : ndarray of float, shape (N,), or None
        Return strength as stored (any scale); None when the file has none.
    fields : dict of str to ndarray
        Further per-point integer fields (shape (N,)), by name (a room or class label).
    crs : str or None
        ``EPSG:<code>`` the file declares.
    no_return : int
        Points the reader dropped as having no return (organised clouds' NaN points, E57's invalid states).
    notes : list of str
        What the reader did that the user should know (a viewpoint applied, a mesh sampled).
    kind : str
        ``cloud`` or ``mesh`` (sampled from surfaces).
    skipped_rows : int
        Malformed rows the reader skipped (and warned of).
    """

    xyz: np.ndarray
    rgb: np.ndarray | None = None
    intensity: np.ndarray | None = None
    fields: dict = field(default_factory=dict)
    crs: str | None = None
    no_return: int = 0
    notes: list = field(default_factory=list)
    kind: str = "cloud"
    skipped_rows: int = 0


def intensity_to_grey(intensity: np.ndarray) -> np.ndarray:
    """uint8 (N, 3) grey colours of intensities, robustly normalised.

    The 2 % and 98 % quantiles (:data:`intensity_quantiles`) span 0-255; a gamma of 0.7
    lifts the dark end, where most of an indoor scan's returns lie.
    """
    v = np.asarray(intensity, np.float64)
    fin = np.isfinite(v)
    if not fin.any():
        return np.full((len(v), 3), 128, np.uint8)
    sample = v[fin][:: max(1, int(fin.sum()) // intensity_sample)]
    lo, hi = np.quantile(sample, intensity_quantiles)
    if not hi > lo:
        return np.full((len(v), 3), 128, np.uint8)
    t = np.clip((np.nan_to_num(v, nan=lo) - lo) / (hi - lo), 0.0, 1.0) ** 0.7
    g = np.round(40 + 215 * t).astype(np.uint8)  # never pure black: black is "unobserved" in the top view
    return np.repeat(g[:, None], 3, axis=1)


def z_up(xyz: np.ndarray, axis: int) -> np.ndarray:
    """``xyz`` (N, 3) turned so that its ``axis`` (0 x, 1 y, 2 z) is up, keeping a right-handed frame: y-up as
    (x, -z, y), x-up as (y, z, x)."""
    if axis == 1:
        return np.column_stack([xyz[:, 0], -xyz[:, 2], xyz[:, 1]])
    if axis == 0:
        return np.column_stack([xyz[:, 1], xyz[:, 2], xyz[:, 0]])
    return xyz


def pose_problem(quaternion, translation) -> str | None:
    """Why a sensor pose (a quaternion, any order, and a translation [m]) is no rigid motion, or None: a number that
    is not finite, a quaternion whose norm is not about 1 (writers round it; zero included), a translation beyond
    :data:`max_coordinate_m`."""
    q = np.asarray(quaternion, np.float64).ravel()
    t = np.asarray(translation, np.float64).ravel()
    if q.size != 4 or not np.isfinite(q).all() or not 0.5 < float(np.linalg.norm(q)) < 2.0:
        return f"its rotation quaternion {' '.join(f'{v:g}' for v in q)} has no unit norm"
    if not np.isfinite(t).all() or (t.size and np.abs(t).max() > max_coordinate_m):
        return f"its translation {' '.join(f'{v:.3g}' for v in t)} m is no sensor's (at most {max_coordinate_m:g} m)"
    return None

