"""Loader of the S3DIS "Stanford3dDataset_v1.2_Aligned_Version" layout.

``Area_<x>/<room>/<room>.txt`` (rows ``x y z r g b``) and
``Area_<x>/<room>/Annotations/<class>_<i>.txt``. Parsed rooms are cached in panav's
cache folder (never in the dataset), keyed by the files' paths, sizes and mtimes.
"""
from __future__ import annotations

import hashlib
import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable, Literal

import numpy as np

from .._io import atomic_path, cache_dir, file_fingerprint, prune_cache, touch_cache_entry
from ..errors import DataFormatError, EmptyDataError, InputError, MalformedRowsWarning
from .scene import Room, Scene, class_from_name, room_type_from_name
from .txt import PointTable, format_bad_lines, read_xyzrgb

Source = Literal["auto", "annotations", "room"]
Progress = Callable[[str, int, int], None]
_CACHE_VERSION = "s3dis-v2"  # v2: keys hold a content fingerprint


def _is_room_dir(path: Path) -> bool:
    return (path / "Annotations").is_dir() or (path / f"{path.name}.txt").is_file()


def find_rooms(path: str | os.PathLike) -> list[Path]:
    """Room folders of an S3DIS area folder, or ``[path]`` for a room folder.

    Raises
    ------
    InputError
        The path does not exist or is not a folder.
    EmptyDataError
        The folder holds no room.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"no such file or folder: {path}")
    if not path.is_dir():
        raise InputError(f"not a folder: {path}", hint="give an S3DIS Area folder or one room folder")
    if _is_room_dir(path):
        return [path]
    rooms = sorted((p for p in path.iterdir() if p.is_dir() and _is_room_dir(p)), key=lambda p: p.name)
    if not rooms:
        areas = sorted(p.name for p in path.iterdir() if p.is_dir() and p.name.startswith("Area_"))
        hint = (f"it holds {', '.join(areas[:6])}: give one of them" if areas
                else "an area holds <room>/<room>.txt or <room>/Annotations/*.txt")
        raise EmptyDataError(f"no S3DIS rooms in {path}", hint=hint)
    return rooms


def _room_files(room_dir: Path, source: Source) -> tuple[list[Path], bool]:
    ann = room_dir / "Annotations"
    room_txt = room_dir / f"{room_dir.name}.txt"
    if source in ("auto", "annotations") and ann.is_dir():
        files = sorted(p for p in ann.iterdir() if p.suffix == ".txt" and p.is_file())
        if files or source == "annotations":
            return files, True
    if source == "annotations":
        raise DataFormatError(f"{room_dir}: no Annotations folder")
    if not room_txt.is_file():
        raise DataFormatError(f"{room_dir}: neither {room_txt.name} nor Annotations/*.txt")
    return [room_txt], False


def _cache_key(files: list[Path], annotated: bool) -> str:
    h = hashlib.sha1(_CACHE_VERSION.encode())
    h.update(b"A" if annotated else b"R")
    for f in files:
        h.update(file_fingerprint(f).encode())
    return h.hexdigest()


def _load_cached(key: str):
    path = cache_dir("s3dis") / f"{key}.npz"
    if not path.is_file():
        return None
    touch_cache_entry(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            labels = z["labels"] if z["has_labels"] else None
            return (z["xyz"], z["rgb"], labels, [(str(f), tuple(int(v) for v in b))
                                                 for f, b in zip(z["bad_files"], _split(z))])
    except Exception:  # a corrupt entry is ignored and rewritten
        return None


def _split(z) -> list[np.ndarray]:
    return np.split(z["bad_lines"], np.cumsum(z["bad_counts"])[:-1]) if len(z["bad_counts"]) else []


def _store_cached(key: str, xyz, rgb, labels, bad) -> None:
    path = cache_dir("s3dis") / f"{key}.npz"
    try:
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, xyz=xyz, rgb=rgb, has_labels=labels is not None,
                         labels=labels if labels is not None else np.empty(0, np.int8),
                         bad_files=np.array([b[0] for b in bad], dtype=str),
                         bad_counts=np.array([len(b[1]) for b in bad], dtype=np.int64),
                         bad_lines=np.array([v for b in bad for v in b[1]], dtype=np.int64))
    except OSError:
        pass  # a read-only cache only costs speed


def load_room(room_dir: str | os.PathLike, *, source: Source = "auto", cache: bool = True) -> tuple[Room, int]:
    """Load one S3DIS room folder.

    Returns
    -------
    room : Room
        Points float32 (N, 3) [m], colours uint8 (N, 3), labels int8 (N,) when read
        from the Annotations.
    skipped : int
        Malformed rows skipped (each file warned about once).

    Raises
    ------
    EmptyDataError
        The room has no valid rows.
    """
    room_dir = Path(room_dir)
    files, annotated = _room_files(room_dir, source)
    key = _cache_key(files, annotated) if cache else None
    hit = _load_cached(key) if cache else None
    if hit is not None:
        xyz, rgb, labels, bad = hit
    else:
        tables: list[PointTable] = [read_xyzrgb(f, warn=False) for f in files]
        xyz = np.concatenate([t.xyz for t in tables]) if tables else np.empty((0, 3), np.float32)
        rgb = np.concatenate([t.rgb for t in tables]) if tables else np.empty((0, 3), np.uint8)
        labels = (np.concatenate([np.full(len(t.xyz), class_from_name(f.stem), np.int8)
                                  for f, t in zip(files, tables)]) if annotated and tables else None)
        bad = [(str(f), t.bad_lines) for f, t in zip(files, tables) if t.skipped]
        if cache:
            _store_cached(key, xyz, rgb, labels, bad)
    for fname, lines in bad:
        warnings.warn(MalformedRowsWarning(
            f"{fname}: skipped {len(lines)} malformed row{'s' if len(lines) > 1 else ''} "
            f"({format_bad_lines(lines)})"), stacklevel=2)
    if len(xyz) == 0:
        raise EmptyDataError(f"room {room_dir.name} has no valid rows ({room_dir})")
    name = room_dir.name
    room = Room(name=name, type=room_type_from_name(name), points=xyz, colors=rgb, labels=labels)
    return room, sum(len(b[1]) for b in bad)


def load_s3dis(path: str | os.PathLike, *, source: Source = "auto", cache: bool = True,
               progress: Progress | None = None, workers: int | None = None) -> Scene:
    """Load an S3DIS area folder (all rooms) or one room folder.

    Parameters
    ----------
    path : path-like
        ``.../Area_3`` or ``.../Area_3/office_1``.
    source : {'auto', 'annotations', 'room'}, keyword-only
        Read ``Annotations/*.txt`` (gives object classes; 'auto' prefers them) or the
        room file ``<room>.txt``.
    cache : bool, keyword-only
        Use panav's cache of parsed rooms (invalidated by file size and mtime).
    progress : callable(stage, done, total), optional
        Called as rooms finish.

    Returns
    -------
    Scene
        Rooms sorted by name.
    """
    room_dirs = find_rooms(path)
    path = Path(path)
    area = path.name if len(room_dirs) > 1 or not _is_room_dir(path) else path.parent.name or path.name
    workers = workers or min(len(room_dirs), max(2, os.cpu_count() or 2))
    results: dict[str, tuple[Room, int]] = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(load_room, d, source=source, cache=cache): d for d in room_dirs}
            for i, fut in enumerate(futures):
                results[futures[fut].name] = fut.result()
                if progress:
                    progress("read rooms", i + 1, len(room_dirs))
    for w in caught:  # re-emit in the caller's context, once each
        warnings.warn(w.message, stacklevel=2)
    rooms = tuple(results[d.name][0] for d in room_dirs)
    skipped = sum(results[d.name][1] for d in room_dirs)
    if cache:
        prune_cache()  # once per scene: the cache stays under PANAV_CACHE_MAX after every run
    return Scene(name=area, rooms=rooms, source=f"s3dis:{path}", malformed_rows=skipped)
