"""The paper's privacy metric: a Gaussian-modulated distance field and P_risk.

Paper, EXPERIMENTS, "Evaluation Metrics". For an episode with start room s and goal
room g, on the bundle's grid:

* room cells: ``room_id >= 0``;
* domain: the cells of every room except s and g; sensitive cells: the domain cells of
  offices and conference rooms (``sensitive_types``); a room not yet labelled (type ``room``:
  ``--rooms auto`` before ``panav label``) counts as an office, occupied until told otherwise,
  as the privacy rule takes it (:mod:`panav.selection.privacy`);
* d: the Fast Marching distance (``skfmm.distance``, dx = 1 cell) from the sensitive
  cells inside the domain only (cells outside it are masked); d = 0 on sensitive cells;
  domain cells the march cannot reach count as ``max d + 1``;
* sigma = (max d + 1) / sigma_d (the paper's sigma = mu / sigma_d, mu the maximum of
  the distance field that is filled with max + 1 outside the domain);
* G = exp(-d**2 / (2 sigma**2)) in the domain, exp(-sigma_d**2 / 2) outside it (zero in
  practice): highest on and next to offices and meeting rooms;
* P_risk(path) = the sum of G over the path's cells, one term per visit.

When the domain holds no sensitive cell, G is exp(-sigma_d**2 / 2) everywhere.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

SENSITIVE_TYPES = ("office", "conferenceRoom")
sigma_d_default = 15.0  # the paper's scaling factor


@dataclass(frozen=True)
class RiskField:
    """The field of one episode.

    Attributes
    ----------
    G : ndarray of float64, shape (H, W)
        Gaussian-modulated field (dimensionless, in (0, 1]).
    d : ndarray of float64, shape (H, W)
        Fast Marching distance from the sensitive cells [cells]; ``max d + 1`` outside
        the domain.
    sigma : float
        [cells].
    sigma_d : float
    domain : ndarray of bool, shape (H, W)
    sensitive : ndarray of bool, shape (H, W)
    """

    G: np.ndarray
    d: np.ndarray
    sigma: float
    sigma_d: float
    domain: np.ndarray
    sensitive: np.ndarray

    @property
    def outside_value(self) -> float:
        return float(np.exp(-self.sigma_d ** 2 / 2))


def check_risk_options(sensitive_types, sigma_d) -> None:
    """InputError unless ``sigma_d`` is a finite number > 0 and ``sensitive_types`` are S3DIS room types (or
    ``room``, a room not yet labelled)."""
    from ..errors import check_number
    from ..ingest.scene import ROOM_TYPES, UNKNOWN_ROOM_TYPE

    check_number("--sigma-d", sigma_d, lo=0.0, hi=1e4, lo_open=True)
    unknown = [t for t in sensitive_types if t not in ROOM_TYPES and t != UNKNOWN_ROOM_TYPE]
    if unknown or not sensitive_types:
        raise InputError(f"--sensitive takes room types, got {', '.join(unknown) or 'none'}",
                         hint=f"from {', '.join(ROOM_TYPES + (UNKNOWN_ROOM_TYPE,))}")


def risk_field(room_id: np.ndarray, room_types: list[str], start_id: int, goal_id: int, *,
               sensitive_types: tuple[str, ...] = SENSITIVE_TYPES, sigma_d: float = sigma_d_default) -> RiskField:
    """The Gaussian-modulated distance field of one episode.

    Parameters
    ----------
    room_id : ndarray of int32, shape (H, W)
        Room per cell (-1 none), from the map bundle.
    room_types : list of str
        Type of each room id.
    start_id, goal_id : int
        Rooms left out of the domain.
    sensitive_types : tuple of str, keyword-only
        The field's sources; with ``office`` among them, rooms of type ``room`` (not yet labelled) too.
    sigma_d : float, keyword-only
        The scaling factor (sigma = (max d + 1) / sigma_d).
    """
    import skfmm

    from ..ingest.scene import UNKNOWN_ROOM_TYPE

    check_risk_options(sensitive_types, sigma_d)
    types = np.asarray(list(room_types) + ["<none>"], dtype=object)
    as_office = "office" in sensitive_types  # a room not yet labelled is taken for an office
    is_sensitive_room = np.array([t in sensitive_types or (t == UNKNOWN_ROOM_TYPE and as_office) for t in types],
                                 dtype=bool)
    excluded = np.zeros(len(types), dtype=bool)
    excluded[[start_id, goal_id]] = True
    rid = np.where(room_id >= 0, room_id, len(types) - 1)  # -1 -> the "<none>" slot
    domain = (room_id >= 0) & ~excluded[rid]
    sensitive = domain & is_sensitive_room[rid]
    far = float(np.exp(-sigma_d ** 2 / 2))
    if not sensitive.any():
        G = np.full(room_id.shape, far)
        d = np.zeros(room_id.shape)
        return RiskField(G, d, 1.0 / sigma_d, sigma_d, domain, sensitive)
    phi = np.ma.MaskedArray(np.where(sensitive, 0.0, 1.0), mask=~domain)
    dist = skfmm.distance(phi, dx=1.0)
    d = np.ma.filled(dist.astype(np.float64), np.nan)
    d[sensitive] = 0.0
    reachable = domain & np.isfinite(d)
    dmax = float(d[reachable].max())
    d = np.where(reachable, d, dmax + 1.0)  # unreachable domain cells and the outside: max + 1
    sigma = (dmax + 1.0) / sigma_d
    G = np.where(domain, np.exp(-(d * d) / (2.0 * sigma * sigma)), far)
    return RiskField(G, d, sigma, sigma_d, domain, sensitive)


def p_risk(G: np.ndarray, cells: np.ndarray) -> float:
    """P_risk of a path: the sum of G over its cells (K, 2) (row, col), one term per visit."""
    cells = np.asarray(cells)
    if cells.size == 0:
        return 0.0
    return float(G[cells[:, 0], cells[:, 1]].sum())
