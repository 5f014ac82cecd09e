"""The map grid and its frame (the Nav2 map_server convention).

Arrays are stored image-style: row 0 is the north edge (largest y). ``origin_m`` is
the world (x, y) of the lower-left corner of the grid. Cell (r, c) has its centre at
``x = ox + (c + 0.5) * res`` and ``y = oy + (H - 1 - r + 0.5) * res``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class Grid:
    """A regular 2-D grid in the map frame.

    Attributes
    ----------
    resolution : float
        Cell side [m].
    origin_m : tuple of float
        World (x, y) of the lower-left corner of the grid [m].
    shape : tuple of int
        (H, W): rows, columns [cells].
    """

    resolution: float
    origin_m: tuple[float, float]
    shape: tuple[int, int]

    def __post_init__(self) -> None:
        if not (self.resolution > 0 and np.isfinite(self.resolution)):
            raise InputError(f"resolution must be > 0 m, got {self.resolution}")
        if self.shape[0] <= 0 or self.shape[1] <= 0:
            raise InputError(f"grid shape must be positive, got {self.shape}")

    @property
    def height(self) -> int:
        return int(self.shape[0])

    @property
    def width(self) -> int:
        return int(self.shape[1])

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the grid's outer edges [m]."""
        ox, oy = self.origin_m
        return (ox, ox + self.width * self.resolution, oy, oy + self.height * self.resolution)

    def world_to_cell(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Cells (row, col) holding world points (x, y) [m].

        Returns int64 arrays of the broadcast shape of ``x`` and ``y``; points off the
        grid give indices outside ``[0, H) x [0, W)`` (check with :meth:`contains`).
        """
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        inv = 1.0 / self.resolution  # multiply, exactly as the compiled map kernels do
        col = np.floor((x - self.origin_m[0]) * inv).astype(np.int64)
        row = self.height - 1 - np.floor((y - self.origin_m[1]) * inv).astype(np.int64)
        return row, col

    def cell_to_world(self, row, col) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) [m] of the centres of cells (row, col) (float64 arrays)."""
        row = np.asarray(row, dtype=np.float64)
        col = np.asarray(col, dtype=np.float64)
        x = self.origin_m[0] + (col + 0.5) * self.resolution
        y = self.origin_m[1] + (self.height - 1 - row + 0.5) * self.resolution
        return x, y

    def contains(self, row, col) -> np.ndarray:
        """Boolean mask: which cells (row, col) lie on the grid."""
        row = np.asarray(row)
        col = np.asarray(col)
        return (row >= 0) & (row < self.height) & (col >= 0) & (col < self.width)

    def to_dict(self) -> dict:
        return {"resolution": float(self.resolution), "origin_m": [float(v) for v in self.origin_m],
                "shape": [int(v) for v in self.shape]}

    @classmethod
    def from_dict(cls, d: dict) -> "Grid":
        try:
            return cls(float(d["resolution"]), (float(d["origin_m"][0]), float(d["origin_m"][1])),
                       (int(d["shape"][0]), int(d["shape"][1])))
        except (KeyError, TypeError, IndexError, ValueError) as exc:
            raise InputError(f"malformed grid description: {d!r}") from exc

    def same_as(self, other: "Grid", *, tol_m: float = 1e-6) -> bool:
        """True when ``other`` describes the same cells (within ``tol_m`` [m])."""
        return (self.shape == other.shape and abs(self.resolution - other.resolution) <= tol_m
                and all(abs(a - b) <= tol_m for a, b in zip(self.origin_m, other.origin_m)))


max_height_span_m = 1000.0  # [m] the bulk of a scan's heights spans less (a building, not a corrupt file)


def distinct(keys: np.ndarray) -> np.ndarray:
    """The distinct values of an integer array, sorted (int64 (K,)): a sort and a neighbour test, several times
    faster than ``np.unique`` on millions of keys."""
    keys = np.sort(np.asarray(keys).ravel())
    return keys[np.r_[True, keys[1:] != keys[:-1]]] if len(keys) else keys


def disk(radius_cells: int) -> np.ndarray:
    """A disc of ``radius_cells`` (at least 1) as a structuring element: bool (2r + 1, 2r + 1), the cells whose
    centre lies within r of the middle one's."""
    r = max(1, int(radius_cells))
    y, x = np.ogrid[-r:r + 1, -r:r + 1]
    return x * x + y * y <= r * r


def label_extents(lab: np.ndarray, n: int) -> np.ndarray:
    """The longer side [cells] of the bounding box of each label 1..n of ``lab`` (int (H, W), 0 none): int64 (n,)
    (compiled, one pass over the grid)."""
    from . import _kernels

    _, _, _, box = _kernels.room_stats((lab - 1).astype(np.int32), n)
    return np.maximum(box[:, 1] - box[:, 0], box[:, 3] - box[:, 2]) + 1


def label_depths(lab: np.ndarray, n: int, mask: np.ndarray) -> np.ndarray:
    """How deep each label 0..n of ``lab`` (int (H, W)) lies in ``mask`` (bool (H, W), holding whole labels): its
    deepest cell's distance to the mask's edge [cells], float64 (n + 1,) (0 for a label outside the mask)."""
    from scipy import ndimage

    depth = np.zeros(n + 1)
    if n and mask.any():  # over the mask's cells only (a label's maximum over the whole grid sorts all of it)
        np.maximum.at(depth, lab[mask], ndimage.distance_transform_edt(mask)[mask])
    return depth


def edge_labels(lab: np.ndarray) -> np.ndarray:
    """The labels (int, sorted, 0 among them when it is there) of a labelled grid's patches that touch its edge."""
    return np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))


