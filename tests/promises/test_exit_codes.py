"""Promise: every bad input, bad reply or full disk ends in one line and its documented exit code (2 for input,
4 or the fallback for the VLM), never "internal error" (exit 1) (issue 21, items 13-21)."""
from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import numpy as np
import pytest

from panav.cli import main
from panav.errors import ExitStatus
from tests.selection.conftest import Reply

HUGE = "9" * 5000


def run(capsys, *args):
    code = main([str(a) for a in args])
    cap = capsys.readouterr()
    assert "internal error" not in cap.err and "Traceback" not in cap.err, cap.err
    return code, cap.out, cap.err


def vlm_plan(capsys, mapdir, out, server, *extra, selector="vlm"):
    return run(capsys, "plan", mapdir, "--start", "office_1", "--goal", "WC_1", "-o", out, "--selector", selector,
               "--vlm-base-url", server.url, "--vlm-model", "m", "--vlm-retries", "0", *extra)


@pytest.mark.parametrize("content", [
    json.dumps({"path_id": HUGE}),  # 5000 digits as a string
    '{"path_id": ' + HUGE + "}",  # as a number
    "[" * 50_000 + "]" * 50_000,  # nested too deeply
    '{"path_id": ' + "[" * 50_000 + "]" * 50_000 + "}",
])
def test_unreadable_ids_are_invalid_votes_and_the_fallback_applies(small_mapdir, tmp_path, capsys, vlm_server,
                                                                   content):
    vlm_server.script = lambda i, body: Reply(content)
    code, _, err = vlm_plan(capsys, small_mapdir, tmp_path / "p", vlm_server, "--on-vlm-failure", "shortest")
    assert code == 0 and "used the shortest selector" in err
    code, _, err = vlm_plan(capsys, small_mapdir, tmp_path / "q", vlm_server)
    assert code == ExitStatus.VLM_FAILURE


def test_a_deeply_nested_envelope_is_a_malformed_reply(small_mapdir, tmp_path, capsys, vlm_server):
    vlm_server.script = lambda i, body: Reply(raw=("{\"choices\": " + "[" * 50_000 + "]" * 50_000 + "}").encode())
    code, _, err = vlm_plan(capsys, small_mapdir, tmp_path / "p", vlm_server)
    assert code == ExitStatus.VLM_FAILURE and "malformed" in err


def test_an_overflowing_sensitivity_is_no_weight(small_mapdir, tmp_path, capsys, vlm_server):
    vlm_server.script = lambda i, body: Reply('{"sensitivity": {"office_2": 1' + "0" * 400 + "}}")
    code, _, err = vlm_plan(capsys, small_mapdir, tmp_path / "p", vlm_server, "--on-vlm-failure", "shortest",
                            selector="privacy-path-vlm")
    assert code == 0 and "shortest" in err


@pytest.mark.parametrize("usage", ['{"prompt_tokens": 1, "completion_tokens": 1, "total_tokens": 2, "cost": NaN}',
                                   '{"prompt_tokens": 1, "completion_tokens": 1, "total_tokens": 2, "cost": 1e999}'])
def test_a_nan_or_infinite_usage_never_breaks_plan_json(small_mapdir, tmp_path, capsys, vlm_server, usage):
    envelope = ('{"id": "x", "object": "chat.completion", "created": 0, "model": "m", "choices": [{"index": 0, '
                '"message": {"role": "assistant", "content": "{\\"path_id\\": 0}"}, "finish_reason": "stop"}], '
                '"usage": ' + usage + '}')
    vlm_server.script = lambda i, body: Reply(raw=envelope.encode())
    code, _, err = vlm_plan(capsys, small_mapdir, tmp_path / "p", vlm_server, "--votes", "1")
    assert code == 0, err
    json.loads((tmp_path / "p" / "plan.json").read_text())  # strict JSON: no NaN


