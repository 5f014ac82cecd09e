"""The map bundle on disk: ``maps.npz``, ``scene.json`` and pictures.

``MAPDIR/maps.npz``: ``top_view`` (H, W, 3) uint8, ``traversable`` (H, W) bool,
``room_id`` (H, W) int32, ``height`` (H, W) float32 [m above the floor, NaN unobserved].
``MAPDIR/scene.json``: ``version``, ``source``, ``floor_z``, ``grid``, ``rooms``,
``params``, (once the topology is built) ``edges``, and where they apply
``frame_offset_m`` (a georeferenced scan's shift: scan frame = map frame + it),
``segmentation`` (``--rooms auto``) and ``alignment``. ``MAPDIR/rooms.yaml``: the
rooms' polygons in the ``--rooms`` format (own scans).
A bundle is written into a temporary folder and swapped into place when complete.
"""
from __future__ import annotations

import io
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .._io import atomic_dir, write_json_atomic
from ..errors import DataFormatError, InputError
from .grid import Grid
from .metric import MapParams, MetricMaps, RoomInfo

BUNDLE_VERSION = 1
MAPS_FILE = "maps.npz"
SCENE_FILE = "scene.json"
_RECORDS = ("topology_rule", "frame_offset_m", "crs", "segmentation", "alignment", "labels", "input_map",
            "scan")  # typed members of scene.json


@dataclass(frozen=True)
class Edge:
    """A connection between two rooms.

    Attributes
    ----------
    a, b : str
        Room names, a < b.
    kind : str
        'door' (room-hallway), 'junction' (hallway-hallway) or 'given' (from a file).
    gap_m : float or None
        Smallest distance between the two clouds [m].
    portal_m : tuple of float or None
        (x, y) [m] midway between the closest points: where the rooms meet.
    """

    a: str
    b: str
    kind: str
    gap_m: float | None = None
    portal_m: tuple[float, float] | None = None

    def to_dict(self) -> dict:
        return {"a": self.a, "b": self.b, "kind": self.kind,
                "gap_m": None if self.gap_m is None else round(float(self.gap_m), 4),
                "portal_m": None if self.portal_m is None else [round(float(v), 3) for v in self.portal_m]}

    @classmethod
    def from_dict(cls, d) -> "Edge":
        if isinstance(d, (list, tuple)):
            a, b = str(d[0]), str(d[1])
            return cls(min(a, b), max(a, b), "given")
        a, b = str(d["a"]), str(d["b"])
        p = d.get("portal_m")
        return cls(min(a, b), max(a, b), str(d.get("kind", "given")), d.get("gap_m"),
                   None if p is None else (float(p[0]), float(p[1])))


@dataclass(frozen=True)
class MapBundle:
    """Metric maps plus what later stages add: the room graph's edges and the records of scene.json.

    Attributes
    ----------
    maps : MetricMaps
    source : str
        What it was built from (``format:path``).
    edges : tuple of Edge
        The room graph's edges (:mod:`panav.topology`), empty until built.
    topology_rule : str or None
        How the edges were found: ``clouds``, ``free-space`` or ``given``.
    frame_offset_m : tuple of 3 float or None
        A georeferenced scan's shift [m]: scan frame = map frame + this.
    crs : str or None
        The scan frame's coordinate reference system (``EPSG:<code>``: from a LAS header, or ``--crs``).
    segmentation : mapping or None
        ``--rooms auto``'s record (options, regions, passages).
    alignment : mapping or None
        The scan -> robot map transform ``panav align`` stored (``x_m``, ``y_m``, ``yaw_rad``, ...).
    labels : mapping of str to str
        Room types ``panav label`` wrote (room name -> type).
    extra : mapping
        scene.json keys this version does not know (kept as they are when rewritten).
    input_map : mapping or None
        A bundle built from a robot's 2-D map: the map_server YAML's entries
        (:meth:`panav.ingest.gridmap.GridMap.to_dict`); the bundle's grid is that map's, cell for cell.
    scan : mapping or None
        What was found about the scan (:func:`panav.maps.level.scan_record`): where its colours
        come from, its tilt and storeys.
    """

    maps: MetricMaps
    source: str = ""
    edges: tuple[Edge, ...] = ()
    topology_rule: str | None = None
    frame_offset_m: tuple[float, float, float] | None = None
    segmentation: Mapping[str, Any] | None = None
    alignment: Mapping[str, Any] | None = None
    labels: Mapping[str, str] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)
    crs: str | None = None
    input_map: Mapping[str, Any] | None = None
    scan: Mapping[str, Any] | None = None

    def __post_init__(self):  # edges given as scene.json dicts become records
        if any(not isinstance(e, Edge) for e in self.edges):
            object.__setattr__(self, "edges", tuple(e if isinstance(e, Edge) else Edge.from_dict(e)
                                                    for e in self.edges))

    @property
    def grid(self) -> Grid:
        return self.maps.grid

    @property
    def rooms(self) -> tuple[RoomInfo, ...]:
        return self.maps.rooms

    def info(self) -> "BundleInfo":
        """What ``panav info`` shows of this bundle."""
        m = self.maps
        return BundleInfo(self.scene_dict(), self.source, m.grid, m.floor_z, m.rooms, self.edges,
                          float(m.traversable.sum()) * m.grid.resolution ** 2, self.topology_rule,
                          self.frame_offset_m, self.alignment)

    def scene_dict(self) -> dict:
        """scene.json's content."""
        m = self.maps
        d = {"version": BUNDLE_VERSION, "source": self.source, "floor_z": round(m.floor_z, 5),
             "grid": m.grid.to_dict(), "params": _params_dict(m.params),
             "rooms": [r.to_dict() for r in m.rooms], "edges": [e.to_dict() for e in self.edges]}
        d.update(self.extra)
        for key in _RECORDS:
            v = getattr(self, key)
            if v:
                d[key] = list(v) if key == "frame_offset_m" else (dict(v) if isinstance(v, Mapping) else v)
        return d


