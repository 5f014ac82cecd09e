"""A user's own scan (PLY or LAS/LAZ) plus a hand-drawn room annotation file.

The rooms file (YAML or JSON) is ``rooms: [{name, type, polygon: [[x, y], ...]}]`` in
metres, in the scan's frame. A point inside a polygon belongs to that room (the first
in file order when polygons overlap); a point outside every polygon but within
``tolerance_m`` of one goes to the nearest; the rest are left unassigned and counted.
A per-point room label field (``room_id``, ``room`` or ``label``), when present, is used
instead of the polygons: label k is the k-th room of the rooms file (-1: none).
"""
from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .._io import load_structured
from ..errors import DataFormatError, EmptyDataError, InputError, PanavWarning, UnassignedPointsWarning
from .raw import RawCloud, intensity_to_grey, max_coordinate_m, z_up
from .scene import Room, Scene, room_type_from_name

ROOM_LABEL_FIELDS = ("room_id", "room")  #: per-point fields read as the room of each point without being asked
INTEGER_KINDS = "iub"  # a room field holds whole numbers
_EDGE_SAMPLE_M = 0.01  # [m] spacing of boundary samples for the tolerance test


@dataclass(frozen=True)
class RoomPolygon:
    """A hand-drawn room outline.

    Attributes
    ----------
    name, type : str
    polygon : ndarray of float64, shape (K, 2)
        Vertices [m], scan frame, open ring (first vertex not repeated).
    """

    name: str
    type: str
    polygon: np.ndarray


max_polygon_vertices = 20_000  # a room outline has tens of corners; the crossing test stays within seconds
closed_ring_tolerance_m = 1e-6  # [m] a last vertex this close to the first closes the ring (absolute)
_NAME_RE = __import__("re").compile(r"^[A-Za-z][A-Za-z0-9_.-]{0,63}$")


def load_rooms_file(path: str | os.PathLike) -> list[RoomPolygon]:
    """Read ``rooms: [{name, type, polygon}]`` (YAML or JSON) and check every entry.

    Names must be S3DIS-like words (``office_3``); a type outside the S3DIS set is kept
    with a warning; a polygon needs >= 3 finite vertices within 1e7 m, a non-zero area,
    no crossing edges, and must differ from every other room's.

    Raises
    ------
    DataFormatError, EmptyDataError
    """
    import warnings

    from ..errors import PanavWarning
    from .scene import ROOM_TYPES, UNKNOWN_ROOM_TYPE

    data = load_structured(path)
    if not isinstance(data, dict) or not isinstance(data.get("rooms"), list):
        raise DataFormatError(f"{path}: expected a mapping with a 'rooms' list")
    out, seen, shapes = [], set(), {}
    for i, r in enumerate(data["rooms"]):
        if not isinstance(r, dict) or not isinstance(r.get("name"), str) or not _NAME_RE.match(r["name"]):
            got = r.get("name") if isinstance(r, dict) else r
            raise DataFormatError(f"{path}: room #{i + 1} needs a name like office_3 (letters, digits, _ . -), "
                                  f"got {got!r}")
        name = r["name"]
        if name in seen:
            raise DataFormatError(f"{path}: room {name} is listed twice")
        seen.add(name)
        rtype = r.get("type") or room_type_from_name(name)
        if not isinstance(rtype, str):
            raise DataFormatError(f"{path}: room {name}: type must be a word, got {rtype!r}")
        if rtype not in ROOM_TYPES and rtype != UNKNOWN_ROOM_TYPE:
            warnings.warn(f"{path}: room {name} has the type '{rtype}', not an S3DIS type "
                          f"({', '.join(ROOM_TYPES)}); kept as given", PanavWarning, stacklevel=2)
        poly = r.get("polygon")
        try:
            arr = np.asarray(poly, dtype=np.float64)
        except (TypeError, ValueError):
            arr = np.empty((0,))
        if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 3 or not np.isfinite(arr).all() \
                or np.abs(arr).max() >= max_coordinate_m:
            raise DataFormatError(f"{path}: room {name}: polygon must be >= 3 [x, y] pairs of finite metres "
                                  f"(|x|, |y| < {max_coordinate_m:g})")
        if len(arr) > max_polygon_vertices:
            raise DataFormatError(f"{path}: room {name}: polygon of {len(arr):,} vertices (at most "
                                  f"{max_polygon_vertices:,})", hint="a room outline needs tens of corners: simplify it")
        if np.all(np.abs(arr[0] - arr[-1]) <= closed_ring_tolerance_m):  # absolute: UTM coordinates are 1e6 m
            arr = arr[:-1]
        from .._geometry import self_intersects  # numba's: imported when a rooms file is read, not at start

        if self_intersects(arr):
            raise DataFormatError(f"{path}: room {name}: polygon edges cross each other",
                                  hint="list the corners in order round the room")
        x, y = arr[:, 0], arr[:, 1]
        area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
        if len(arr) < 3 or area < 1e-4:
            raise DataFormatError(f"{path}: room {name}: polygon has no area")
        key = tuple(sorted(map(tuple, np.round(arr, 3).tolist())))
        if key in shapes:
            raise DataFormatError(f"{path}: rooms {shapes[key]} and {name} have the same polygon")
        shapes[key] = name
        out.append(RoomPolygon(name, rtype, arr))
    if not out:
        raise EmptyDataError(f"{path}: no rooms")
    return out


