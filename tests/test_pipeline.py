"""panav.pipeline: build_bundle, plan_options and list_routes, the library calls behind the CLI."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from panav.errors import InputError
from panav.maps import MapParams, load_bundle
from panav.pipeline import BuildOptions, PlanOptions, build_bundle, list_routes, plan_options, write_bundle
from panav.topology import Edge, TopologyOptions


def test_build_bundle_gives_the_rooms_and_graph_of_the_truth(small_dataset, tmp_path):
    res = build_bundle(small_dataset["s3dis"])
    truth = small_dataset["truth_data"]
    assert {r.name for r in res.bundle.rooms} == {r["name"] for r in truth["rooms"]}
    assert res.bundle.topology_rule == "clouds" and all(isinstance(e, Edge) for e in res.bundle.edges)
    assert res.n_points > 0 and set(res.timings_s) == {"read_s", "rooms_s", "maps_s"} and res.found is None
    write_bundle(res, tmp_path / "m")
    again = load_bundle(tmp_path / "m")
    assert again.scene_dict() == json.loads(json.dumps(res.bundle.scene_dict()))
    assert [e.to_dict() for e in again.edges] == [e.to_dict() for e in res.bundle.edges]


def test_build_options_are_checked_before_any_point_is_read(tmp_path):
    with pytest.raises(InputError, match="--resolution"):
        build_bundle(tmp_path / "missing", BuildOptions(maps=MapParams(resolution=0.0)))
    with pytest.raises(InputError, match="--topology-rule"):
        build_bundle(tmp_path / "missing", BuildOptions(topology=TopologyOptions(rule="magic")))
    with pytest.raises(InputError, match="no such file"):
        build_bundle(tmp_path / "missing")


def test_a_scan_with_rooms_auto_uses_the_free_space_rule(small_dataset):
    res = build_bundle(small_dataset["ply"], BuildOptions(rooms="auto", maps=MapParams(resolution=0.05)))
    assert res.found is not None and res.bundle.topology_rule == "free-space"
    assert "rooms.yaml" in res.files and res.bundle.segmentation["regions"]


def test_plan_options_keep_each_default_once(monkeypatch):
    monkeypatch.delenv("PANAV_VLM_MODEL", raising=False)
    monkeypatch.setenv("PANAV_CONFIG", "/nonexistent")
    o = plan_options({"k": 3, "robot_radius_m": None, "transit": None})
    assert o.k == 3 and o.robot_radius_m == PlanOptions.robot_radius_m and o.transit == PlanOptions().transit
    assert o.vlm is None
    monkeypatch.setenv("PANAV_VLM_MODEL", "from-env")
    o = plan_options({}, vlm={"votes": 3, "timeout": 7.5, "prompt": "p.txt"})
    assert o.vlm.model == "from-env" and o.vlm.votes == 3 and o.vlm.timeout_s == 7.5 and o.vlm.prompt_file == "p.txt"
    assert plan_options({}, vlm={"model": "cli"}).vlm.model == "cli"  # the command line wins


def test_list_routes_of_a_map_and_of_a_topology_file(small_mapdir, tmp_path):
    by_map = list_routes(small_mapdir, "office_1", "WC_1")
    assert by_map.rows and all(r["rooms"][0] == "office_1" and r["rooms"][-1] == "WC_1" for r in by_map.rows)
    lengths = [r["length_m"] for r in by_map.rows]
    assert lengths == sorted(lengths)
    b = load_bundle(small_mapdir)
    topo = tmp_path / "t.json"
    topo.write_text(json.dumps({"nodes": [{"name": r.name, "type": r.type} for r in b.rooms],
                                "edges": [[e.a, e.b] for e in b.edges]}))
    by_file = list_routes(topo, "office_1", "WC_1", PlanOptions(k=2))
    assert 1 <= len(by_file.rows) <= 2 and all(r["length_m"] is None for r in by_file.rows)


def _slot(path):
    """A 6 x 0.35 m slot between walls: a floor with no room in it."""
    from panav.synth.conditions import write_cloud

    rng = np.random.default_rng(0)
    n, L, w = 100_000, 6.0, 0.35
    parts = [np.column_stack([rng.uniform(0, L, n), rng.uniform(0, w, n), np.zeros(n)])]
    for x0, y0, x1, y1 in ((0, 0, L, 0), (0, w, L, w), (0, 0, 0, w), (L, 0, L, w)):
        t = rng.uniform(0, 1, n // 2)
        parts.append(np.column_stack([x0 + (x1 - x0) * t, y0 + (y1 - y0) * t, rng.uniform(0, 2.6, n // 2)]))
    return write_cloud(path, np.vstack(parts).astype(np.float32))


def test_a_build_that_finds_no_room_leaves_the_pictures_it_looked_at_and_names_them(tmp_path, cli):
    import re

    src = _slot(tmp_path / "slot.ply")
    code, _, err = cli("build", src, "--rooms", "auto", "--up", "z", "-o", tmp_path / "M")
    assert code == 2 and "no free area large enough for a room" in err
    diag = Path(re.search(r"the maps it looked at are in (\S+)/ ", err).group(1))
    assert {"top_view.png", "traversable.png"} <= {p.name for p in diag.iterdir()}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slot.ply"]  # nothing beside the output, nothing half
    code, _, err = cli("build", src, "--rooms", "auto", "--up", "z", "-o", tmp_path / "M")
    assert code == 2 and f"{diag}/" in err  # the next run replaces its own pictures


def test_furniture_blocks_a_scan_s_routes_up_to_the_robot_s_height_but_cuts_no_room(small_dataset, small_auto_built):
    """An own scan's desks and shelves block the traversability map the routes use (the robot's height, 1.2 m by
    default); the rooms are found as before (the paper's band), and an S3DIS area keeps the paper's band."""
    from panav.pipeline import BuildOptions, build_bundle

    low = build_bundle(small_dataset["ply"], BuildOptions(rooms="auto", robot_height_m=0.3)).bundle
    tall = small_auto_built.bundle  # the default robot height
    assert tall.scan["robot_height_m"] == 1.2 and low.scan["robot_height_m"] == 0.3
    assert [r.name for r in tall.maps.rooms] == [r.name for r in low.maps.rooms]  # the same rooms
    assert tall.maps.traversable.sum() < 0.97 * low.maps.traversable.sum()  # desks (0.75 m) block at 1.2 m
    s3dis = build_bundle(small_dataset["s3dis"]).bundle
    assert "robot_height_m" not in (s3dis.scan or {}) and s3dis.maps.params.furniture_band_m is None
