"""PCD, the Point Cloud Library's format (what lidar SLAM saves: FAST-LIO, LIO-SAM, hdl_graph_slam).

A text header (``VERSION``, ``FIELDS``, ``SIZE``, ``TYPE``, ``COUNT``, ``WIDTH``,
``HEIGHT``, ``VIEWPOINT``, ``POINTS``, ``DATA``) then the points: ``ascii`` (one row per
point), ``binary`` (packed records, field after field) or ``binary_compressed`` (LZF of the
fields stored one after another, each for all points). Headers of v0.5-0.7 are read:
``COUNT`` defaults to 1, ``VIEWPOINT`` to the identity, ``POINTS`` to ``WIDTH x HEIGHT``.

Read: ``x y z`` (any field order, float32 or float64), ``intensity`` (or ``i``), colour as
``rgb``/``rgba`` (packed in a float or a uint32, as PCL stores it) or separate ``r g b``,
and every further integer field (``label``, ``ring``) as a per-point field. A non-identity
``VIEWPOINT`` (tx ty tz qw qx qy qz) is applied to the points. The NaN points of an
organised cloud (``HEIGHT`` > 1: no return) are dropped and counted.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataFormatError, InputError, MalformedRowsWarning
from .raw import RawCloud, pose_problem

max_header_bytes = 1 << 16  # [bytes] a PCD header is a few hundred bytes; beyond this, not PCD
max_count = 1024  # the largest COUNT of one field (PCL's descriptors: FPFH 33, VFH 308, SHOT 352)
max_columns = 2048  # numbers per point in all (an ascii row); more is no point cloud
lzf_max_ratio = 140  # LZF unpacks at most about 132 bytes per compressed byte (a 2-byte back-reference of 264)
bytes_per_point_work = 64  # [bytes] what reading takes per point beyond its record (float64 xyz, colour, masks)
_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA")
_TYPES = {("F", 2): np.float16, ("F", 4): np.float32, ("F", 8): np.float64,
          ("I", 1): np.int8, ("I", 2): np.int16, ("I", 4): np.int32, ("I", 8): np.int64,
          ("U", 1): np.uint8, ("U", 2): np.uint16, ("U", 4): np.uint32, ("U", 8): np.uint64}
_NUMBER = r"^\s*[+-]?((\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|nan|inf|infinity)\s*$"


def _header(path: Path, head: bytes) -> tuple[dict, int, int]:
    """The header's entries (key -> list of words), the byte offset of the data and the header's line count."""
    entries: dict[str, list[str]] = {}
    pos, line_no = 0, 0
    while True:
        end = head.find(b"\n", pos)
        if end < 0:
            raise DataFormatError(f"{path.name}: not a PCD file (no DATA line in its first "
                                  f"{max_header_bytes // 1024} KB)", hint="a PCD header ends with 'DATA ascii|binary|"
                                                                          "binary_compressed'")
        line = head[pos:end].decode("ascii", "replace").strip()
        pos, line_no = end + 1, line_no + 1
        if not line or line.startswith("#"):
            continue
        words = line.split()
        key = words[0].upper()
        if key not in _KEYS:
            raise DataFormatError(f"{path.name}: line {line_no}: '{words[0][:40]}' is not a PCD header entry",
                                  hint=f"a PCD header has {', '.join(_KEYS)}")
        entries[key] = words[1:]
        if key == "DATA":
            return entries, pos, line_no


def _ints(path: Path, entries: dict, key: str, n: int | None = None) -> list[int]:
    try:
        vals = [int(v) for v in entries[key]]
    except ValueError:
        raise DataFormatError(f"{path.name}: PCD {key} must be whole numbers, got {' '.join(entries[key])[:80]}") from None
    if n is not None and len(vals) != n:
        raise DataFormatError(f"{path.name}: PCD {key} lists {len(vals)} values for {n} FIELDS")
    if any(v < 0 for v in vals):
        raise DataFormatError(f"{path.name}: PCD {key} must not be negative")
    return vals


def _layout(path: Path, entries: dict):
    """(names, numpy types, counts, width, height, points, viewpoint, data kind) of a parsed header."""
    names = entries.get("FIELDS")
    if not names:
        raise DataFormatError(f"{path.name}: PCD header has no FIELDS")
    n = len(names)
    sizes = _ints(path, entries, "SIZE", n) if "SIZE" in entries else [4] * n
    kinds = [t.upper() for t in entries.get("TYPE", ["F"] * n)]
    if len(kinds) != n:
        raise DataFormatError(f"{path.name}: PCD TYPE lists {len(kinds)} values for {n} FIELDS")
    counts = _ints(path, entries, "COUNT", n) if "COUNT" in entries else [1] * n
    if any(c > max_count for c in counts) or sum(counts) > max_columns:
        raise DataFormatError(f"{path.name}: PCD COUNT {' '.join(map(str, counts))[:80]} declares "
                              f"{sum(counts):,} numbers per point; a point cloud's fields have at most {max_count}",
                              hint="a PCD's x, y, z have COUNT 1")
    for name, c in zip(names, counts):
        if name.lower() in ("x", "y", "z") and c != 1:
            raise DataFormatError(f"{path.name}: PCD field {name} has COUNT {c}; x, y and z are one number each")
    types = []
    for name, k, s in zip(names, kinds, sizes):
        t = _TYPES.get((k, s))
        if t is None:
            raise DataFormatError(f"{path.name}: PCD field '{name}' has TYPE {k} SIZE {s}, which no PCD writer uses",
                                  hint="TYPE F (size 4 or 8), I or U (size 1, 2, 4 or 8)")
        types.append(np.dtype(t))
    seen: dict[str, int] = {}
    unique = []
    for name in names:  # PCL pads with several fields named '_'
        k = seen.get(name, 0)
        seen[name] = k + 1
        unique.append(name if k == 0 else f"{name}#{k}")
    width = _ints(path, entries, "WIDTH")[0] if "WIDTH" in entries else None
    height = _ints(path, entries, "HEIGHT")[0] if "HEIGHT" in entries else 1
    points = _ints(path, entries, "POINTS")[0] if "POINTS" in entries else None
    if points is None:
        if width is None:
            raise DataFormatError(f"{path.name}: PCD header gives neither POINTS nor WIDTH")
        points = width * height
    vp = entries.get("VIEWPOINT", ["0", "0", "0", "1", "0", "0", "0"])
    try:
        viewpoint = np.array([float(v) for v in vp], np.float64)
    except ValueError:
        viewpoint = np.empty(0)
    if viewpoint.shape != (7,) or not np.isfinite(viewpoint).all():
        raise DataFormatError(f"{path.name}: PCD VIEWPOINT must be 7 numbers (tx ty tz qw qx qy qz)")
    why = pose_problem(viewpoint[3:], viewpoint[:3])
    if why:
        raise DataFormatError(f"{path.name}: PCD VIEWPOINT is no sensor pose: {why}",
                              hint="the identity is 0 0 0 1 0 0 0 (tx ty tz qw qx qy qz)")
    data = (entries["DATA"] or [""])[0].lower()
    if data not in ("ascii", "binary", "binary_compressed"):
        raise DataFormatError(f"{path.name}: PCD DATA '{data[:30]}' is not ascii, binary or binary_compressed")
    return unique, types, counts, width, height, points, viewpoint, data


def _dtype(names, types, counts) -> np.dtype:
    return np.dtype([(nm, t) if c == 1 else (nm, t, (c,)) for nm, t, c in zip(names, types, counts)])


def _read_binary(path: Path, raw: memoryview, offset: int, dtype: np.dtype, points: int) -> np.ndarray:
    have = (len(raw) - offset) // dtype.itemsize
    if have < points:
        import warnings

        warnings.warn(MalformedRowsWarning(f"{path.name}: the PCD header says {points:,} points, the file holds "
                                           f"{have:,} (a truncated copy?); {have:,} read"), stacklevel=4)
        points = have
    return np.frombuffer(raw, dtype=dtype, count=points, offset=offset)


def _read_compressed(path: Path, raw: memoryview, offset: int, dtype: np.dtype, points: int) -> np.ndarray:
    try:
        import lzf
    except ImportError as exc:  # a dependency of panav; only a broken install lacks it
        raise InputError("reading binary_compressed PCD needs python-neo-lzf", hint="pip install python-neo-lzf") from exc
    if len(raw) - offset < 8:
        raise DataFormatError(f"{path.name}: binary_compressed PCD ends before its sizes")
    csize, usize = (int(v) for v in np.frombuffer(raw, np.uint32, count=2, offset=offset))
    if usize > lzf_max_ratio * max(csize, 1) + 64:
        raise DataFormatError(f"{path.name}: binary_compressed PCD claims {csize:,} compressed bytes unpack to "
                              f"{usize:,}, more than LZF can ({lzf_max_ratio}x)")
    if usize != points * dtype.itemsize:
        raise DataFormatError(f"{path.name}: binary_compressed PCD unpacks to {usize:,} bytes, but {points:,} points "
                              f"of {dtype.itemsize} bytes need {points * dtype.itemsize:,}")
    from .._limits import require_memory

    require_memory(2.0 * usize + points * bytes_per_point_work, what=f"{path.name}: {points:,} points "
                   f"({usize / 1e6:,.0f} MB unpacked)", hint="a smaller or voxel-filtered cloud")
    body = bytes(raw[offset + 8: offset + 8 + csize])
    if len(body) < csize:
        raise DataFormatError(f"{path.name}: binary_compressed PCD is truncated ({len(body):,} of {csize:,} "
                              "compressed bytes)")
    try:
        dec = lzf.decompress(body, usize) if usize else b""
    except Exception as exc:  # lzf raises ValueError on corrupt input
        why = str(exc).strip() or "corrupt LZF data"
        raise DataFormatError(f"{path.name}: binary_compressed PCD data does not decompress ({why})") from None
    if dec is None or len(dec) != usize:
        raise DataFormatError(f"{path.name}: binary_compressed PCD data does not decompress to {usize:,} bytes")
    out = np.empty(points, dtype=dtype)
    pos = 0
    for name in dtype.names:  # the fields are stored one after another (structure of arrays)
        sub = dtype.fields[name][0]
        n_bytes = sub.itemsize * points
        out[name] = np.frombuffer(dec, dtype=sub.base, count=points * max(1, int(np.prod(sub.shape))),
                                  offset=pos).reshape((points, *sub.shape))
        pos += n_bytes
    return out


def _read_ascii(path: Path, raw: memoryview, offset: int, dtype: np.dtype, header_lines: int, points: int):
    """Rows of numbers; a row with the wrong number of values or a word that is no number is skipped and counted."""
    import io
    import warnings

    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.csv as pacsv

    cols = []
    for name in dtype.names:
        sub = dtype.fields[name][0]
        k = max(1, int(np.prod(sub.shape)))
        cols += [name] if k == 1 else [f"{name}[{j}]" for j in range(k)]
    bad_rows: list[int] = []

    def on_bad(row) -> str:
        bad_rows.append(row.number)
        return "skip"

    body = np.frombuffer(raw, np.uint8, offset=offset)
    if (body >= 0x80).any():  # not ascii: such a byte makes its row's word no number (the row is skipped)
        body = np.where(body >= 0x80, np.uint8(ord("?")), body)
    try:
        from .._limits import fit_arrow_to_limits

        fit_arrow_to_limits()  # under ulimit -v, an allocation that fails raises, never aborts
        tbl = pacsv.read_csv(io.BytesIO(body.tobytes()), read_options=pacsv.ReadOptions(
            column_names=cols, use_threads=False, block_size=1 << 24),
            parse_options=pacsv.ParseOptions(delimiter=" ", quote_char=False, ignore_empty_lines=True,
                                              invalid_row_handler=on_bad),
            convert_options=pacsv.ConvertOptions(column_types={c: pa.string() for c in cols}))
    except (pa.ArrowInvalid, pa.ArrowException) as exc:
        first = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(f"{path.name}: PCD ascii data is not readable ({first})") from None
    ok = np.ones(tbl.num_rows, bool)
    values = {}
    for c in cols:  # a word that is not a number marks its row bad (vectorised: one regex per column)
        col = pc.utf8_trim_whitespace(tbl.column(c))
        good = pc.match_substring_regex(col, _NUMBER, ignore_case=True).to_numpy(zero_copy_only=False)
        ok &= good
        values[c] = pc.cast(pc.if_else(pa.array(good), col, pa.scalar("nan")), pa.float64()).to_numpy()
    # rows of the data section whose line numbers are known: arrow's (1-based, in the data) for wrong counts,
    # the table's row index for non-numbers (counting the rows arrow skipped before them)
    skipped_idx = np.sort(np.asarray([r for r in bad_rows if r is not None], np.int64))
    bad_idx = np.flatnonzero(~ok)
    if bad_idx.size:  # table row i is data row i + 1 + (rows skipped before it)
        shift = np.searchsorted(skipped_idx - np.arange(1, len(skipped_idx) + 1), bad_idx, side="right")
        bad_data_rows = bad_idx + 1 + shift
    else:
        bad_data_rows = np.empty(0, np.int64)
    lines = np.sort(np.concatenate([skipped_idx, bad_data_rows])) + header_lines
    if lines.size:
        first = ", ".join(map(str, lines[:10].tolist()))
        warnings.warn(MalformedRowsWarning(f"{path.name}: skipped {lines.size:,} malformed row(s) (lines {first}"
                                           f"{', ...' if lines.size > 10 else ''})"), stacklevel=4)
    out = np.empty(int(ok.sum()), dtype=dtype)
    for name in dtype.names:
        sub = dtype.fields[name][0]
        k = max(1, int(np.prod(sub.shape)))
        if k == 1:
            arr = values[name][ok]
        else:
            arr = np.column_stack([values[f"{name}[{j}]"][ok] for j in range(k)])
        if name.lower() in ("rgb", "rgba") and sub.base.itemsize == 4:  # PCL writes a packed colour as its uint32
            fin = np.nan_to_num(arr, nan=0.0)
            as_int = bool(fin.size) and np.all(fin == np.round(fin)) and fin.max(initial=0) >= 1
            bits = fin.astype(np.uint32) if as_int else fin.astype(np.float32).view(np.uint32)
            out[name] = bits.view(sub.base).reshape(out[name].shape)
        elif sub.base.kind == "f":
            out[name] = arr.reshape(out[name].shape)
        else:  # an integer written as text; a packed rgb written as an integer
            out[name] = np.nan_to_num(arr, nan=0).astype(sub.base).reshape(out[name].shape)
    if len(out) + lines.size != points and points:
        warnings.warn(MalformedRowsWarning(f"{path.name}: the PCD header says {points:,} points, the file holds "
                                           f"{len(out) + lines.size:,} rows"), stacklevel=4)
    return out, int(lines.size)


def _packed_rgb(arr: np.ndarray) -> np.ndarray:
    """uint8 (N, 3) of PCL's packed colour (0x00RRGGBB in a float32's or a uint32's bits)."""
    a = np.ascontiguousarray(arr)
    if a.dtype.itemsize == 4:
        bits = a.view(np.uint32)
    elif a.dtype.kind == "f":  # an ascii float64 of a float32's bits
        bits = a.astype(np.float32).view(np.uint32)
    else:
        bits = a.astype(np.uint32)
    return np.column_stack([(bits >> 16) & 255, (bits >> 8) & 255, bits & 255]).astype(np.uint8)