def format_rooms_file(rooms: list[RoomPolygon], *, header: str = "", comments: dict[str, str] | None = None) -> str:
    """The text of a rooms file (YAML, the ``--rooms`` format) listing ``rooms``.

    One block per room (``- name:``, ``type:``, ``polygon:`` on one line, metres, 3
    decimals), so that names and types are easy to edit by hand; ``comments`` (room name
    -> text) go on a ``#`` line above the room's type. Read back by :func:`load_rooms_file`.
    """
    lines = [f"# {h}".rstrip() for h in header.splitlines()] if header else []
    lines.append("rooms:")
    for r in rooms:
        lines.append(f"- name: {r.name}")
        for c in (comments or {}).get(r.name, "").splitlines():
            lines.append(f"  # {c}".rstrip())
        lines.append(f"  type: {r.type}")
        pts = ", ".join(f"[{x:.3f}, {y:.3f}]" for x, y in np.asarray(r.polygon, np.float64))
        lines.append(f"  polygon: [{pts}]")
    return "\n".join(lines) + "\n"


_BLOCK_RE = __import__("re").compile(r"""^\s*-\s*name:\s*["']?([A-Za-z][A-Za-z0-9_.-]*)["']?\s*(#.*)?$""")
_TYPE_RE = __import__("re").compile(r"""^(\s+)type:\s*["']?([^"'#\s]*)["']?\s*(#.*)?$""")
LABEL_COMMENT = "panav label"  #: comment lines panav writes above a type it set (replaced on the next labelling)


def retype_rooms_file(text: str, changes: dict[str, tuple[str, str]]) -> str:
    """The rooms file ``text`` with the types of some rooms changed, everything else kept.

    ``changes``: room name -> (new type, comment). The comment goes on ``# panav label:``
    lines above the type (earlier such lines of that room are replaced); the user's own
    comments, order and formatting stay as they were.

    Raises
    ------
    DataFormatError
        A room to change is not a ``- name:`` block of the file (it was reformatted).
    """
    lines = text.splitlines()
    out: list[str] = []
    current = None
    seen = set()
    i = 0
    while i < len(lines):
        line = lines[i]
        m = _BLOCK_RE.match(line)
        if m:
            current = m.group(1)
            out.append(line)
            if current in changes:  # a block with no type line gets one right after its name
                j = i + 1
                has_type = False
                while j < len(lines) and not _BLOCK_RE.match(lines[j]) and not lines[j].startswith("rooms"):
                    if _TYPE_RE.match(lines[j]):
                        has_type = True
                        break
                    j += 1
                if not has_type:
                    new, comment = changes[current]
                    out += [f"  # {LABEL_COMMENT}: {c}".rstrip() for c in comment.splitlines()] + [f"  type: {new}"]
                    seen.add(current)
            i += 1
            continue
        t = _TYPE_RE.match(line)
        if t and current in changes and current not in seen:
            new, comment = changes[current]
            while out and out[-1].strip().startswith(f"# {LABEL_COMMENT}"):
                out.pop()
            indent = t.group(1)
            out += [f"{indent}# {LABEL_COMMENT}: {c}".rstrip() for c in comment.splitlines()]
            out.append(f"{indent}type: {new}")
            seen.add(current)
            i += 1
            continue
        out.append(line)
        i += 1
    missing = sorted(set(changes) - seen)
    if missing:
        raise DataFormatError(f"rooms file: cannot find the '- name: {missing[0]}' block to change its type",
                              hint="keep one '- name:' block per room (as panav writes it), or set the types by hand")
    return "\n".join(out) + "\n"


