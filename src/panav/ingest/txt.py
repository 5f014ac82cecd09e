"""Fast, strict reader of S3DIS ``x y z r g b`` text files.

The fast path is pyarrow's multithreaded CSV reader. Any irregularity (a row with the
wrong number of fields, stray control characters, non-numeric text, NaN/inf, colours
outside 0-255) sends the file down a careful, vectorised path that finds every bad
line, skips it, and reports file, line numbers and count in one
:class:`~panav.errors.MalformedRowsWarning`. A row is never shifted or half-parsed.
"""
from __future__ import annotations

import io
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from ..errors import DataFormatError, MalformedRowsWarning

N_FIELDS = 6  # x y z r g b
_COLS = ["x", "y", "z", "r", "g", "b"]
_BLOCK = 1 << 24  # [bytes] pyarrow block size
_CHUNK = 1 << 25  # [bytes] careful-path chunk (bounds its memory to ~10x this)
_MAX_BISECT_BAD = 2000  # more unparsable lines than this: the file is not x y z r g b

_ALLOWED = np.zeros(256, dtype=bool)
for _ch in b"0123456789.+-eE \t\r\n":
    _ALLOWED[_ch] = True
_WS = np.zeros(256, dtype=bool)
for _ch in b" \t\r":
    _WS[_ch] = True
_NL = 10


@dataclass(frozen=True)
class PointTable:
    """Parsed rows of one file.

    Attributes
    ----------
    xyz : ndarray of float32, shape (N, 3)
        [m].
    rgb : ndarray of uint8, shape (N, 3)
    skipped : int
        Malformed rows skipped.
    bad_lines : tuple of int
        1-based line numbers of the skipped rows (all of them).
    """

    xyz: np.ndarray
    rgb: np.ndarray
    skipped: int = 0
    bad_lines: tuple[int, ...] = ()


def _parse_clean(buf: bytes) -> pa.Table:
    """pyarrow parse of space-separated rows; raises pa.ArrowInvalid on any irregularity."""
    from .._limits import fit_arrow_to_limits

    fit_arrow_to_limits()  # under ulimit -v, an allocation that fails raises, never aborts
    return pacsv.read_csv(
        io.BytesIO(buf),
        read_options=pacsv.ReadOptions(column_names=_COLS, use_threads=True, block_size=_BLOCK),
        parse_options=pacsv.ParseOptions(delimiter=" ", quote_char=False, double_quote=False,
                                         escape_char=False, newlines_in_values=False,
                                         ignore_empty_lines=True),
        convert_options=pacsv.ConvertOptions(column_types={c: pa.float32() for c in _COLS},
                                             strings_can_be_null=False, quoted_strings_can_be_null=False),
    )


def _columns(tbl: pa.Table) -> tuple[np.ndarray, np.ndarray]:
    n = tbl.num_rows
    xyz = np.empty((n, 3), dtype=np.float32)
    rgb = np.empty((n, 3), dtype=np.float32)
    for j, c in enumerate("xyz"):
        xyz[:, j] = tbl.column(c).to_numpy()
    for j, c in enumerate("rgb"):
        rgb[:, j] = tbl.column(c).to_numpy()
    return xyz, rgb


