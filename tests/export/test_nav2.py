"""Nav2 export: what map_server, the Route Server and costmap filters would read back."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from PIL import Image

from panav.cli import main
from panav.export import Alignment, decode_scale, decode_trinary, estimate_alignment, export_nav2, privacy_exposure
from panav.maps import load_bundle


@pytest.fixture(scope="module")
def planned(small_mapdir, tmp_path_factory):
    out = tmp_path_factory.mktemp("plan")
    assert main(["-q", "plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(out),
                 "--selector", "privacy", "--instruction", "send a classified file"]) == 0
    return json.loads((out / "plan.json").read_text()), out / "plan.json"


@pytest.fixture(scope="module")
def exported(small_mapdir, planned, tmp_path_factory):
    out = tmp_path_factory.mktemp("nav2") / "nav2"
    assert main(["export", "nav2", str(small_mapdir), "--plan", str(planned[1]), "-o", str(out)]) == 0
    return out


def test_map_decodes_to_the_traversability_map(small_mapdir, exported):
    b = load_bundle(small_mapdir)
    meta = yaml.safe_load((exported / "map.yaml").read_text())
    assert meta == {"image": "map.pgm", "mode": "trinary", "resolution": b.grid.resolution,
                    "origin": [b.grid.origin_m[0], b.grid.origin_m[1], 0.0], "negate": 0,
                    "occupied_thresh": 0.65, "free_thresh": 0.196}
    img = np.asarray(Image.open(exported / meta["image"]))
    assert img.shape == b.grid.shape and set(np.unique(img)) <= {0, 205, 254}
    occ = decode_trinary(img, occupied_thresh=meta["occupied_thresh"], free_thresh=meta["free_thresh"])
    np.testing.assert_array_equal(occ == 0, b.maps.traversable)
    assert ((occ == -1) == np.isnan(b.maps.height)).all()
    # the older free_thresh 0.25 would read unknown (205) as free
    assert (decode_trinary(img, free_thresh=0.25)[img == 205] == 0).all()


def test_waypoints_keep_portals_and_goal(small_mapdir, planned, exported):
    plan, _ = planned
    b = load_bundle(small_mapdir)
    wp = yaml.safe_load((exported / "waypoints.yaml").read_text())
    assert wp["frame_id"] == "map" and wp == json.loads((exported / "waypoints.json").read_text())
    xy = np.array([[p["position"]["x"], p["position"]["y"]] for p in wp["poses"]])
    cells = np.array(next(c for c in plan["candidates"] if c["id"] == plan["selected"])["cells"])
    px, py = b.grid.cell_to_world(cells[:, 0], cells[:, 1])
    path = np.column_stack([px, py])
    np.testing.assert_allclose(xy[-1], path[-1], atol=1e-3)  # the goal
    rooms = b.maps.room_id[cells[:, 0], cells[:, 1]]
    for i in np.flatnonzero(rooms[1:] != rooms[:-1]) + 1:  # every portal
        assert np.min(np.hypot(*(xy - path[i]).T)) < 1e-3
    gaps = np.hypot(*np.diff(xy, axis=0).T)
    assert gaps.max() <= 1.0 + 0.05  # thinned to about 1 m
    for p in wp["poses"]:
        q = p["orientation"]
        assert math.isclose(q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2 + q["w"] ** 2, 1.0, rel_tol=1e-6)
    path_json = json.loads((exported / "path.json").read_text())
    assert path_json["header"]["frame_id"] == "map" and len(path_json["poses"]) == len(cells)


def test_route_graph_is_nav2_route_geojson(exported):
    g = json.loads((exported / "route_graph.geojson").read_text())
    assert g["type"] == "FeatureCollection"
    nodes = [f for f in g["features"] if f["geometry"]["type"] == "Point"]
    edges = [f for f in g["features"] if f["geometry"]["type"] == "MultiLineString"]
    ids = [f["properties"]["id"] for f in g["features"]]
    assert len(ids) == len(set(ids)) and all(isinstance(i, int) and i >= 0 for i in ids)
    assert min(f["properties"]["id"] for f in edges) >= 10000 and max(f["properties"]["id"] for f in nodes) < 10000
    node_ids = {f["properties"]["id"] for f in nodes}
    assert all(f["properties"]["frame"] == "map" for f in nodes)
    for e in edges:
        p = e["properties"]
        assert p["startid"] in node_ids and p["endid"] in node_ids and isinstance(p["cost"], float) and p["cost"] > 0
        assert all(isinstance(v, float) for v in p["metadata"].values())
        assert len(e["geometry"]["coordinates"][0]) == 2
    # every edge has its reverse
    pairs = {(e["properties"]["startid"], e["properties"]["endid"]) for e in edges}
    assert all((b, a) in pairs for a, b in pairs)


def test_privacy_mask_and_filter_params(small_mapdir, exported):
    b = load_bundle(small_mapdir)
    meta = yaml.safe_load((exported / "privacy_mask.yaml").read_text())
    assert meta["mode"] == "scale" and meta["origin"][2] == 0.0
    img = np.asarray(Image.open(exported / meta["image"]))
    cost = decode_scale(img)
    from panav.planning import exposure_layer
    from panav.selection import room_weights

    # the mask is the planner's exposure layer: the plan's instruction, its start and goal left out
    _, w = room_weights([r.type for r in b.rooms], "send a classified file")
    ids = {r.name: r.id for r in b.rooms}
    from panav.export.nav2 import mask_range_default

    # ... at the mask's own range (3 m: it steers the robot's planner; benchmarks/bench_mask.py)
    E = exposure_layer(b.maps.room_id, b.maps.traversable, w, resolution=b.grid.resolution,
                       exclude=(ids["office_1"], ids["WC_1"]), range_m=mask_range_default)
    np.testing.assert_allclose(E, privacy_exposure(b, instruction="send a classified file",
                                                   exclude=("office_1", "WC_1"), range_m=mask_range_default))
    expect = np.round(np.minimum(E, 1.0) * 60)
    np.testing.assert_array_equal(cost, expect.astype(np.int8))
    assert cost.max() == 60 and cost[~b.maps.traversable].max() == 0
    params = yaml.safe_load((exported / "privacy_filter_params.yaml").read_text())
    info = params["costmap_filter_info_server"]["ros__parameters"]
    assert info["type"] == 0 and info["base"] == 0.0 and info["multiplier"] == 1.0
    assert isinstance(info["base"], float) and isinstance(info["multiplier"], float)
    assert "base: 0.0" in (exported / "privacy_filter_params.yaml").read_text()


def test_rooms_geojson_has_a_polygon_per_room_around_its_centre(small_mapdir, exported):
    from panav.ingest.scan import points_in_polygon

    b = load_bundle(small_mapdir)
    gj = json.loads((exported / "rooms.geojson").read_text())
    polys = {f["properties"]["name"]: np.array(f["geometry"]["coordinates"][0]) for f in gj["features"]
             if f["geometry"]["type"] == "Polygon"}
    assert set(polys) == {r.name for r in b.rooms}
    for r in b.rooms:
        assert points_in_polygon(np.array([r.center_m]), polys[r.name][:-1])[0], r.name
    assert any(f["geometry"]["type"] == "LineString" for f in gj["features"])


def test_alignment_is_recovered_and_applied(small_mapdir, planned, tmp_path):
    rng = np.random.default_rng(0)
    truth = Alignment(3.0, -2.0, 0.4)
    scan = rng.uniform(-10, 10, (6, 2))
    mapped = truth.apply(scan) + rng.normal(0, 0.01, (6, 2))
    est = estimate_alignment(scan, mapped)
    assert abs(est.x_m - 3) < 0.05 and abs(est.y_m + 2) < 0.05 and abs(est.yaw_rad - 0.4) < 0.01
    assert 0 < est.residual_m < 0.03
    b = load_bundle(small_mapdir)
    from panav.planning import load_plan

    saved = load_plan(planned[1])
    plain = export_nav2(b, tmp_path / "a", plan=saved)
    turned = export_nav2(b, tmp_path / "b", plan=saved, alignment=truth)
    wa = json.loads(open(plain["waypoints.json"]).read())["poses"]
    wb = json.loads(open(turned["waypoints.json"]).read())["poses"]
    xa = np.array([[p["position"]["x"], p["position"]["y"]] for p in wa])
    xb = np.array([[p["position"]["x"], p["position"]["y"]] for p in wb])
    np.testing.assert_allclose(truth.apply(xa), xb, atol=2e-3)
    ya = 2 * np.arctan2(wa[0]["orientation"]["z"], wa[0]["orientation"]["w"])
    yb = 2 * np.arctan2(wb[0]["orientation"]["z"], wb[0]["orientation"]["w"])
    assert math.isclose(math.remainder(yb - ya - 0.4, 2 * math.pi), 0, abs_tol=1e-6)
    # the rotated map: the waypoints still lie on free cells of the exported map
    meta = yaml.safe_load(open(turned["map.yaml"]).read())
    img = np.asarray(Image.open(turned["map.pgm"]))
    ox, oy = meta["origin"][:2]
    H = img.shape[0]
    cols = np.floor((xb[:, 0] - ox) / meta["resolution"]).astype(int)
    rows = H - 1 - np.floor((xb[:, 1] - oy) / meta["resolution"]).astype(int)
    assert (decode_trinary(img)[rows, cols] == 0).mean() > 0.9


def test_align_command_and_bad_pairs(small_mapdir, tmp_path, capsys):
    import shutil

    m = tmp_path / "m"
    shutil.copytree(small_mapdir, m)
    assert main(["align", str(m), "--pair", "0,0:1,1", "--pair", "2,0:3,1", "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert a["x_m"] == pytest.approx(1) and a["y_m"] == pytest.approx(1) and a["yaw_rad"] == pytest.approx(0, abs=1e-9)
    assert json.loads((m / "scene.json").read_text())["alignment"]["pairs"] == 2
    assert load_bundle(m).alignment["x_m"] == pytest.approx(1)
    assert main(["align", str(m), "--pair", "0,0:1,1"]) == 2
    assert "at least two" in capsys.readouterr().err
    assert main(["align", str(m), "--pair", "0,0:1,1", "--pair", "0,0:2,2"]) == 2
    assert "coincide" in capsys.readouterr().err
    assert main(["align", str(m), "--pair", "0,0;1,1", "--pair", "1,1:2,2"]) == 2


def test_plan_from_another_map_and_off_map_waypoints(small_mapdir, planned, tmp_path, capsys):
    plan, _ = planned
    bad = dict(plan, grid=dict(plan["grid"], shape=[10, 10]))
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(bad))
    out = tmp_path / "out"
    assert main(["export", "nav2", str(small_mapdir), "--plan", str(f), "-o", str(out)]) == 2
    assert "another map" in capsys.readouterr().err and not out.exists()
    off = json.loads(json.dumps(plan))
    next(c for c in off["candidates"] if c["id"] == off["selected"])["cells"].append([99999, 5])
    f.write_text(json.dumps(off))
    assert main(["export", "nav2", str(small_mapdir), "--plan", str(f), "-o", str(out)]) == 2
    assert "off the map" in capsys.readouterr().err and not out.exists()
    assert main(["export", "nav2", str(small_mapdir), "--plan", str(tmp_path / "none.json"), "-o", str(out)]) == 2
    assert main(["export", "nav2", str(small_mapdir), "-o", str(out), "--align", "1,2"]) == 2


def test_own_scan_workflow(small_dataset, tmp_path, capsys):
    """A new building: a PLY scan and hand-drawn rooms -> map -> plan -> Nav2 files."""
    m, p, n = tmp_path / "MAP", tmp_path / "PLAN", tmp_path / "NAV2"
    assert main(["build", small_dataset["ply"], "--rooms", small_dataset["rooms_file"], "-o", str(m)]) == 0
    assert main(["info", str(m)]) == 0
    assert main(["plan", str(m), "--start", "office_1", "--goal", "WC_1", "--selector", "privacy", "-o", str(p)]) == 0
    assert main(["export", "nav2", str(m), "--plan", str(p / "plan.json"), "-o", str(n)]) == 0
    capsys.readouterr()
    for name in ("map.pgm", "map.yaml", "waypoints.yaml", "path.json", "rooms.geojson", "route_graph.geojson",
                 "privacy_mask.pgm", "privacy_mask.yaml", "privacy_filter_params.yaml"):
        assert (n / name).is_file(), name
    wp = yaml.safe_load((n / "waypoints.yaml").read_text())
    assert len(wp["poses"]) >= 3


def test_weighted_route_graph_costs_come_from_the_exposure_layer(small_mapdir, planned, tmp_path):
    from panav.planning import load_plan

    b = load_bundle(small_mapdir)
    plain = export_nav2(b, tmp_path / "a", plan=load_plan(planned[1]))
    from panav.export import ExportOptions

    weighted = export_nav2(b, tmp_path / "b", plan=load_plan(planned[1]),
                           opts=ExportOptions(privacy_weighted_costs=True))
    ga = json.loads(open(plain["route_graph.geojson"]).read())["features"]
    gb = json.loads(open(weighted["route_graph.geojson"]).read())["features"]
    ea = {f["properties"]["id"]: f["properties"] for f in ga if "startid" in f["properties"]}
    eb = {f["properties"]["id"]: f["properties"] for f in gb if "startid" in f["properties"]}
    assert ea.keys() == eb.keys()
    exposed = 0
    for k, p in eb.items():
        e = p["metadata"]["privacy_exposure"]
        assert p["cost"] == pytest.approx(p["metadata"]["length_m"] * (1 + e), rel=1e-3, abs=1e-3)
        assert ea[k]["cost"] == pytest.approx(ea[k]["metadata"]["length_m"], abs=1e-3)
        exposed += e > 0
    assert 0 < exposed < len(eb)  # legs past occupied rooms cost more, others do not