def _params_dict(p: MapParams) -> dict:
    d = asdict(p)
    d["obstacle_band_m"] = list(p.obstacle_band_m)
    d["furniture_band_m"] = list(p.furniture_band_m) if p.furniture_band_m else None
    return d


def save_bundle(bundle: MapBundle, mapdir: str | os.PathLike, *, pictures: bool = True,
                files: dict[str, str] | None = None, force: bool = False) -> Path:
    """Write ``bundle`` to ``mapdir`` (atomically, as a whole folder).

    ``files``: further text files of the folder, by name (e.g. ``rooms.yaml``). ``force``: an existing ``mapdir``
    may hold another kind of panav output (never files panav did not write; see :func:`panav._io.atomic_dir`).
    """
    mapdir = Path(mapdir)
    m = bundle.maps
    from concurrent.futures import ThreadPoolExecutor

    with atomic_dir(mapdir, kind="map bundle", force=force) as tmp:
        jobs = [lambda: _write_layers(tmp / MAPS_FILE, top_view=m.top_view, traversable=m.traversable,
                                      room_id=m.room_id, height=m.height)]
        if pictures:
            from .. import render

            jobs += [lambda: render.save_png(render.top_view_image(m), tmp / "top_view.png"),
                     lambda: render.save_png(render.traversable_image(m), tmp / "traversable.png"),
                     lambda: render.save_png(render.room_map_image(m), tmp / "rooms.png")]
        with ThreadPoolExecutor(2) as pool:  # zlib releases the GIL: layers and pictures encode side by side
            for f in [pool.submit(j) for j in jobs]:
                f.result()
        for name, text in (files or {}).items():
            (tmp / name).write_text(text)
        write_json_atomic(tmp / SCENE_FILE, bundle.scene_dict())
    return mapdir


layers_zlib_level = 1  # fast deflate: the layers are mostly runs, level 1 is within a few % of level 6's size


layers_sample_bytes = 1 << 18  # [B] of a layer deflated first, to see whether deflating it pays
layers_store_ratio = 0.6  # a layer whose sample deflates to more than this share of its size is stored as it is