def _quat_matrix(qw: float, qx: float, qy: float, qz: float) -> np.ndarray:
    n = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)  # (about 1: _layout refuses any other)
    w, x, y, z = qw / n, qx / n, qy / n, qz / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def read_pcd(path: str | Path) -> RawCloud:
    """Read a PCD file (see the module docstring).

    Returns
    -------
    RawCloud

    Raises
    ------
    DataFormatError
        Not PCD, no x, y, z, a header that does not match its data.
    """
    path = Path(path)
    with open(path, "rb") as fh:
        head = fh.read(max_header_bytes)
    entries, offset, header_lines = _header(path, head)
    names, types, counts, width, height, points, vp, kind = _layout(path, entries)
    from .._limits import require_memory

    size = path.stat().st_size
    dtype0 = _dtype(names, types, counts)
    held = min(points, size // max(1, dtype0.itemsize if kind == "binary" else 2 * len(names)))  # what can be there
    require_memory(size + held * (dtype0.itemsize + bytes_per_point_work) * (3 if kind == "ascii" else 1),
                   what=f"{path.name}: {held:,} points", hint="a smaller or voxel-filtered cloud")
    with open(path, "rb") as fh:
        data = fh.read()
    raw = memoryview(data)
    low = [n.lower() for n in names]
    if not {"x", "y", "z"} <= set(low):
        raise DataFormatError(f"{path.name}: PCD points have no x, y, z (fields: {' '.join(names)[:120]})")
    dtype = _dtype(names, types, counts)
    skipped = 0
    if kind == "binary":
        rec = _read_binary(path, raw, offset, dtype, points)
    elif kind == "binary_compressed":
        rec = _read_compressed(path, raw, offset, dtype, points)
    else:
        rec, skipped = _read_ascii(path, raw, offset, dtype, header_lines, points)
    by = {n.lower(): n for n in names}
    xyz = np.column_stack([np.asarray(rec[by[c]], np.float64).reshape(len(rec)) for c in "xyz"])
    rgb = None
    for key in ("rgb", "rgba"):
        if key in by:
            col = rec[by[key]]
            rgb = _packed_rgb(col) if col.ndim == 1 else np.asarray(col[:, :3])
            break
    else:
        for trio in (("r", "g", "b"), ("red", "green", "blue")):
            if set(trio) <= set(by):
                rgb = np.column_stack([rec[by[c]] for c in trio])
                break
    intensity = None
    for key in ("intensity", "i"):
        if key in by:
            intensity = np.asarray(rec[by[key]], np.float64).reshape(len(rec))
            break
    taken = {"x", "y", "z", "rgb", "rgba", "r", "g", "b", "red", "green", "blue", "intensity", "i"}
    fields = {n: np.asarray(rec[n]) for n in names
              if n.lower() not in taken and not n.startswith("_") and rec.dtype[n].kind in "iub"
              and rec.dtype[n].shape == ()}
    notes = []
    no_return = 0
    if height > 1:  # an organised cloud: NaN points are pixels with no return
        bad = ~np.isfinite(xyz).all(axis=1)
        no_return = int(bad.sum())
        if no_return:
            keep = ~bad
            xyz = xyz[keep]
            rgb = None if rgb is None else rgb[keep]
            intensity = None if intensity is None else intensity[keep]
            fields = {k: v[keep] for k, v in fields.items()}
            notes.append(f"{path.name}: an organised {width} x {height} cloud; {no_return:,} pixels with no return "
                         "(NaN) skipped")
    if len(xyz) == 0:
        from ..errors import EmptyDataError

        why = (f"POINTS {points}" if points == 0 else
               f"all {no_return:,} points are NaN (no return)" if no_return else "no row holds a point")
        raise EmptyDataError(f"{path.name}: the PCD holds no point ({why})")
    t, q = vp[:3], vp[3:]
    if not (np.allclose(t, 0) and np.allclose(np.abs(q), [1, 0, 0, 0])):
        xyz = xyz @ _quat_matrix(*q).T + t
        notes.append(f"{path.name}: VIEWPOINT {' '.join(f'{v:g}' for v in vp)} applied to the points")
    return RawCloud(xyz, rgb, intensity, fields, None, no_return, notes, skipped_rows=skipped)