def height_bulk(z: np.ndarray) -> tuple[float, float]:
    """The bulk of heights ``z`` [m]: their 0.05 %-99.95 % quantiles, 1 m more either side (InputError when it
    spans more than :data:`max_height_span_m`: no building's, so no histogram of it is drawn)."""
    lo, hi = np.quantile(z, [0.0005, 0.9995]) if len(z) else (0.0, 0.0)
    lo, hi = float(lo) - 1.0, float(hi) + 1.0
    if not hi - lo <= max_height_span_m:
        raise InputError(f"the scan's points spread over {hi - lo:,.0f} m in height: not one building (a corrupt "
                         "file?)", hint="check the file, or crop it to the building")
    return lo, hi


floor_below_max_share = 0.5  # a floor has at most this share of the building's points more than ...
floor_below_m = 0.3  # [m] ... this far below it; a ceiling has the rooms under it
floor_bottom_quantile = 0.002  # the bottom of the walls under a ceiling taken for the floor: this quantile of heights
floor_bottom_band_m = 0.02  # [m] ... refined to the median of the heights this far above it


def floor_under(z: np.ndarray, layer_z: float) -> float:
    """The floor [m] under a horizontal layer found at ``layer_z`` [m] among heights ``z`` [m]: the layer itself
    unless it is a ceiling.

    The floor is found as the lowest strong layer of points; a lidar that sees the ceiling densely and the floor
    hardly (a Livox Mid-360's field rises to 52 deg and drops to only -7 deg) leaves a floor layer no stronger than a
    slice of the walls, and the lowest strong layer is then the ceiling. A ceiling has the rooms under it: when more
    than :data:`floor_below_max_share` of ``z`` lie more than :data:`floor_below_m` below ``layer_z``, the floor is
    the bottom of the walls standing under it (the :data:`floor_bottom_quantile` of the heights below the layer,
    refined to the median of those within :data:`floor_bottom_band_m` above it).

    Parameters
    ----------
    z : ndarray of float, shape (N,)
        Heights of the building's points (its bulk: :func:`height_bulk`) [m].
    layer_z : float
        Height of the layer taken for the floor [m].
    """
    z = np.asarray(z, np.float64)
    under = z[z < layer_z - floor_below_m]
    if len(z) == 0 or len(under) <= floor_below_max_share * len(z):
        return float(layer_z)
    bottom = float(np.quantile(under, floor_bottom_quantile))
    near = under[(under >= bottom) & (under < bottom + floor_bottom_band_m)]
    return float(np.median(near)) if len(near) else bottom
