"""Write a synthetic building in the on-disk formats panav reads.

* S3DIS Aligned Version: ``OUT/Area_x/<room>/<room>.txt`` and ``Annotations/<cls>_<i>.txt``.
* Stanford 2D-3D-S ``pointcloud.mat`` (MATLAB v7.3 = HDF5 with a 512-byte header).
* A plain scan: ``scan.ply`` plus a hand-drawn ``rooms.yaml`` (the own-scan workflow).
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from .._io import atomic_path, write_text_atomic
from .building import SynthBuilding


def format_rows(xyz: np.ndarray, rgb: np.ndarray) -> bytes:
    """S3DIS text rows ``x y z r g b`` (xyz with 3 decimals [m], rgb integers)."""
    if len(xyz) == 0:
        return b""
    cols = [pc.cast(pa.array(np.round(xyz[:, j].astype(np.float64), 3)), pa.string()) for j in range(3)]
    cols += [pc.cast(pa.array(rgb[:, j].astype(np.int32)), pa.string()) for j in range(3)]
    lines = pc.binary_join_element_wise(*cols, " ")
    # one buffer: the string array's bytes with a newline after each value
    offsets = np.frombuffer(lines.buffers()[1], dtype=np.int32)[lines.offset: lines.offset + len(lines) + 1]
    data = np.frombuffer(lines.buffers()[2], dtype=np.uint8)[offsets[0]: offsets[-1]]
    lengths = np.diff(offsets)
    out = np.empty(len(data) + len(lengths), dtype=np.uint8)
    ends = np.cumsum(lengths + 1) - 1  # position of each newline
    mask = np.ones(len(out), dtype=bool)
    mask[ends] = False
    out[mask] = data
    out[ends] = 10
    return out.tobytes()


def write_s3dis(building: SynthBuilding, out: str | os.PathLike, *, annotations: bool = True) -> Path:
    """Write ``OUT/<area>/<room>/<room>.txt`` (+ ``Annotations/``) and ``OUT/truth.json``.

    Returns the area folder.
    """
    out = Path(out)
    area_dir = out / building.area
    for room in building.rooms:
        rdir = area_dir / room.name
        (rdir / "Annotations").mkdir(parents=True, exist_ok=True)
        counts: dict[str, int] = {}
        chunks = []
        for obj in room.objects:
            text = format_rows(obj.points, obj.colors)
            chunks.append(text)
            if annotations:
                counts[obj.cls] = counts.get(obj.cls, 0) + 1
                with atomic_path(rdir / "Annotations" / f"{obj.cls}_{counts[obj.cls]}.txt") as tmp:
                    tmp.write_bytes(text)
        with atomic_path(rdir / f"{room.name}.txt") as tmp:
            tmp.write_bytes(b"".join(chunks))
    return area_dir


def _mat_header() -> bytes:
    text = (f"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: "
            f"{time.strftime('%a %b %d %H:%M:%S %Y', time.gmtime(0))} HDF5 schema 1.00 .").encode()
    head = text.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM"
    return head.ljust(512, b"\x00")


def _char(f, name: str, text: str):
    ds = f.create_dataset(name, data=np.array([[ord(c)] for c in text], dtype=np.uint16))
    ds.attrs["MATLAB_class"] = np.bytes_("char")
    ds.attrs["MATLAB_int_decode"] = np.int32(2)
    return ds


def _num(f, name: str, arr: np.ndarray, cls: str = "double"):
    ds = f.create_dataset(name, data=np.ascontiguousarray(np.asarray(arr).T))
    ds.attrs["MATLAB_class"] = np.bytes_(cls)
    return ds


def write_mat(building: SynthBuilding, path: str | os.PathLike, *, area: str = "Area_5a",
              shuffle_seed: int = 0) -> Path:
    """Write the building as a 2D-3D-S ``pointcloud.mat`` (MATLAB v7.3 layout).

    Rooms are stored in a shuffled order (the real file is not sorted). A room or an
    object list of one element is stored as a plain struct, as MATLAB does.
    """
    import h5py

    path = Path(path)
    rooms = list(building.rooms)
    np.random.default_rng(shuffle_seed).shuffle(rooms)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w", userblock_size=512) as f:
            refs = f.create_group("#refs#")
            counter = [0]

            def new(kind, *args, **kw):
                counter[0] += 1
                key = f"r{counter[0]}"
                if kind == "char":
                    return _char(refs, key, *args)
                if kind == "num":
                    return _num(refs, key, *args, **kw)
                g = refs.create_group(key)
                g.attrs["MATLAB_class"] = np.bytes_("struct")
                return g

            def struct_array(parent, fields: dict[str, list]):
                """Write fields of a 1xM struct array into ``parent`` (lists of makers)."""
                m = len(next(iter(fields.values())))
                for fname, makers in fields.items():
                    if m == 1:
                        makers[0](parent, fname)
                    else:
                        objs = [mk(None, None) for mk in makers]
                        ref = parent.create_dataset(fname, (m, 1), dtype=h5py.ref_dtype)
                        for k, o in enumerate(objs):
                            ref[k, 0] = o.ref

            def char_maker(text):
                return lambda parent, name: (_char(parent, name, text) if parent is not None else new("char", text))

            def num_maker(arr, cls="double"):
                return lambda parent, name: (_num(parent, name, arr, cls) if parent is not None else new("num", arr, cls=cls))

            def struct_maker(fields):
                def mk(parent, name):
                    g = parent.create_group(name) if parent is not None else new("struct")
                    g.attrs["MATLAB_class"] = np.bytes_("struct")
                    struct_array(g, fields)
                    return g
                return mk

            top = f.create_group(area)
            top.attrs["MATLAB_class"] = np.bytes_("struct")
            _char(top, "name", area)
            room_fields = {"name": [], "AlignmentAngle": [], "color": [], "object": []}
            for room in rooms:
                counts: dict[str, int] = {}
                ofields = {"name": [], "points": [], "RGB_color": [], "global_name": [], "Bbox": [],
                           "Voxels": []}
                for obj in room.objects:
                    counts[obj.cls] = counts.get(obj.cls, 0) + 1
                    oname = f"{obj.cls}_{counts[obj.cls]}"
                    ofields["name"].append(char_maker(oname))
                    ofields["points"].append(num_maker(obj.points.astype(np.float64)))
                    ofields["RGB_color"].append(num_maker(obj.colors.astype(np.float64)))
                    ofields["global_name"].append(char_maker(f"{oname}_{room.name}_{area}"))
                    lo, hi = obj.points.min(axis=0), obj.points.max(axis=0)
                    ofields["Bbox"].append(num_maker(np.concatenate([lo, hi])[None, :].astype(np.float64)))
                    ofields["Voxels"].append(num_maker(np.zeros((1, 3))))
                room_fields["name"].append(char_maker(room.name))
                room_fields["AlignmentAngle"].append(num_maker(np.zeros((1, 1))))
                room_fields["color"].append(num_maker(np.full((1, 3), 128.0)))
                room_fields["object"].append(struct_maker(ofields))
            ds = top.create_group("Disjoint_Space")
            ds.attrs["MATLAB_class"] = np.bytes_("struct")
            struct_array(ds, room_fields)
        with open(tmp, "r+b") as fh:
            fh.write(_mat_header())
    return path


def write_ply_scan(building: SynthBuilding, out_dir: str | os.PathLike, *, polygon_noise_m: float = 0.05,
                   seed: int = 0, binary: bool = True) -> tuple[Path, Path]:
    """Write ``scan.ply`` (all points, no labels) and a hand-drawn ``rooms.yaml``.

    The polygons are the room footprints with each vertex moved by up to
    ``polygon_noise_m`` [m], as a person drawing them by hand would.
    """
    import yaml
    from plyfile import PlyData, PlyElement

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pts = np.concatenate([o.points for r in building.rooms for o in r.objects])
    cols = np.concatenate([o.colors for r in building.rooms for o in r.objects])
    v = np.empty(len(pts), dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    v["x"], v["y"], v["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    v["red"], v["green"], v["blue"] = cols[:, 0], cols[:, 1], cols[:, 2]
    ply_path = out_dir / "scan.ply"
    with atomic_path(ply_path) as tmp:
        PlyData([PlyElement.describe(v, "vertex")], text=not binary).write(str(tmp))
    rng = np.random.default_rng(seed)
    rooms = []
    for r in building.truth["rooms"]:
        poly = np.asarray(r["footprint_m"]) + rng.uniform(-polygon_noise_m, polygon_noise_m, (4, 2))
        rooms.append({"name": r["name"], "type": r["type"], "polygon": np.round(poly, 3).tolist()})
    rooms_path = out_dir / "rooms.yaml"
    write_text_atomic(rooms_path, "# Hand-drawn room outlines [m], in the scan's frame\n"
                      + yaml.safe_dump({"rooms": rooms}, sort_keys=False, default_flow_style=None))
    return ply_path, rooms_path
