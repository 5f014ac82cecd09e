"""Loader of Stanford 2D-3D-S ``area_*/3d/pointcloud.mat`` (MATLAB v7.3 = HDF5).

Layout: the top-level key is the area (``Area_5a``), a 1x1 struct with ``name`` and
``Disjoint_Space``, a 1xN struct array (one element per room, in no sorted order) with
``name``, ``AlignmentAngle``, ``color`` and ``object``; ``object`` is a 1xM struct
array with ``name``, ``points`` (N x 3), ``RGB_color`` (N x 3, 0-255), ``global_name``,
``Bbox`` and voxel fields. In HDF5, struct-array fields are datasets of object
references into ``#refs#``; a one-element struct array may be stored as a plain
struct; arrays are transposed (h5py sees ``points`` as 3 x N); chars are uint16.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import DataFormatError, EmptyDataError, InputError, PanavError
from .scene import Room, Scene, class_from_name, room_type_from_name


def _h5py():
    import h5py

    return h5py


def _elements(f, node, field: str) -> list:
    """The elements of struct-array field ``field`` of group ``node`` (h5py objects)."""
    h5py = _h5py()
    if field not in node:
        raise DataFormatError(f"missing field '{field}' in {node.name}")
    x = node[field]
    if isinstance(x, h5py.Dataset) and x.dtype == h5py.ref_dtype:
        return [f[r] for r in np.asarray(x[()]).ravel(order="F")]
    return [x]


def _char(ds) -> str:
    arr = np.asarray(ds[()])
    if arr.dtype.kind not in "ui":
        raise DataFormatError(f"{ds.name}: expected a MATLAB char array")
    return "".join(map(chr, arr.ravel(order="F").tolist())).rstrip("\x00")


def _matrix(ds, ncols: int) -> np.ndarray:
    arr = np.asarray(ds[()])
    if arr.ndim != 2:
        raise DataFormatError(f"{ds.name}: expected a 2-D array, got shape {arr.shape}")
    if arr.shape[0] == ncols:  # MATLAB N x 3 seen transposed by h5py
        return arr.T
    if arr.shape[1] == ncols:
        return arr
    raise DataFormatError(f"{ds.name}: expected N x {ncols}, got {arr.shape[::-1]}")


def load_mat(path: str | os.PathLike, *, area: str | None = None) -> Scene:
    """Load a 2D-3D-S ``pointcloud.mat``.

    Parameters
    ----------
    path : path-like
        The .mat file (MATLAB v7.3).
    area : str, optional, keyword-only
        The top-level key; default: the only non-internal key.

    Returns
    -------
    Scene
        Rooms sorted by name; labels from the object names (``chair_3`` -> chair).
    """
    h5py = _h5py()
    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such file: {path}")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise DataFormatError(f"{path}: not a MATLAB v7.3 (HDF5) file") from exc
    try:
        with f:
            return _read_mat(f, path, area)
    except PanavError:
        raise
    except (KeyError, ValueError, TypeError, IndexError, OSError, RuntimeError, AttributeError) as exc:
        raise DataFormatError(f"{path}: damaged or not a 2D-3D-S pointcloud.mat ({type(exc).__name__}: "
                              f"{str(exc).splitlines()[0] if str(exc) else ''})") from exc


def _read_mat(f, path: Path, area: str | None) -> Scene:
    keys = [k for k in f.keys() if not k.startswith("#")]
    if area is None:
        if len(keys) != 1:
            raise DataFormatError(f"{path}: expected one area key, found {keys}")
        area = keys[0]
    if area not in f:
        raise InputError(f"{path}: no area '{area}'", hint=f"keys: {', '.join(keys)}")
    top = f[area]
    spaces = top["Disjoint_Space"] if "Disjoint_Space" in top else None
    if spaces is None:
        raise DataFormatError(f"{path}: {area} has no Disjoint_Space")
    names = [_char(d) for d in _elements(f, spaces, "name")]
    objects = _elements(f, spaces, "object")
    if len(names) != len(objects):
        raise DataFormatError(f"{path}: {len(names)} room names but {len(objects)} object lists")
    rooms = []
    for name, obj in zip(names, objects):
        onames = [_char(d) for d in _elements(f, obj, "name")]
        pts = [_matrix(d, 3) for d in _elements(f, obj, "points")]
        cols = [_matrix(d, 3) for d in _elements(f, obj, "RGB_color")]
        if not (len(onames) == len(pts) == len(cols)):
            raise DataFormatError(f"{path}: room {name}: object fields differ in length")
        n = [len(p) for p in pts]
        if sum(n) == 0:
            raise EmptyDataError(f"room {name} has no points ({path})")
        xyz = np.concatenate(pts).astype(np.float32)
        rgb = np.concatenate(cols)
        if rgb.size and (np.nanmax(rgb) <= 1.0) and rgb.dtype.kind == "f":
            rgb = rgb * 255.0
        rgb = np.clip(np.nan_to_num(rgb), 0, 255).round().astype(np.uint8)
        labels = np.concatenate([np.full(k, class_from_name(o), np.int8) for o, k in zip(onames, n)])
        ok = np.isfinite(xyz).all(axis=1)
        rname = name[: -len(area) - 1] if name.endswith("_" + area) else name
        rooms.append(Room(rname, room_type_from_name(rname), xyz[ok], rgb[ok], labels[ok]))
        bad = int((~ok).sum())
        if bad:
            import warnings

            from ..errors import MalformedRowsWarning

            warnings.warn(MalformedRowsWarning(f"{path}: room {rname}: skipped {bad} point(s) with a NaN or "
                                               "infinite coordinate"), stacklevel=3)
    rooms.sort(key=lambda r: r.name)
    return Scene(name=area, rooms=tuple(rooms), source=f"mat:{path}")
