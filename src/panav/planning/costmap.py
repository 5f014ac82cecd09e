"""The planning costmap: each concern a separate layer over one grid (as Nav2's costmap_2d).

* static layer: traversable cells cost :data:`FREE_COST`, the rest :data:`LETHAL`;
* inflation layer: cells closer than the robot radius to an obstacle become lethal;
* centre layer: an extra cost that falls off linearly from the inflated edge to
  ``centre_range_m`` away, so paths keep to the middle of corridors and doors.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .astar import FREE_COST

LETHAL = np.inf  #: cost of a blocked cell
robot_radius_default = 0.2  # [m] obstacles inflated by this
centre_weight_default = 1.0  # extra cost at the inflated edge (x FREE_COST)
centre_range_default = 0.6  # [m] from the inflated edge, where the extra cost reaches 0


@dataclass(frozen=True)
class CostmapParams:
    """Costmap options (metres)."""

    robot_radius_m: float = robot_radius_default
    centre_weight: float = centre_weight_default
    centre_range_m: float = centre_range_default

    def validate(self) -> None:
        from ..errors import check_number

        check_number("--robot-radius", self.robot_radius_m, lo=0.0, hi=10.0, unit="m")
        check_number("--centre-weight", self.centre_weight, lo=0.0, hi=1000.0)
        check_number("--centre-range", self.centre_range_m, lo=0.0, hi=100.0, unit="m")


@dataclass(frozen=True)
class Costmap:
    """Per-cell cost of entering a cell.

    Attributes
    ----------
    cost : ndarray of float32, shape (H, W)
        >= FREE_COST, or LETHAL.
    clearance_m : ndarray of float32, shape (H, W)
        Distance to the nearest non-traversable cell [m] (0 on obstacles).
    params : CostmapParams
    """

    cost: np.ndarray
    clearance_m: np.ndarray
    params: CostmapParams

    @property
    def free(self) -> np.ndarray:
        return np.isfinite(self.cost)


def clearance_layer(traversable: np.ndarray, resolution: float) -> np.ndarray:
    """Euclidean distance [m] (float32 (H, W)) from each cell to the nearest blocked cell."""
    return (ndimage.distance_transform_edt(traversable) * resolution).astype(np.float32)


def build_costmap(traversable: np.ndarray, resolution: float, *, robot_radius_m: float = robot_radius_default,
                  centre_weight: float = centre_weight_default,
                  centre_range_m: float = centre_range_default) -> Costmap:
    """Stack the static, inflation and centre layers.

    Parameters
    ----------
    traversable : ndarray of bool, shape (H, W)
    resolution : float
        Cell side [m].
    robot_radius_m : float, keyword-only
        Cells whose clearance is below this [m] are lethal (0 disables inflation).
    centre_weight : float, keyword-only
        Extra cost at the inflated edge (0 disables the centre preference).
    centre_range_m : float, keyword-only
        Distance [m] beyond the inflated edge at which the extra cost reaches zero.
    """
    params = CostmapParams(robot_radius_m, centre_weight, centre_range_m)
    params.validate()
    clearance = clearance_layer(traversable, resolution)
    cost = np.full(traversable.shape, FREE_COST, dtype=np.float32)  # static layer
    if centre_weight > 0 and centre_range_m > 0:  # centre layer
        beyond = clearance - np.float32(robot_radius_m)
        extra = np.clip(1.0 - beyond / np.float32(centre_range_m), 0.0, 1.0) * np.float32(centre_weight)
        cost += extra.astype(np.float32)
    # a free cell's clearance is at least half a cell; inflation keeps cells >= the radius
    lethal = ~traversable | (clearance < max(robot_radius_m, 0.5 * resolution))
    cost[lethal] = LETHAL  # inflation layer (on top of the static obstacles)
    return Costmap(cost, clearance, params)
