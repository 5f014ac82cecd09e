"""The one scene model every loader produces: rooms with points, colours and classes."""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

#: The 13 S3DIS object classes, in the dataset's order; a point's ``labels`` value indexes it.
S3DIS_CLASSES: tuple[str, ...] = (
    "ceiling", "floor", "wall", "beam", "column", "window", "door",
    "table", "chair", "sofa", "bookcase", "board", "clutter",
)
CLASS_INDEX = {name: i for i, name in enumerate(S3DIS_CLASSES)}
UNKNOWN_CLASS = -1  #: label of a point whose class is not known

#: Room types of S3DIS (and of panav's synthetic buildings).
ROOM_TYPES: tuple[str, ...] = (
    "office", "conferenceRoom", "hallway", "WC", "lobby", "storage", "pantry",
    "lounge", "copyRoom", "openspace", "auditorium",
)

#: Type of a room whose use is not known (``--rooms auto`` before ``panav label``).
UNKNOWN_ROOM_TYPE = "room"

_NAME_RE = re.compile(r"^(?P<type>.+?)_(?P<n>\d+)$")


def room_type_from_name(name: str) -> str:
    """Room type of an S3DIS-style room name: ``office_12`` -> ``office``.

    A name without a numeric suffix is its own type.
    """
    m = _NAME_RE.match(name)
    return m.group("type") if m else name


def class_from_name(name: str) -> int:
    """Object class index of an S3DIS annotation name (``chair_3`` -> 8); -1 if unknown."""
    return CLASS_INDEX.get(room_type_from_name(name), UNKNOWN_CLASS)


@dataclass(frozen=True)
class Room:
    """One room's points.

    Attributes
    ----------
    name : str
        S3DIS-style name, e.g. ``office_3``.
    type : str
        Room type, e.g. ``office`` (parsed from the name unless given).
    points : ndarray of float32, shape (N, 3)
        x, y, z [m] in the scan's frame.
    colors : ndarray of uint8, shape (N, 3)
        r, g, b (0-255).
    labels : ndarray of int8, shape (N,), or None
        Object class per point (index into :data:`S3DIS_CLASSES`, -1 unknown).
    """

    name: str
    type: str
    points: np.ndarray
    colors: np.ndarray
    labels: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.points)
        if self.points.shape != (n, 3) or self.colors.shape != (n, 3):
            raise ValueError(f"room {self.name}: points/colors must be (N, 3), got "
                             f"{self.points.shape} and {self.colors.shape}")
        if self.labels is not None and self.labels.shape != (n,):
            raise ValueError(f"room {self.name}: labels must be (N,), got {self.labels.shape}")

    @property
    def n_points(self) -> int:
        return int(len(self.points))


@dataclass(frozen=True)
class Scene:
    """A building (one S3DIS area, one .mat area, or one scan) as rooms of points.

    Attributes
    ----------
    name : str
        Area name, e.g. ``Area_3``.
    rooms : tuple of Room
        In a stable order (sorted by name for S3DIS).
    source : str
        Where it came from (path) and in which format.
    unassigned_points : int
        Points of a scan that fell in no room (own scans only).
    malformed_rows : int
        Rows skipped while reading (all files).
    meta : dict
    offset_m : tuple of float
        (x, y, z) [m]: scan frame = points + this. Non-zero for georeferenced scans,
        shifted to a local origin so that float32 points keep their millimetres.
    """

    name: str
    rooms: tuple[Room, ...]
    source: str = ""
    unassigned_points: int = 0
    malformed_rows: int = 0
    meta: dict = field(default_factory=dict)
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m] scan frame = points + this (georeferenced scans)

    @property
    def n_points(self) -> int:
        return int(sum(r.n_points for r in self.rooms))

    def all_points(self) -> np.ndarray:
        """Every room's points in one array (float32 (N, 3) [m]; no copy for a one-room scene)."""
        return np.concatenate([r.points for r in self.rooms]) if len(self.rooms) > 1 else self.rooms[0].points

    def room_names(self) -> list[str]:
        return [r.name for r in self.rooms]