def points_in_polygon(xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd test: which points (N, 2) [m] lie inside ``polygon`` (K, 2) [m]."""
    x, y = xy[:, 0], xy[:, 1]
    inside = np.zeros(len(xy), dtype=bool)
    px, py = polygon[:, 0], polygon[:, 1]
    qx, qy = np.roll(px, -1), np.roll(py, -1)
    for ax, ay, bx, by in zip(px, py, qx, qy):  # loop over edges, vectorised over points
        crosses = (ay > y) != (by > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = ax + (y - ay) * (bx - ax) / (by - ay)
        inside ^= crosses & (x < xint)
    return inside


def _boundary_samples(polygon: np.ndarray) -> np.ndarray:
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    seg = np.linalg.norm(b - a, axis=1)
    k = np.maximum(1, np.ceil(seg / _EDGE_SAMPLE_M).astype(int))
    t = np.concatenate([np.arange(n) / n for n in k])
    idx = np.repeat(np.arange(len(a)), k)
    return a[idx] + (b[idx] - a[idx]) * t[:, None]


def assign_rooms(xy: np.ndarray, rooms: list[RoomPolygon], *, tolerance_m: float = 0.25) -> np.ndarray:
    """Room index per point (-1 none).

    Parameters
    ----------
    xy : ndarray of float, shape (N, 2)
        [m], scan frame.
    rooms : list of RoomPolygon
    tolerance_m : float, keyword-only
        A point outside every polygon but within this distance [m] of one goes to the
        nearest.

    Returns
    -------
    ndarray of int32, shape (N,)
    """
    label = np.full(len(xy), -1, dtype=np.int32)
    for k, room in enumerate(rooms):  # loop over rooms; vectorised over the points in its bbox
        lo, hi = room.polygon.min(axis=0), room.polygon.max(axis=0)
        cand = np.flatnonzero((label < 0) & (xy[:, 0] >= lo[0]) & (xy[:, 0] <= hi[0])
                              & (xy[:, 1] >= lo[1]) & (xy[:, 1] <= hi[1]))
        if cand.size:
            label[cand[points_in_polygon(xy[cand], room.polygon)]] = k
    rest = np.flatnonzero(label < 0)
    if rest.size and tolerance_m > 0:
        samples = [_boundary_samples(r.polygon) for r in rooms]
        owner = np.concatenate([np.full(len(s), k, np.int32) for k, s in enumerate(samples)])
        from scipy.spatial import cKDTree  # scipy.spatial: 0.2 s to import, wanted only here

        tree = cKDTree(np.concatenate(samples))
        dist, idx = tree.query(xy[rest], distance_upper_bound=tolerance_m + _EDGE_SAMPLE_M, workers=-1)
        hit = np.isfinite(dist) & (dist <= tolerance_m)
        label[rest[hit]] = owner[idx[hit]]
    return label


def _read_ply(path: Path) -> RawCloud:
    from plyfile import PlyData

    try:
        ply = PlyData.read(str(path))
        v = ply["vertex"].data
    except Exception as exc:
        raise DataFormatError(f"{path}: not a readable PLY point cloud ({exc})") from exc
    names = v.dtype.names or ()
    if not {"x", "y", "z"} <= set(names):
        raise DataFormatError(f"{path}: PLY vertices have no x, y, z")
    xyz = np.column_stack([v["x"], v["y"], v["z"]]).astype(np.float64)
    rgb = None
    for trio in (("red", "green", "blue"), ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue")):
        if set(trio) <= set(names):
            rgb = np.column_stack([v[c] for c in trio])
            break
    key = next((k for k in ("intensity", "scalar_intensity", "scalar_Intensity", "Intensity") if k in names), None)
    intensity = None if key is None else np.asarray(v[key], np.float64)
    fields = {f: v[f] for f in names if f not in ("x", "y", "z", key) and np.asarray(v[f]).dtype.kind in INTEGER_KINDS}
    return RawCloud(xyz, rgb, intensity, fields)


def _read_las(path: Path) -> RawCloud:
    try:
        import laspy
    except ImportError as exc:
        raise InputError("reading LAS/LAZ needs laspy", hint="pip install 'panav[las]'") from exc
    try:
        las = laspy.read(str(path))
    except Exception as exc:
        why = str(exc).strip() or type(exc).__name__
        raise DataFormatError(f"{path}: not a readable LAS/LAZ file ({why[:200]})",
                              hint="a header whose point count does not match the data (a truncated copy?), or "
                                   "not LAS at all") from None
    xyz = np.column_stack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)]).astype(np.float64)
    said = int(getattr(las.header, "point_count", len(xyz)))
    if said != len(xyz):  # laspy reads what is there and logs; panav says it, with the numbers
        from ..errors import MalformedRowsWarning

        warnings.warn(MalformedRowsWarning(f"{path.name}: the header says {said:,} points, the file holds "
                                           f"{len(xyz):,} (a truncated copy?); {len(xyz):,} read"), stacklevel=3)
    dims = set(las.point_format.dimension_names)
    rgb = np.column_stack([las.red, las.green, las.blue]).astype(np.int64) if {"red", "green", "blue"} <= dims else None
    if rgb is not None and not rgb.any():  # a colour format whose colours were never filled (all zero)
        rgb = None
    intensity = np.asarray(las.intensity, np.float64) if "intensity" in dims else None
    if intensity is not None and not intensity.any():
        intensity = None
    standard = {"X", "Y", "Z", "x", "y", "z", "intensity", "return_number", "number_of_returns", "scan_direction_flag",
                "edge_of_flight_line", "synthetic", "key_point", "withheld", "overlap", "scanner_channel",
                "scan_angle_rank", "scan_angle", "user_data", "point_source_id", "gps_time", "red", "green", "blue",
                "nir", "classification_flags"}
    fields = {f: las[f] for f in dims if f not in standard}
    return RawCloud(xyz, rgb, intensity, fields, las_crs(las))


_WKT_EPSG = __import__("re").compile(r'AUTHORITY\[\s*"EPSG"\s*,\s*"?(\d{4,6})"?\s*\]', __import__("re").I)


def las_crs(las) -> str | None:
    """The coordinate reference system a LAS header declares, as ``EPSG:<code>``, or None.

    From the GeoTIFF keys (ProjectedCSTypeGeoKey, else GeographicTypeGeoKey) or the WKT record's
    outermost EPSG authority; a header that declares none, or a user-defined code, gives None.
    """
    from laspy.vlrs.known import GeoKeyDirectoryVlr, WktCoordinateSystemVlr

    vlrs = [*getattr(las.header, "vlrs", ()), *(getattr(las, "evlrs", None) or ())]
    for want in (3072, 2048):  # projected, then geographic
        for v in vlrs:
            if isinstance(v, GeoKeyDirectoryVlr):
                for key in v.geo_keys:
                    if key.id == want and 1024 <= int(key.value_offset) < 32767:
                        return f"EPSG:{int(key.value_offset)}"
    for v in vlrs:
        if isinstance(v, WktCoordinateSystemVlr):
            text = v.string if isinstance(v.string, str) else bytes(v.string).decode("utf-8", "replace")
            codes = _WKT_EPSG.findall(text)
            if codes:
                return f"EPSG:{codes[-1]}"
    return None


def _room_field(path: Path, fields: dict, asked: str | None) -> tuple[str | None, np.ndarray | None]:
    """The per-point field that may hold each point's room: the one asked for (InputError when the scan has
    none of that name), else ``room_id`` or ``room``; (name, int64 (N,) values) or (None, None)."""
    if asked is not None:
        if asked not in fields:
            raise InputError(f"{path.name} has no per-point integer field '{asked}'",
                             hint=f"its fields: {', '.join(sorted(fields)) or 'none'}")
        return asked, np.asarray(fields[asked]).astype(np.int64)
    name = next((f for f in ROOM_LABEL_FIELDS if f in fields), None)
    return (name, np.asarray(fields[name]).astype(np.int64)) if name else (None, None)


max_room_labels = 100_000  # different values of a per-point room field (a building has hundreds of rooms)
field_agreement_min = 0.9  # share of the polygon-assigned points whose room field agrees, for the field to be used


def _to_uint8(rgb: np.ndarray) -> np.ndarray:
    rgb = np.asarray(rgb)
    if rgb.dtype.kind == "f" and rgb.size and np.nanmax(rgb) <= 1.0:
        rgb = rgb * 255.0
    elif rgb.size and rgb.max() > 255:  # 16-bit colours (LAS)
        rgb = rgb / 257.0
    return np.clip(np.nan_to_num(rgb), 0, 255).round().astype(np.uint8)


far_coordinate_m = 1e4  # [m] scans with coordinates beyond this (UTM, state planes) are shifted to a local origin
offset_rounding_m = 100.0  # [m] the local origin is a round number of this many metres


def local_offset(xyz: np.ndarray) -> np.ndarray:
    """The shift [m] (float64 (3,)) that brings a georeferenced scan near zero, or zeros.

    Each axis whose median |coordinate| exceeds :data:`far_coordinate_m` is shifted by
    its median rounded to :data:`offset_rounding_m`; float32 keeps millimetres only
    within about 16 km of zero (at 5,000,000 m its step is 0.5 m).
    """
    finite = xyz[np.isfinite(xyz).all(axis=1)]
    if finite.size == 0:
        return np.zeros(3)
    med = np.median(finite[:: max(1, len(finite) // 200_000)], axis=0)
    return np.where(np.abs(med) > far_coordinate_m, np.round(med / offset_rounding_m) * offset_rounding_m, 0.0)


def split_scene(scene: Scene, rooms: list[RoomPolygon], *, tolerance_m: float = 0.25, name: str | None = None,
                known: np.ndarray | None = None) -> Scene:
    """The points of ``scene`` (all its rooms together) split into the given rooms.

    Polygons are in the scan's frame (:attr:`Scene.offset_m` is subtracted first).
    ``known`` (int32 (N,), -1 unknown): room indices already known for some points (a
    label raster's); only the others are tested against the polygons.
    Points in no room are dropped and counted (``unassigned_points``, with a warning);
    rooms with no point are named in a warning and left out.
    """
    whole = merge_rooms(scene).rooms[0]  # no copy when the scene is one room already
    xyz, rgb, labels = whole.points, whole.colors, whole.labels
    off = np.asarray(scene.offset_m[:2], np.float64)
    local = [RoomPolygon(p.name, p.type, p.polygon - off) for p in rooms]
    if known is None:
        label = assign_rooms(xyz[:, :2].astype(np.float64), local, tolerance_m=tolerance_m)
    else:
        label = np.asarray(known, np.int32).copy()
        rest = np.flatnonzero(label < 0)
        if rest.size:
            label[rest] = assign_rooms(xyz[rest, :2].astype(np.float64), local, tolerance_m=tolerance_m)
    return _rooms_from_labels(name or scene.name, xyz, rgb, labels, label, [(p.name, p.type) for p in rooms],
                              source=scene.source, tolerance_m=tolerance_m, offset_m=scene.offset_m)


def _rooms_from_labels(name, xyz, rgb8, cls, label, names, *, source, tolerance_m, offset_m, skipped=0) -> Scene:
    order = np.argsort(label, kind="stable")
    bounds = np.searchsorted(label[order], np.arange(len(names) + 1))
    room_list = []
    for k, (rname, rtype) in enumerate(names):  # loop over rooms
        idx = order[bounds[k]:bounds[k + 1]]
        if idx.size:
            room_list.append(Room(rname, rtype, xyz[idx], rgb8[idx], None if cls is None else cls[idx]))
    unassigned = int((label < 0).sum()) - skipped
    if not room_list:
        raise EmptyDataError(f"{name}: no point falls in any room", hint="check that the rooms file uses the scan's frame")
    if unassigned > 0:
        warnings.warn(UnassignedPointsWarning(
            f"{name}: {unassigned} of {len(label)} points ({100 * unassigned / len(label):.1f}%) "
            f"fall in no room (beyond {tolerance_m} m of every polygon) and are left out"), stacklevel=3)
    empty = [n for (n, _), k in zip(names, range(len(names))) if bounds[k] == bounds[k + 1]]
    if empty:
        shown = ", ".join(empty[:10]) + (f" and {len(empty) - 10:,} more" if len(empty) > 10 else "")
        warnings.warn(UnassignedPointsWarning(f"{name}: rooms with no points: {shown}"), stacklevel=3)
    return Scene(name=name, rooms=tuple(room_list), source=source, unassigned_points=unassigned,
                 offset_m=tuple(float(v) for v in offset_m))


def merge_rooms(scene: Scene, *, name: str = "scan") -> Scene:
    """The scene as one room of every point (``type`` 'unknown'): the input of :func:`panav.maps.segment_free_space`."""
    if len(scene.rooms) == 1 and scene.rooms[0].name == name:
        return scene
    labels = None
    if all(r.labels is not None for r in scene.rooms):
        labels = np.concatenate([r.labels for r in scene.rooms])
    room = Room(name, "unknown", np.concatenate([r.points for r in scene.rooms]),
                np.concatenate([r.colors for r in scene.rooms]), labels)
    return Scene(scene.name, (room,), scene.source, 0, scene.malformed_rows, dict(scene.meta), scene.offset_m)


SCAN_SUFFIXES = {".ply": "ply", ".las": "las", ".laz": "las", ".pcd": "pcd", ".e57": "e57", ".obj": "mesh",
                 ".glb": "mesh", ".gltf": "mesh"}  #: a scan file's format by suffix (a .ply with faces is a mesh)
COLOUR_SOURCES = ("rgb", "intensity", "none")  #: what a scan's top-view colours come from (``Scene.meta['colour']``)


class ScanNoteWarning(PanavWarning):
    """What a reader did to a file that the user should know (a viewpoint applied, a mesh sampled, points skipped)."""


def scan_format(path: str | os.PathLike) -> str | None:
    """The scan format of a file by its suffix (``ply``, ``las``, ``pcd``, ``e57``, ``mesh``), or None."""
    path = Path(path)
    fmt = SCAN_SUFFIXES.get(path.suffix.lower())
    if fmt == "ply" and path.is_file():
        from .mesh import ply_has_faces

        if ply_has_faces(path):
            return "mesh"
    return fmt


def read_cloud(path: str | os.PathLike, fmt: str, *, spacing_m: float | None = None,
               up: str | None = None) -> RawCloud:
    """The points of a scan file of format ``fmt`` (``ply``, ``las``, ``pcd``, ``e57``, ``mesh``) as stored.

    ``spacing_m`` [m]: the sample spacing of a mesh (default :data:`panav.ingest.mesh.spacing_default`); ``up``:
    the axis that is up in the file (x, y or z; the cloud is turned so that it is z).
    """
    path = Path(path)
    if up is not None and up not in ("x", "y", "z"):
        raise InputError(f"--up must be x, y or z, got {up!r}")
    if fmt == "mesh":
        from .mesh import read_mesh, spacing_default

        return read_mesh(path, spacing_m=spacing_m or spacing_default, up=up)
    cloud = _read_cloud(path, fmt)
    if up in ("x", "y"):
        cloud.xyz = z_up(cloud.xyz, "xyz".index(up))
        cloud.notes.append(f"{path.name}: --up {up}: turned {up}-up to z-up")
    return cloud


def _read_cloud(path: Path, fmt: str) -> RawCloud:
    if fmt == "ply":
        return _read_ply(path)
    if fmt == "las":
        return _read_las(path)
    if fmt == "pcd":
        from .pcd import read_pcd

        return read_pcd(path)
    if fmt == "e57":
        from .e57 import read_e57

        return read_e57(path)
    raise InputError(f"unknown scan format: {path.name}",
                     hint=f"use {', '.join(sorted(SCAN_SUFFIXES))}, or --format")


def scan_colours(cloud: RawCloud) -> tuple[np.ndarray, str]:
    """uint8 (N, 3) colours of a cloud and where they come from (:data:`COLOUR_SOURCES`).

    The file's colour; without it, its intensity as grey (robustly normalised, see
    :func:`panav.ingest.raw.intensity_to_grey`); without either, mid grey ('none': the
    maps draw the top view from heights instead).
    """
    if cloud.rgb is not None:
        return _to_uint8(cloud.rgb), "rgb"
    if cloud.intensity is not None:
        return intensity_to_grey(cloud.intensity), "intensity"
    return np.full((len(cloud.xyz), 3), 128, np.uint8), "none"


def load_scan(path: str | os.PathLike, *, rooms: str | os.PathLike | list[RoomPolygon] | None = None,
              fmt: str = "auto", tolerance_m: float = 0.25, room_field: str | None = None,
              spacing_m: float | None = None, up: str | None = None) -> Scene:
    """Load a scan (PLY, LAS/LAZ, PCD, E57 or a mesh) and split it into rooms (``up``: the file's up axis, see
    :func:`read_cloud`).

    Parameters
    ----------
    path : path-like
        ``.ply``, ``.las``, ``.laz``, ``.pcd``, ``.e57``, ``.obj``, ``.glb`` or ``.gltf``
        (a ``.ply`` with faces is a mesh).
    rooms : path-like, list of RoomPolygon or 'auto', keyword-only
        The room annotation file (polygons in the scan's frame). Required unless the
        scan has a per-point room label; ``'auto'`` returns every point as one room
        (to be segmented, see :func:`panav.maps.segment_free_space`).
    fmt : {'auto', 'ply', 'las', 'pcd', 'e57', 'mesh'}, keyword-only
    tolerance_m : float, keyword-only
        See :func:`assign_rooms` [m].
    room_field : str, optional, keyword-only
        A per-point integer field holding each point's room (0, 1, ...; numbered as the rooms
        file lists them when one is given). Without it, a field named ``room_id`` or ``room``
        is used only when there is no rooms file, and any other field (a semantic class, a
        ``label``) never: a warning says which was used or left out.
    spacing_m : float, optional, keyword-only
        Sample spacing of a mesh [m].

    Returns
    -------
    Scene
        Points are float32 in a local frame: scan = local + ``offset_m`` (zero unless the
        scan's coordinates are georeferenced, see :func:`local_offset`).
        ``unassigned_points`` counts the points in no room (a warning says how many).
        ``meta['colour']`` says where the colours come from (:data:`COLOUR_SOURCES`).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such file: {path}")
    fmt = fmt if fmt != "auto" else (scan_format(path) or "")
    cloud = read_cloud(path, fmt, spacing_m=spacing_m, up=up)
    for note in cloud.notes:
        warnings.warn(ScanNoteWarning(note), stacklevel=2)
    xyz, fields = cloud.xyz, cloud.fields
    rgb8, colour = scan_colours(cloud)
    meta = {"colour": colour, "kind": cloud.kind}
    if cloud.crs:
        meta["crs"] = cloud.crs
    if cloud.no_return:
        meta["no_return_points"] = cloud.no_return
    auto = isinstance(rooms, str) and rooms == "auto"
    polys = None if auto else load_rooms_file(rooms) if isinstance(rooms, (str, os.PathLike)) else rooms
    field, label = (None, None) if auto else _room_field(path, fields, room_field)
    with np.errstate(invalid="ignore"):
        ok = (np.abs(xyz) < max_coordinate_m).all(axis=1)  # (False for NaN)
    bad = int((~ok).sum())
    if not ok.any():
        raise EmptyDataError(f"{path.name}: no point has finite coordinates within {max_coordinate_m:g} m"
                             + (f" ({len(ok):,} read)" if len(ok) else " (the file holds no point)"))
    if bad:  # NaN, infinite or far-off points are malformed rows: skipped and counted, with where they are
        from ..errors import MalformedRowsWarning

        first = np.flatnonzero(~ok)[:5] + 1
        warnings.warn(MalformedRowsWarning(
            f"{path.name}: skipped {bad:,} point(s) with a coordinate that is NaN, infinite or beyond "
            f"{max_coordinate_m:g} m (points {', '.join(map(str, first))}{', ...' if bad > 5 else ''})"), stacklevel=2)
    offset = local_offset(xyz[ok] if bad else xyz)
    if offset.any():  # shifted in float64, before the one cast to float32
        xyz = xyz - offset
    with np.errstate(over="ignore", invalid="ignore"):  # (the skipped points only)
        xyz = xyz.astype(np.float32)
    source = f"{fmt}:{path}"
    if auto:
        keep = np.flatnonzero(ok)
        room = Room("scan", "unknown", xyz[keep], rgb8[keep], None)
        return Scene(name=path.stem, rooms=(room,), source=source, meta=meta,
                     offset_m=tuple(float(v) for v in offset))
    by_poly = None
    if polys and (label is None or room_field is None):  # each point's room by the polygons (local frame), once
        local = [RoomPolygon(p.name, p.type, p.polygon - offset[:2]) for p in polys]
        by_poly = np.full(len(xyz), -1, np.int32)
        by_poly[ok] = assign_rooms(xyz[ok, :2].astype(np.float64), local, tolerance_m=tolerance_m)
    if label is not None and polys is not None and room_field is None:  # a room field beside a rooms file: used
        inside = by_poly >= 0  # only where the two agree
        agree = float(np.mean(label[inside] == by_poly[inside])) if inside.any() else 0.0
        if agree < field_agreement_min:
            warnings.warn(PanavWarning(f"{path.name}: rooms from the rooms file's polygons; the per-point field "
                                       f"'{field}' agrees with them on {100 * agree:.0f}% of the points and is left out "
                                       f"(--room-field {field} uses it)"), stacklevel=2)
            label = None
    if label is not None:
        warnings.warn(PanavWarning(f"{path.name}: rooms from the per-point field '{field}'"
                                   + (" (--room-field)" if room_field else "")), stacklevel=2)
    if label is None:
        if not polys:
            raise InputError(f"{path.name} has no per-point room field and no rooms file",
                             hint="give the rooms with --rooms FILE, let panav find them (--rooms auto), or name a "
                                  f"field with --room-field{' (' + ', '.join(sorted(fields)) + ')' if fields else ''}")
        label = by_poly
        names = [(p.name, p.type) for p in polys]
    else:
        if polys is not None:
            n_lab = int(label.max()) + 1 if label.size else 0
            if n_lab > len(polys):
                raise DataFormatError(f"{path.name}: room label {n_lab - 1} but the rooms file lists {len(polys)} "
                                      "rooms")
            names = [(p.name, p.type) for p in polys]
        else:  # labels are names, not indices: mapped to a dense range (a label of 3e9 is one room, not 3e9)
            values, dense = np.unique(np.where(ok, label, -1), return_inverse=True)
            rooms_v = values[values >= 0]
            if len(rooms_v) > max_room_labels:
                raise DataFormatError(f"{path.name}: the field '{field}' holds {len(rooms_v):,} different room labels "
                                      f"(at most {max_room_labels:,})", hint="is it a room field? --rooms auto finds "
                                                                              "the rooms instead")
            shift = int(values[0] < 0)
            label = np.where(np.where(ok, label, -1) >= 0, dense.astype(np.int64) - shift, -1)
            names = [(f"room_{int(v) + 1}", "room") for v in rooms_v]
    label = np.where(ok, label, -1)
    scene = _rooms_from_labels(path.stem, xyz, rgb8, None, label, names, source=source, tolerance_m=tolerance_m,
                              offset_m=offset, skipped=bad)
    return replace(scene, meta={**scene.meta, **meta}) if meta else scene
