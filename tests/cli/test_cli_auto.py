"""Own scans with no hand-drawn rooms: build --rooms auto -> rooms.yaml -> build --rooms -> plan -> export nav2;
georeferenced scans; the errors."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from panav.cli import main
from panav.errors import ExitStatus

UTM = (500000.0, 5000000.0)  # [m]


def run(capsys, *args):
    code = main([str(a) for a in args])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.fixture(scope="module")
def auto_map(small_auto_mapdir, tmp_path_factory):
    """A copy of ``panav build PLY --rooms auto`` (this module's tests write into it and beside it)."""
    import shutil

    out = tmp_path_factory.mktemp("auto") / "map"
    shutil.copytree(small_auto_mapdir, out)
    return out


def scene(d: Path) -> dict:
    return json.loads((d / "scene.json").read_text())


def test_auto_build_finds_the_rooms_and_writes_an_editable_rooms_file(auto_map, small_dataset):
    truth = small_dataset["truth_data"]
    s = scene(auto_map)
    types = [r["type"] for r in s["rooms"]]
    assert types.count("hallway") >= sum(r["type"] == "hallway" for r in truth["rooms"]) - 1
    assert len(types) - types.count("hallway") == sum(r["type"] != "hallway" for r in truth["rooms"])
    assert s["topology_rule"] == "free-space" and s["segmentation"]["passages"]
    assert all(r["name"].split("_")[0] in ("hallway", "room", "storage") for r in s["rooms"])
    text = (auto_map / "rooms.yaml").read_text()
    assert text.startswith("# panav: rooms and hallway segments found")
    listed = yaml.safe_load(text)["rooms"]
    assert [r["name"] for r in listed] == [r["name"] for r in s["rooms"]]
    assert (auto_map / "rooms.png").is_file()
    # every room the truth has a door for is joined to a hallway
    hall = {r["name"] for r in s["rooms"] if r["type"] == "hallway"}
    joined = {e["a"] for e in s["edges"]} | {e["b"] for e in s["edges"]}
    assert {r["name"] for r in s["rooms"] if r["type"] != "hallway"} <= joined
    assert all(e["a"] in hall or e["b"] in hall for e in s["edges"])


def test_the_rooms_file_is_accepted_back_and_gives_the_same_map(auto_map, small_dataset, tmp_path, capsys):
    code, out, err = run(capsys, "-q", "build", small_dataset["ply"], "--rooms", auto_map / "rooms.yaml",
                         "-o", tmp_path / "again")
    assert code == 0, err
    a, b = scene(auto_map), scene(tmp_path / "again")
    assert [(r["name"], r["type"]) for r in a["rooms"]] == [(r["name"], r["type"]) for r in b["rooms"]]
    assert {(e["a"], e["b"]) for e in a["edges"]} == {(e["a"], e["b"]) for e in b["edges"]}
    assert (tmp_path / "again" / "rooms.yaml").read_text() == (auto_map / "rooms.yaml").read_text()
    # the input may not be replaced by its own output
    code, _, err = run(capsys, "-q", "build", small_dataset["ply"], "--rooms", auto_map / "rooms.yaml",
                       "-o", auto_map)
    assert code == ExitStatus.BAD_INPUT and "would replace the input" in err
    assert (auto_map / "rooms.yaml").is_file()


def test_auto_map_plans_and_exports_to_nav2(auto_map, tmp_path, capsys):
    s = scene(auto_map)
    rooms = [r for r in s["rooms"] if r["type"] != "hallway"]
    start, goal = rooms[0]["name"], rooms[-1]["name"]
    code, out, err = run(capsys, "-q", "plan", auto_map, "--start", start, "--goal", goal, "--selector", "privacy",
                         "--instruction", "carry a classified file", "-o", tmp_path / "plan")
    assert code == 0, err
    plan = json.loads((tmp_path / "plan" / "plan.json").read_text())
    assert plan["selected"] is not None and len(plan["candidates"]) >= 2  # corridors split: a choice exists
    code, out, err = run(capsys, "-q", "export", "nav2", auto_map, "--plan", tmp_path / "plan", "-o", tmp_path / "nav2")
    assert code == 0, err
    for f in ("map.yaml", "map.pgm", "waypoints.yaml", "rooms.geojson", "route_graph.geojson"):
        assert (tmp_path / "nav2" / f).is_file()


def shifted_ply(src: Path, dst: Path, shift) -> None:
    from plyfile import PlyData, PlyElement

    v = PlyData.read(str(src))["vertex"].data
    w = np.empty(len(v), dtype=[(n, "f8") if n in "xyz" else (n, v.dtype[n]) for n in v.dtype.names])
    for n in v.dtype.names:
        w[n] = v[n]
    w["x"] += shift[0]
    w["y"] += shift[1]
    PlyData([PlyElement.describe(w, "vertex")]).write(str(dst))


def test_a_georeferenced_scan_is_shifted_and_every_export_is_in_its_frame(auto_map, small_dataset, tmp_path,
                                                                          capsys):
    geo = tmp_path / "utm.ply"
    shifted_ply(Path(small_dataset["ply"]), geo, UTM)
    code, out, err = run(capsys, "build", geo, "--rooms", "auto", "-o", tmp_path / "geo")
    assert code == 0, err
    assert "georeferenced scan shifted to a local origin" in out
    g, a = scene(tmp_path / "geo"), scene(auto_map)
    off = np.array(g["frame_offset_m"])
    assert abs(off[0] - UTM[0]) < 1000 and abs(off[1] - UTM[1]) < 1000 and off[2] == 0
    # the same rooms as the local twin, at the same place once the shift is added back
    assert [r["type"] for r in g["rooms"]] == [r["type"] for r in a["rooms"]]
    ca = np.array([r["center_m"] for r in a["rooms"]])
    cg = np.array([r["center_m"] for r in g["rooms"]]) + off[:2] - np.array(UTM)
    assert np.abs(ca - cg).max() < 0.1
    # rooms.yaml in the scan's own (UTM) coordinates
    pa = yaml.safe_load((auto_map / "rooms.yaml").read_text())["rooms"]
    pg = yaml.safe_load((tmp_path / "geo" / "rooms.yaml").read_text())["rooms"]
    assert np.allclose(np.mean(pg[0]["polygon"], axis=0) - UTM, np.mean(pa[0]["polygon"], axis=0), atol=0.1)
    # the exports add the shift back: map origin, waypoints, room polygons
    rooms = [r["name"] for r in g["rooms"] if r["type"] != "hallway"]
    for d in (tmp_path / "geo", auto_map):
        assert main(["-q", "plan", str(d), "--start", rooms[0], "--goal", rooms[-1], "-o", str(d.parent / f"p_{d.name}"),
                     "--selector", "shortest"]) == 0
        assert main(["-q", "export", "nav2", str(d), "--plan", str(d.parent / f"p_{d.name}"),
                     "-o", str(d.parent / f"n_{d.name}")]) == 0
    capsys.readouterr()
    import re  # the viewer reads the pointer in the scan frame too

    page = (tmp_path / "p_geo" / "report.html").read_text()
    assert re.search(r'"frame_offset":\s*\[\s*%d' % int(off[0]), page)
    assert re.search(r'"frame_offset":\s*null', (auto_map.parent / "p_map" / "report.html").read_text())
    ng, na = tmp_path / "n_geo", auto_map.parent / "n_map"
    og = yaml.safe_load((ng / "map.yaml").read_text())["origin"]
    oa = yaml.safe_load((na / "map.yaml").read_text())["origin"]
    assert abs(og[0] - UTM[0] - oa[0]) < 0.05 and abs(og[1] - UTM[1] - oa[1]) < 0.05
    wg = json.loads((ng / "waypoints.json").read_text())["poses"][-1]["position"]
    wa = json.loads((na / "waypoints.json").read_text())["poses"][-1]["position"]
    assert abs(wg["x"] - UTM[0] - wa["x"]) < 0.1 and abs(wg["y"] - UTM[1] - wa["y"]) < 0.1
    geo_rooms = json.loads((ng / "rooms.geojson").read_text())["features"]
    xy = np.array(geo_rooms[0]["geometry"]["coordinates"][0])
    assert xy[:, 0].min() > UTM[0] - 100 and xy[:, 1].min() > UTM[1] - 100
    # no CRS member rather than a wrong one (UTM numbers are not EPSG:3857); the local twin keeps the map frame's
    assert "crs" not in json.loads((ng / "rooms.geojson").read_text())
    assert "3857" in json.loads((na / "rooms.geojson").read_text())["crs"]["properties"]["name"]
    # the rooms.yaml panav wrote in UTM rebuilds the same rooms (its rings close at 5e6 m), with the CRS given
    code, out, err = run(capsys, "build", geo, "--rooms", tmp_path / "geo" / "rooms.yaml", "--crs", "EPSG:32633",
                         "-o", tmp_path / "geo2")
    assert code == 0, err
    assert [r["name"] for r in scene(tmp_path / "geo2")["rooms"]] == [r["name"] for r in g["rooms"]]
    assert main(["-q", "export", "nav2", str(tmp_path / "geo2"), "-o", str(tmp_path / "n_geo2")]) == 0
    crs = json.loads((tmp_path / "n_geo2" / "route_graph.geojson").read_text())["crs"]["properties"]["name"]
    assert crs == "urn:ogc:def:crs:EPSG::32633" and scene(tmp_path / "geo2")["crs"] == "EPSG:32633"
    assert run(capsys, "build", geo, "--rooms", "auto", "--crs", "UTM33", "-o", tmp_path / "geo3")[0] == 2


def test_a_float32_cast_without_the_shift_would_lose_the_millimetres():
    """Why the shift exists: at 5,000,000 m float32 steps by 0.5 m; after the shift points keep their mm."""
    from panav.ingest.scan import local_offset

    xyz = np.column_stack([UTM[0] + np.linspace(0, 30, 1000), UTM[1] + np.linspace(0, 20, 1000), np.zeros(1000)])
    assert np.abs(xyz.astype(np.float32).astype(np.float64) - xyz).max() > 0.1
    off = local_offset(xyz)
    assert off[0] != 0 and off[1] != 0 and off[2] == 0
    local = (xyz - off).astype(np.float32)
    assert np.abs(local.astype(np.float64) + off - xyz).max() < 1e-3
    assert not local_offset(np.zeros((10, 3))).any()


def test_auto_errors_are_one_line_with_a_hint(small_dataset, tmp_path, capsys):
    code, _, err = run(capsys, "build", small_dataset["ply"], "-o", tmp_path / "m")
    assert code == ExitStatus.BAD_INPUT and "--rooms auto" in err and "Traceback" not in err
    code, _, err = run(capsys, "build", small_dataset["ply"], "--rooms", "auto", "--door-width-max", "0.1",
                       "-o", tmp_path / "m")
    assert code == ExitStatus.BAD_INPUT and "--door-width-max" in err and not (tmp_path / "m").exists()
    code, _, err = run(capsys, "build", small_dataset["ply"], "--rooms", "auto", "--seg-resolution", "0.01",
                       "-o", tmp_path / "m")
    assert code == ExitStatus.BAD_INPUT and "--seg-resolution" in err
    code, _, err = run(capsys, "build", small_dataset["ply"], "--topology-rule", "magic", "-o", tmp_path / "m")
    assert code == ExitStatus.BAD_INPUT and "--topology-rule" in err


def test_auto_on_an_s3dis_folder_ignores_its_rooms(small_dataset, tmp_path, capsys):
    code, out, err = run(capsys, "-q", "build", small_dataset["s3dis"], "--rooms", "auto", "-o", tmp_path / "m")
    assert code == 0, err
    s = scene(tmp_path / "m")
    assert s["topology_rule"] == "free-space" and "segmentation" in s
    assert all(r["name"].split("_")[0] in ("hallway", "room", "storage") for r in s["rooms"])


def test_a_sparse_scan_is_told_to_use_coarser_cells(small_dataset, tmp_path, capsys):
    """15 % of the points at 2 cm cells: the floor is speckled with unseen cells. panav says so and names a
    resolution; at that resolution the rooms are found."""
    from plyfile import PlyData, PlyElement

    v = PlyData.read(small_dataset["ply"])["vertex"].data
    v = v[np.random.default_rng(1).random(len(v)) < 0.15]
    PlyData([PlyElement.describe(v, "vertex")]).write(str(tmp_path / "sparse.ply"))
    code, out, err = run(capsys, "build", tmp_path / "sparse.ply", "--rooms", "auto", "-o", tmp_path / "m")
    assert "the scan is sparse for --resolution 0.02 m" in err and "try --resolution 0.1 (" in err
    # the hint as given: the segmentation's cell follows the coarser map cell (no --seg-resolution to add)
    code, out, err = run(capsys, "-q", "build", tmp_path / "sparse.ply", "--rooms", "auto", "--resolution", "0.1",
                         "-o", tmp_path / "m2")
    assert code == 0, err
    assert "the scan is sparse" not in err and scene(tmp_path / "m2")["segmentation"]["options"]["resolution_m"] == 0.1
    truth = small_dataset["truth_data"]
    s = scene(tmp_path / "m2")
    assert len([r for r in s["rooms"] if r["type"] != "hallway"]) == sum(r["type"] != "hallway" for r in truth["rooms"])
