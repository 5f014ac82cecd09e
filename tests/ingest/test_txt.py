"""The strict S3DIS text reader: fast path, malformed rows, line numbers, no column shift."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from panav.errors import DataFormatError, MalformedRowsWarning
from panav.ingest import read_xyzrgb

GOOD = ["1.000 2.000 3.000 10 20 30", "-4.5 5.25 -6.125 0 128 255", "7 8 9 1 2 3"]


def _write(tmp_path, lines, name="room.txt", eol="\n"):
    p = tmp_path / name
    p.write_bytes(eol.join(lines).encode("latin-1") + eol.encode())
    return p


def test_clean_file_parses_exactly_without_warning(tmp_path):
    p = _write(tmp_path, GOOD)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        t = read_xyzrgb(p)
    np.testing.assert_array_equal(t.xyz, np.array([[1, 2, 3], [-4.5, 5.25, -6.125], [7, 8, 9]], np.float32))
    np.testing.assert_array_equal(t.rgb, np.array([[10, 20, 30], [0, 128, 255], [1, 2, 3]], np.uint8))
    assert t.xyz.dtype == np.float32 and t.rgb.dtype == np.uint8
    assert t.skipped == 0 and t.bad_lines == ()


@pytest.mark.parametrize("bad", [
    "1.0 2.0 3.0 10 20",              # too few fields
    "1.0 2.0 3.0 10 20 30 40",        # too many fields
    "1.0 2.0 3.0 10 20\x1d30",        # stray control character (as in S3DIS Area_5)
    "1.0 abc 3.0 10 20 30",           # non-numeric text
    "nan 2.0 3.0 10 20 30",           # NaN
    "1.0 inf 3.0 10 20 30",           # inf
    "1.0 2.0 3.0 10 20 300",          # colour out of range
    "1.0 2.0 3.0 10.5 20 30",         # fractional colour
    "1.2.3 2.0 3.0 10 20 30",         # passes the character test, fails to parse
    "1.0 2.0 3.0 -- 20 30",
])
def test_malformed_row_is_skipped_counted_and_located(tmp_path, bad):
    p = _write(tmp_path, [GOOD[0], bad, GOOD[1], GOOD[2]])
    with pytest.warns(MalformedRowsWarning) as rec:
        t = read_xyzrgb(p)
    assert len(rec) == 1
    msg = str(rec[0].message)
    assert str(p) in msg and "1 malformed row" in msg and "line 2" in msg
    assert t.skipped == 1 and t.bad_lines == (2,)
    np.testing.assert_array_equal(t.xyz[:, 0], np.array([1.0, -4.5, 7.0], np.float32))  # no shift
    np.testing.assert_array_equal(t.rgb[:, 2], np.array([30, 255, 3], np.uint8))


def test_irregular_whitespace_and_crlf_and_blank_lines_are_not_errors(tmp_path):
    lines = ["  1.0   2.0 3.0\t10 20 30  ", "", "-4.5 5.25 -6.125 0 128 255", "   ", "7 8 9 1 2 3"]
    p = _write(tmp_path, lines, eol="\r\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        t = read_xyzrgb(p)
    assert t.skipped == 0
    np.testing.assert_array_equal(t.xyz[:, 2], np.array([3.0, -6.125, 9.0], np.float32))


def test_many_bad_lines_are_all_reported_with_one_warning(tmp_path):
    lines = [GOOD[i % 3] if i % 7 else "garbage row" for i in range(1, 200)]
    p = _write(tmp_path, lines)
    with pytest.warns(MalformedRowsWarning) as rec:
        t = read_xyzrgb(p)
    expected = tuple(i for i in range(1, 200) if i % 7 == 0)
    assert len(rec) == 1 and t.bad_lines == expected and t.skipped == len(expected)
    assert "and " in str(rec[0].message)  # long lists are shortened in the message


def test_file_without_final_newline_and_empty_file(tmp_path):
    p = tmp_path / "a.txt"
    p.write_bytes(b"1 2 3 4 5 6\n7 8 9 10 11 12")
    assert len(read_xyzrgb(p).xyz) == 2
    e = tmp_path / "e.txt"
    e.write_bytes(b"")
    assert len(read_xyzrgb(e).xyz) == 0


def test_not_a_point_file_is_a_format_error(tmp_path):
    p = tmp_path / "x.txt"
    p.write_bytes(b"\n".join(b"1.2.3 4.5.6 7 8 9 10" for _ in range(2500)))
    with pytest.raises(DataFormatError):
        read_xyzrgb(p)


def test_unreadable_file_is_a_format_error(tmp_path):
    with pytest.raises(DataFormatError):
        read_xyzrgb(tmp_path / "missing.txt")


_row = st.tuples(st.floats(-100, 100, allow_nan=False, width=32), st.floats(-100, 100, allow_nan=False, width=32),
                 st.floats(-100, 100, allow_nan=False, width=32), st.integers(0, 255), st.integers(0, 255),
                 st.integers(0, 255))
_bad = st.sampled_from(["1 2 3", "a b c d e f", "1 2 3 4 5 6 7", "nan 1 2 3 4 5", "1 2 3 4 5 999", "\x00",
                        "1e 2 3 4 5 6", "- 1 2 3 4 5"])


@settings(max_examples=40, deadline=None)
@given(st.lists(st.one_of(_row.map(lambda r: ("ok", r)), _bad.map(lambda b: ("bad", b))), min_size=1, max_size=60))
def test_property_good_rows_survive_exactly_bad_rows_are_located(tmp_path_factory, rows):
    tmp = tmp_path_factory.mktemp("prop")
    lines = [(" ".join(f"{v:.3f}" for v in r[1][:3]) + " " + " ".join(str(v) for v in r[1][3:])) if r[0] == "ok"
             else r[1] for r in rows]
    p = _write(tmp, lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t = read_xyzrgb(p)
    good = [r[1] for r in rows if r[0] == "ok"]
    assert t.bad_lines == tuple(i + 1 for i, r in enumerate(rows) if r[0] == "bad")
    expect = np.array([[float(f"{v:.3f}") for v in g[:3]] for g in good], np.float32).reshape(-1, 3)
    np.testing.assert_array_equal(t.xyz, expect)
    np.testing.assert_array_equal(t.rgb, np.array([g[3:] for g in good], np.uint8).reshape(-1, 3))