def test_user_text_that_looks_like_markup_is_printed_as_text(small_dataset, tmp_path, capsys):
    rooms = Path(small_dataset["rooms_file"])
    text = rooms.read_text()
    assert "type: office" in text
    (tmp_path / "r.yaml").write_text(text.replace("type: office", "type: '[/bold]'", 1))
    out = tmp_path / "odd [/x] name"
    code, _, err = run(capsys, "build", small_dataset["ply"], "--rooms", tmp_path / "r.yaml", "-o", out,
                       "--resolution", "0.05")
    assert code == 0, err
    for cmd in ("info", "rooms"):
        code, out_text, _ = run(capsys, cmd, out)
        assert code == 0 and ("[/x]" in out_text or "[/bold]" in out_text)


def test_an_unusable_cache_folder_is_a_warning_not_an_error(small_mapdir, small_dataset, tmp_path, capsys,
                                                             monkeypatch):
    blocker = tmp_path / "cache-is-a-file"
    blocker.write_text("")
    monkeypatch.setenv("PANAV_CACHE_DIR", str(blocker))
    code, _, err = run(capsys, "build", small_dataset["s3dis"], "-o", tmp_path / "m")
    assert code == 0 and "without the cache" in err and err.count("without the cache") == 1, err


def test_a_full_disk_is_one_line_and_nothing_half_written(small_mapdir, tmp_path, capsys, monkeypatch):
    import panav.render as render

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "p" / "overview.png"))

    monkeypatch.setattr(render, "save_plan_pictures", full)
    code, _, err = run(capsys, "plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "-o", tmp_path / "p")
    assert code == ExitStatus.BAD_INPUT and "No space left" in err and "MB free" in err
    assert not (tmp_path / "p").exists() and not list(tmp_path.glob(".p.*"))
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    code, _, err = run(capsys, "evaluate", "--episodes", eps, "-o", tmp_path / "ev", "--selectors", "shortest")
    assert code == ExitStatus.BAD_INPUT and "No space left" in err
    assert not list((tmp_path / "ev" / "episodes").glob("*"))  # the unfinished episode's folder is gone


@pytest.mark.parametrize("what", ["episodes", "results", "plan"])
def test_malformed_or_non_utf8_files_exit_2(small_mapdir, tmp_path, capsys, what):
    if what == "episodes":
        (tmp_path / "e.yaml").write_bytes(b"episodes:\n- {area: \xff\xfe, start: a, goal: b}\n")
        code, _, err = run(capsys, "evaluate", "--episodes", tmp_path / "e.yaml", "-o", tmp_path / "ev")
        assert code == 2 and "UTF-8" in err
        return
    folder = tmp_path / what
    assert run(capsys, "plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "-o", folder)[0] == 0
    name = "plan.json"
    if what == "results":
        from panav._io import write_marker

        (folder / "results.json").write_text('{"episodes": [], "summary": ')
        write_marker(folder, "evaluation")
        name = "results.json"
    else:
        (folder / name).write_text((folder / name).read_text()[:50])
    code, _, err = run(capsys, "report", folder)
    assert code == 2 and name in err


@pytest.mark.parametrize("line,needle", [("votes = 1.9", "whole number"), ("votes = true", "whole number"),
                                         ('temperature = "hot"', "float")])
def test_config_values_of_the_wrong_type_are_refused(small_mapdir, tmp_path, capsys, line, needle):
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'[vlm]\nmodel = "m"\n{line}\n')
    code, _, err = run(capsys, "plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "-o", tmp_path / "p",
                       "--config", cfg)
    assert code == 2 and needle in err


def test_an_empty_area_names_the_episode(tmp_path, capsys):
    (tmp_path / "e.yaml").write_text("episodes:\n- {area: '', start: a, goal: b}\n")
    code, _, err = run(capsys, "evaluate", "--episodes", tmp_path / "e.yaml", "-o", tmp_path / "ev")
    assert code == 2 and "episode #1" in err and "area" in err


def test_a_georeferenced_export_carries_no_wrong_crs(tmp_path):
    from panav.export.nav2 import MAP_FRAME_CRS, _collection
    from panav.maps import MapBundle

    class Maps:  # only the frame matters here
        rooms = ()

    local = _collection("rooms", [], None)
    assert local["crs"] == MAP_FRAME_CRS
    geo = _collection("rooms", [], MapBundle(Maps(), frame_offset_m=(500000.0, 5000000.0, 0.0)))
    assert "crs" not in geo


def test_a_closed_door_is_named_not_the_robot_radius(small_built, tmp_path, capsys):
    """The only door of office_1 closed on the map: the error names the passage and where it is."""
    from dataclasses import replace

    import numpy as np

    from panav.maps import save_bundle

    b = small_built.bundle
    m = b.maps
    ids = {r.name: r.id for r in m.rooms}
    office = m.room_id == ids["office_1"]
    near = np.zeros_like(office)
    near[1:, :] |= office[:-1, :]
    near[:-1, :] |= office[1:, :]
    near[:, 1:] |= office[:, :-1]
    near[:, :-1] |= office[:, 1:]
    door = near & ~office & (m.room_id >= 0)  # the cells of the other rooms that touch office_1
    r, c = np.nonzero(door)
    closed = m.traversable.copy()
    rr, cc = np.ogrid[:closed.shape[0], :closed.shape[1]]
    for y, x in zip(r[::5], c[::5]):  # a wall across every cell where office_1 meets another room
        closed[(rr - y) ** 2 + (cc - x) ** 2 <= 12 ** 2] = False
    closed[office] = m.traversable[office]  # office_1 itself stays open: only the way out is shut
    save_bundle(replace(b, maps=replace(m, traversable=closed)), tmp_path / "m")
    code, _, err = run(capsys, "plan", tmp_path / "m", "--start", "office_1", "--goal", "WC_1", "-o", tmp_path / "p")
    assert code == ExitStatus.NO_ROUTE and "office_1" in err and "blocked" in err and "near (" in err
    assert "closed door" in err


def test_a_las_whose_header_lies_about_its_point_count_says_why(tmp_path, capsys):
    laspy = pytest.importorskip("laspy")
    import numpy as np

    hdr = laspy.LasHeader(point_format=3, version="1.2")
    las = laspy.LasData(hdr)
    las.x, las.y, las.z = np.arange(100.0), np.arange(100.0), np.zeros(100)
    las.write(str(tmp_path / "s.las"))
    data = (tmp_path / "s.las").read_bytes()
    (tmp_path / "s.las").write_bytes(data[: len(data) - 20 * 34])  # 20 points fewer than the header says
    code, _, err = run(capsys, "build", tmp_path / "s.las", "--rooms", "auto", "-o", tmp_path / "m")
    assert "the header says 100 points, the file holds 80" in err and "()" not in err
    (tmp_path / "t.las").write_bytes(data[:200])  # the header itself cut: unreadable, and said why
    code, _, err = run(capsys, "build", tmp_path / "t.las", "--rooms", "auto", "-o", tmp_path / "m")
    assert code == 2 and "not a readable LAS/LAZ file (" in err and "()" not in err


# --- round 4 (issue 29, items 13 and 15-17) -----------------------------------------------------------------


def _pcd(path, header: str, body: bytes = b"") -> Path:
    path.write_bytes(("VERSION .7\n" + header.strip() + "\n").encode() + body)
    return path


@pytest.mark.parametrize("header, body, needle", [
    ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA binary", b"",
     "POINTS 0"),
    ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 2\nPOINTS 4\nDATA binary",
     np.full(12, np.nan, np.float32).tobytes(), "NaN"),
    ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 2 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary",
     np.zeros(4, np.float32).tobytes(), "COUNT 2"),
    ("FIELDS x y z i\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1000000000000\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n"
     "DATA binary", np.zeros(4, np.float32).tobytes(), "COUNT"),
    ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 1e300 0 0 1 0 0 0\nPOINTS 1\n"
     "DATA ascii", b"1 2 3\n", "VIEWPOINT"),
    ("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 0 0 0 0\nPOINTS 1\n"
     "DATA ascii", b"1 2 3\n", "quaternion"),
])
def test_a_pcd_that_holds_no_usable_point_exits_2_saying_why(tmp_path, capsys, header, body, needle):
    code, _, err = run(capsys, "build", _pcd(tmp_path / "c.pcd", header, body), "--rooms", "auto", "-o",
                       tmp_path / "m")
    assert code == ExitStatus.BAD_INPUT and needle in err, err