def _row_ok(xyz: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """Rows with finite coordinates and whole colours in 0-255 (bool (N,)); column by column, 3.5x faster than a
    reduction over each row's three values."""
    ok = np.isfinite(xyz[:, 0]) & np.isfinite(xyz[:, 1]) & np.isfinite(xyz[:, 2])
    for k in range(3):
        c = rgb[:, k]
        ok &= (c >= 0) & (c <= 255) & (c == np.floor(c))
    return ok


def _careful_chunk(raw: np.ndarray):
    """Validate the lines of one chunk (whole lines only).

    Returns (clean_bytes, good_line_index, bad_line_index, n_lines); indices are
    0-based within the chunk.
    """
    if raw.size == 0:
        return b"", np.empty(0, np.int64), np.empty(0, np.int64), 0
    if raw[-1] != _NL:
        raw = np.concatenate([raw, np.array([_NL], np.uint8)])
    is_nl = raw == _NL
    line = np.cumsum(is_nl, dtype=np.int64)
    line -= is_nl  # each byte's 0-based line; the newline belongs to its line
    n_lines = int(line[-1]) + 1
    bad = np.zeros(n_lines, dtype=bool)
    bad[line[~_ALLOWED[raw]]] = True
    ws = _WS[raw] | is_nl
    prev_ws = np.empty_like(ws)
    prev_ws[0] = True
    prev_ws[1:] = ws[:-1]
    tok_start = ~ws & prev_ws
    fields = np.bincount(line[tok_start], minlength=n_lines)
    blank = fields == 0
    bad |= ~blank & (fields != N_FIELDS)
    good = ~bad & ~blank
    # Rebuild the good lines as "a b c d e f\n": drop leading/trailing/repeated blanks.
    ts_idx = np.flatnonzero(tok_start)
    first_tok = np.full(n_lines, np.iinfo(np.int64).max, dtype=np.int64)
    uniq, first_pos = np.unique(line[ts_idx], return_index=True)
    first_tok[uniq] = ts_idx[first_pos]
    pos = np.arange(raw.size, dtype=np.int64)
    nxt_tok = np.zeros_like(ws)
    nxt_tok[:-1] = tok_start[1:]
    keep_ws = _WS[raw] & nxt_tok & (first_tok[line] < pos)
    keep = good[line] & (~ws | keep_ws | is_nl)
    clean = raw[keep].copy()
    clean[_WS[clean]] = ord(" ")
    return clean.tobytes(), np.flatnonzero(good), np.flatnonzero(bad), n_lines


def _bisect_parse(clean: bytes, n_lines: int):
    """Parse ``clean`` (n_lines lines); lines pyarrow rejects are found by bisection.

    Returns (xyz, rgb, parsed_line_positions, rejected_line_positions), positions
    0-based among the lines of ``clean``.
    """
    if n_lines == 0:
        empty = np.empty((0, 3), np.float32)
        return empty, empty, np.empty(0, np.int64), np.empty(0, np.int64)
    try:
        xyz, rgb = _columns(_parse_clean(clean))
        if len(xyz) != n_lines:  # defensive: never accept a shifted parse
            raise pa.ArrowInvalid("row count mismatch")
        return xyz, rgb, np.arange(n_lines), np.empty(0, np.int64)
    except pa.ArrowInvalid:
        pass
    arr = np.frombuffer(clean, dtype=np.uint8)
    ends = np.flatnonzero(arr == _NL) + 1  # end offset of each line
    starts = np.concatenate([[0], ends[:-1]])
    parts_xyz, parts_rgb, parsed, rejected = [], [], [], []
    stack = [(0, n_lines)]
    while stack:
        lo, hi = stack.pop()
        try:
            tbl = _parse_clean(clean[starts[lo]:ends[hi - 1]])
            if tbl.num_rows != hi - lo:
                raise pa.ArrowInvalid("row count mismatch")
            x, c = _columns(tbl)
            parts_xyz.append(x)
            parts_rgb.append(c)
            parsed.append(np.arange(lo, hi))
        except pa.ArrowInvalid:
            if hi - lo == 1:
                rejected.append(lo)
                if len(rejected) > _MAX_BISECT_BAD:
                    raise DataFormatError("too many unparsable rows: not an 'x y z r g b' text file") from None
            else:
                mid = (lo + hi) // 2
                stack.append((mid, hi))
                stack.append((lo, mid))
    if parsed:
        order = np.argsort(np.concatenate(parsed), kind="stable")
        xyz = np.concatenate(parts_xyz)[order]
        rgb = np.concatenate(parts_rgb)[order]
        pos = np.concatenate(parsed)[order]
    else:
        xyz = np.empty((0, 3), np.float32)
        rgb = np.empty((0, 3), np.float32)
        pos = np.empty(0, np.int64)
    return xyz, rgb, pos, np.asarray(rejected, dtype=np.int64)


def _careful(data: bytes) -> PointTable:
    raw_all = np.frombuffer(data, dtype=np.uint8)
    xyz_parts, rgb_parts, bad_lines = [], [], []
    start, line_offset = 0, 0
    while start < len(data):
        end = min(start + _CHUNK, len(data))
        if end < len(data):
            nl = data.find(b"\n", end)
            end = len(data) if nl < 0 else nl + 1
        clean, good_idx, bad_idx, n_lines = _careful_chunk(raw_all[start:end])
        bad_lines.append(bad_idx + line_offset)
        xyz, rgb, pos, rejected = _bisect_parse(clean, len(good_idx))
        bad_lines.append(good_idx[rejected] + line_offset)
        ok = _row_ok(xyz, rgb)
        bad_lines.append(good_idx[pos[~ok]] + line_offset)
        xyz_parts.append(xyz[ok])
        rgb_parts.append(rgb[ok])
        line_offset += n_lines
        start = end
    bad = np.sort(np.concatenate(bad_lines)) + 1 if bad_lines else np.empty(0, np.int64)
    xyz = np.concatenate(xyz_parts) if xyz_parts else np.empty((0, 3), np.float32)
    rgb = np.concatenate(rgb_parts) if rgb_parts else np.empty((0, 3), np.float32)
    return PointTable(xyz, rgb.astype(np.uint8), int(bad.size), tuple(int(v) for v in bad))


def format_bad_lines(lines: tuple[int, ...], *, limit: int = 10) -> str:
    """'lines 3, 17, 18 and 4 more' for a warning."""
    shown = ", ".join(str(v) for v in lines[:limit])
    more = f" and {len(lines) - limit} more" if len(lines) > limit else ""
    return f"line{'s' if len(lines) > 1 else ''} {shown}{more}"


def warn_malformed(path: str | os.PathLike, table: PointTable) -> None:
    """Emit the one warning per file about skipped rows (nothing if none)."""
    if table.skipped:
        warnings.warn(MalformedRowsWarning(
            f"{path}: skipped {table.skipped} malformed row{'s' if table.skipped > 1 else ''} "
            f"({format_bad_lines(table.bad_lines)})"), stacklevel=3)


def read_xyzrgb(path: str | os.PathLike, *, warn: bool = True) -> PointTable:
    """Read an S3DIS ``x y z r g b`` text file.

    Parameters
    ----------
    path : path-like
        The file.
    warn : bool, keyword-only
        Emit one :class:`MalformedRowsWarning` when rows were skipped.

    Returns
    -------
    PointTable
        ``xyz`` float32 (N, 3) [m], ``rgb`` uint8 (N, 3), and the skipped rows.

    Raises
    ------
    DataFormatError
        The file cannot be read, or is not an ``x y z r g b`` file at all.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DataFormatError(f"cannot read {path}: {exc.strerror or exc}") from exc
    table = None
    try:
        xyz, rgb = _columns(_parse_clean(data))
        if _row_ok(xyz, rgb).all():
            table = PointTable(xyz, rgb.astype(np.uint8))
    except pa.ArrowInvalid:
        pass
    if table is None:
        try:
            table = _careful(data)
        except DataFormatError as exc:
            raise DataFormatError(f"{path}: {exc.message}") from None
    if warn:
        warn_malformed(path, table)
    return table