def _write_layers(path: Path, **arrays: np.ndarray) -> None:
    """An .npz (read by ``np.load``) deflated at :data:`layers_zlib_level` rather than numpy's slower default; a
    layer that deflating would hardly shrink (a scan's top view: a photograph's noise) is stored instead, which
    saves a fifth of a large build's writing."""
    import zipfile
    import zlib

    with zipfile.ZipFile(path, "w") as zf:
        for name, arr in arrays.items():
            arr = np.ascontiguousarray(arr)
            flat = arr.reshape(-1).view(np.uint8)
            mid = max(0, (len(flat) - layers_sample_bytes) // 2)  # the middle: a map's edges are its empty margin
            sample = flat[mid:mid + layers_sample_bytes].tobytes()
            dense = len(zlib.compress(sample, layers_zlib_level)) > layers_store_ratio * max(len(sample), 1)
            buf = io.BytesIO()
            np.lib.format.write_array(buf, arr, allow_pickle=False)
            zf.writestr(f"{name}.npy", buf.getbuffer(), compresslevel=layers_zlib_level,
                        compress_type=zipfile.ZIP_STORED if dense else zipfile.ZIP_DEFLATED)


def update_scene_json(mapdir: str | os.PathLike, **keys) -> None:
    """Set top-level keys of ``MAPDIR/scene.json`` (atomically)."""
    path = Path(mapdir) / SCENE_FILE
    d = json.loads(path.read_text())
    d.update(keys)
    write_json_atomic(path, d)


_LAYERS = ("top_view", "traversable", "room_id", "height")


def _open(mapdir: str | os.PathLike, layers: tuple[str, ...]) -> tuple[dict, dict, dict, dict]:
    """scene.json's content, its typed members, the ``layers`` of maps.npz (checked against the grid), and
    the further keys; InputError / DataFormatError as :func:`load_bundle`."""
    mapdir = Path(mapdir)
    scene_path, maps_path = mapdir / SCENE_FILE, mapdir / MAPS_FILE
    if not mapdir.is_dir() or not scene_path.is_file() or not maps_path.is_file():
        raise InputError(f"not a panav map folder: {mapdir}", hint="make one with `panav build SOURCE -o MAPDIR`")
    try:
        d = json.loads(scene_path.read_text())
        grid = Grid.from_dict(d["grid"])
        off = d.get("frame_offset_m")
        typed = {"grid": grid, "rooms": tuple(RoomInfo.from_dict(r) for r in d["rooms"]),
                 "params": MapParams.from_dict(d.get("params", {}), resolution=grid.resolution),
                 "floor_z": float(d["floor_z"]), "source": str(d.get("source", "")),
                 "edges": tuple(Edge.from_dict(e) for e in d.get("edges", ())),
                 "topology_rule": d.get("topology_rule"),
                 "frame_offset_m": None if off is None else tuple(float(v) for v in off),
                 "segmentation": d.get("segmentation"), "alignment": d.get("alignment"),
                 "labels": dict(d.get("labels") or {}), "crs": d.get("crs"), "input_map": d.get("input_map"),
                 "scan": d.get("scan")}
        with np.load(maps_path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in layers}
    except (ValueError, KeyError, TypeError, IndexError, OSError) as exc:
        raise DataFormatError(f"damaged map folder {mapdir}: {exc}") from exc
    H, W = grid.shape
    expect = {"top_view": ((H, W, 3), np.uint8), "traversable": ((H, W), np.bool_),
              "room_id": ((H, W), np.int32), "height": ((H, W), np.float32)}
    for k in layers:
        shape, dtype = expect[k]
        if arrays[k].shape != shape or arrays[k].dtype != dtype:
            raise DataFormatError(f"damaged map folder {mapdir}: {k} is {arrays[k].dtype}{arrays[k].shape}, "
                                  f"expected {np.dtype(dtype)}{shape}")
    known = {"version", "source", "floor_z", "grid", "params", "rooms", "edges", *_RECORDS}
    return d, typed, arrays, {k: v for k, v in d.items() if k not in known}


def load_bundle(mapdir: str | os.PathLike) -> MapBundle:
    """Load a bundle written by :func:`save_bundle`.

    Raises
    ------
    InputError
        ``mapdir`` is not a panav map folder.
    DataFormatError
        Its files are damaged or disagree with each other.
    """
    _, t, a, extra = _open(mapdir, _LAYERS)
    maps = MetricMaps(t["grid"], a["top_view"], a["traversable"], a["room_id"], a["height"], t["rooms"],
                      t["floor_z"], t["params"])
    return MapBundle(maps, t["source"], t["edges"], t["topology_rule"], t["frame_offset_m"], t["segmentation"],
                     t["alignment"], t["labels"], extra, t["crs"], t["input_map"], t["scan"])


@dataclass(frozen=True)
class BundleInfo:
    """What ``panav info`` shows of a map folder, read without its image layers.

    ``scene``: scene.json's content; ``traversable_m2`` [m2]: the traversable area; the rest as
    :class:`MapBundle` and :class:`~panav.maps.MetricMaps` name them.
    """

    scene: Mapping[str, Any]
    source: str
    grid: Grid
    floor_z: float
    rooms: tuple[RoomInfo, ...]
    edges: tuple[Edge, ...]
    traversable_m2: float
    topology_rule: str | None = None
    frame_offset_m: tuple[float, float, float] | None = None
    alignment: Mapping[str, Any] | None = None


def read_bundle_info(mapdir: str | os.PathLike) -> BundleInfo:
    """A map folder's :class:`BundleInfo` (scene.json and the traversability layer only: fast on any map)."""
    d, t, a, _ = _open(mapdir, ("traversable",))
    return BundleInfo(d, t["source"], t["grid"], t["floor_z"], t["rooms"], t["edges"],
                      float(a["traversable"].sum()) * t["grid"].resolution ** 2, t["topology_rule"],
                      t["frame_offset_m"], t["alignment"])