def test_non_ascii_bytes_in_an_ascii_pcd_are_malformed_rows(tmp_path):
    from panav.errors import MalformedRowsWarning
    from panav.ingest.pcd import read_pcd

    p = _pcd(tmp_path / "a.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\n"
             "DATA ascii", b"1 2 3\n4 \xff\xfe 6\n7 8 9\n")
    with pytest.warns(MalformedRowsWarning, match="skipped 1 malformed row"):
        c = read_pcd(p)
    np.testing.assert_allclose(c.xyz, [[1, 2, 3], [7, 8, 9]])


def test_a_privacy_weight_beyond_float32_is_refused(small_mapdir, tmp_path, capsys):
    code, _, err = run(capsys, "plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "-o", tmp_path / "p",
                       "--selector", "privacy-path", "--privacy-weight", "1e39")
    assert code == ExitStatus.BAD_INPUT and "--privacy-weight" in err and "RuntimeWarning" not in err


def test_a_full_disk_names_the_outputs_file_system_not_the_current_folder(small_mapdir, tmp_path, capsys,
                                                                         monkeypatch):
    import panav._io as io

    real = io.write_marker

    def full(folder, kind, **k):  # a write() that fails names no file
        if kind != io.TEMPORARY:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(folder, kind, **k)

    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    monkeypatch.setattr(io, "write_marker", full)
    out = tmp_path / "outputs" / "p"
    code, _, err = run(capsys, "plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "-o", out)
    assert code == ExitStatus.BAD_INPUT and str(out.parent) in err and str(elsewhere) not in err, err
    monkeypatch.setattr(io, "write_marker", lambda *a, **k: (_ for _ in ()).throw(
        OSError(errno.EROFS, os.strerror(errno.EROFS))) if a[1] != io.TEMPORARY else real(*a, **k))
    code, _, err = run(capsys, "plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "-o", out)
    assert code == ExitStatus.BAD_INPUT and "read-only" in err and "free some space" not in err, err


def test_each_message_names_its_own_option_and_file(small_mapdir, tmp_path, capsys):
    import shutil

    m = tmp_path / "m"
    shutil.copytree(small_mapdir, m)
    robot = tmp_path / "robot.yaml"
    robot.write_text("image: robot.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    code, _, err = run(capsys, "align", m, "--to", robot, "--near", "1,2")
    assert code == 2 and "--near" in err and "--align" not in err
    (tmp_path / "r100.yaml").write_text("image: robot.pgm\nresolution: 100\norigin: [0, 0, 0]\n")
    code, _, err = run(capsys, "build", tmp_path / "r100.yaml", "-o", tmp_path / "b")
    assert code == 2 and "'resolution'" in err and "--seg-resolution" not in err
    (tmp_path / "dev.yaml").write_text("image: /dev/zero\nresolution: 0.05\norigin: [0, 0, 0]\n")
    code, _, err = run(capsys, "build", tmp_path / "dev.yaml", "-o", tmp_path / "b")
    assert code == 2 and "not a regular file" in err
    code, _, err = run(capsys, "build", tmp_path / "no\nsuch.ply", "-o", tmp_path / "b")
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) <= 2 and "no\\nsuch.ply" in lines[0], err


@pytest.mark.parametrize("negate", ["0.5", "true", "2"])
def test_negate_is_read_as_map_server_reads_it(tmp_path, capsys, negate):
    from PIL import Image

    Image.fromarray(np.full((20, 20), 254, np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text(f"image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: {negate}\n")
    code, _, err = run(capsys, "build", tmp_path / "m.yaml", "-o", tmp_path / "b")
    assert code == 2 and "negate" in err


def test_one_nan_vertex_skips_its_faces_not_the_mesh(tmp_path):
    from panav.errors import MalformedRowsWarning
    from panav.ingest.mesh import read_mesh

    p = tmp_path / "m.obj"
    p.write_text("v 0 0 0\nv 4 0 0\nv 4 4 0\nv 0 4 0\nv nan 0 0\nf 1 2 3\nf 1 3 4\nf 1 2 5\n")
    with pytest.warns(MalformedRowsWarning, match="skipped 1 face"):
        c = read_mesh(p, spacing_m=0.1)
    assert len(c.xyz) > 1000 and np.isfinite(c.xyz).all()


@pytest.mark.parametrize("rotation", [[0.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0]])
def test_an_e57_pose_that_is_no_rotation_is_refused(tmp_path, capsys, rotation):
    pye57 = pytest.importorskip("pye57")
    path = tmp_path / "s.e57"
    e = pye57.E57(str(path), mode="w")
    x = np.arange(200, dtype=np.float64)
    e.write_scan_raw({"cartesianX": x, "cartesianY": x, "cartesianZ": x}, rotation=np.array(rotation),
                     translation=np.zeros(3))
    e.close()
    code, _, err = run(capsys, "build", path, "--rooms", "auto", "-o", tmp_path / "m")
    assert code == 2 and "pose" in err, err


def test_the_vlm_failure_counts_the_requests_it_made(small_mapdir, tmp_path, capsys, vlm_server):
    vlm_server.script = lambda i, body: Reply(status=500)
    code, _, err = vlm_plan(capsys, small_mapdir, tmp_path / "p", vlm_server, "--votes", "1")
    n = len(vlm_server.requests)
    assert code == ExitStatus.VLM_FAILURE and f"1 vote, {n} request" in err, (n, err)


# --- what the fuzz harness found (tests/promises/test_fuzz.py), each as a plain regression test --------------


@pytest.mark.parametrize("edits", [[("insert", 0.5, b"\0")], [("insert", 0.5, b"\0" * 5)],
                                   [("delete", 0.5, 1), ("delete", 0.75, 3)]])
def test_a_binary_pcd_with_bytes_slipped_in_its_middle_exits_cleanly(tmp_path, capsys, edits):
    """The records after the slip read shifted: huge, NaN and denormal coordinates (a histogram of 1e8 bins, a
    grid of kilometres): skipped, counted, and the rest built or refused in one line."""
    from tests.promises.fuzzing import _pcd, mutate, tiny_floor

    xyz, _, inten = tiny_floor()
    p = tmp_path / "s.pcd"
    p.write_bytes(mutate(_pcd(xyz, inten, "binary"), edits))
    import resource

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    code, _, err = run(capsys, "build", p, "--rooms", "auto", "-o", tmp_path / "m", "--resolution", "0.05")
    assert code in (0, 2) and "ran out of memory" not in err, err
    grew = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before  # [KB]; a histogram of 1e7 m took 1.5 GB
    assert grew < 500_000, grew


def test_an_obj_vertex_with_a_coordinate_missing_is_refused(tmp_path, capsys):
    p = tmp_path / "m.obj"
    p.write_text("v 0 0\nv 4 0 0\nv 4 4 0\nf 1 2 3\n")
    code, _, err = run(capsys, "build", p, "--rooms", "auto", "-o", tmp_path / "m")
    assert code == 2, err


def test_a_pgm_with_a_broken_header_is_refused(tmp_path, capsys):
    (tmp_path / "m.pgm").write_bytes(b"P5P5\n10 10\n255\n" + b"\xfe" * 100)
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    code, _, err = run(capsys, "build", tmp_path / "m.yaml", "-o", tmp_path / "b")
    assert code == 2 and "not a readable map image" in err, err


def test_a_mesh_whose_faces_hold_no_sample_is_refused(tmp_path, capsys):
    p = tmp_path / "m.obj"
    p.write_text("v 0 0 0\nv 0.001 0 0\nv 0 0.001 0\nf 1 2 3\n")
    code, _, err = run(capsys, "build", p, "--rooms", "auto", "-o", tmp_path / "m")
    assert code == 2 and "no sample" in err, err
