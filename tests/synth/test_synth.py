"""Synthetic buildings: S3DIS layout, determinism, presets, archetypes, walls, doors and junctions."""
from __future__ import annotations

import itertools
import json
import re
from collections import Counter

import numpy as np
import pytest
from scipy.spatial import cKDTree

from panav.errors import InputError
from panav.ingest import S3DIS_CLASSES
from panav.synth import ARCHETYPES, PRESETS, generate_building, synthesize

NAME_RE = re.compile(r"^(office|conferenceRoom|hallway|WC|lobby|storage|pantry|lounge|copyRoom|openspace)_\d+$")


def _min_dist(a: np.ndarray, b: np.ndarray) -> float:
    lo, hi = b[:, :2].min(0) - 4, b[:, :2].max(0) + 4
    near = a[((a[:, :2] >= lo) & (a[:, :2] <= hi)).all(1)]
    if len(near) == 0:
        return np.inf
    d, _ = cKDTree(b).query(near, k=1, workers=-1)
    return float(d.min())


def test_on_disk_layout_is_s3dis(small_dataset, tmp_path):
    from pathlib import Path

    area = Path(small_dataset["s3dis"])
    rooms = sorted(p.name for p in area.iterdir())
    assert rooms and all(NAME_RE.match(n) for n in rooms)
    for name in rooms:
        assert (area / name / f"{name}.txt").is_file()
        for f in (area / name / "Annotations").iterdir():
            cls, idx = f.stem.rsplit("_", 1)
            assert cls in S3DIS_CLASSES and idx.isdigit()
    first = (area / rooms[0] / f"{rooms[0]}.txt").read_text().splitlines()[0].split(" ")
    assert len(first) == 6 and all(v.lstrip("-").replace(".", "").isdigit() for v in first)
    truth = json.loads((area.parent / "truth.json").read_text())
    assert {"rooms", "edges", "doors", "junctions", "floor_z", "archetype"} <= set(truth)


def test_same_seed_same_building_other_seed_other_building(tmp_path):
    a = synthesize(tmp_path / "a", preset="small", seed=5)
    b = synthesize(tmp_path / "b", preset="small", seed=5)
    c = synthesize(tmp_path / "c", preset="small", seed=6)
    fa = (tmp_path / "a/Area_1/hallway_1/hallway_1.txt").read_bytes()
    assert fa == (tmp_path / "b/Area_1/hallway_1/hallway_1.txt").read_bytes()
    assert fa != (tmp_path / "c/Area_1/hallway_1/hallway_1.txt").read_bytes()
    assert a["points"] == b["points"] != c["points"]


def _s3dis_counts(area):
    from importlib import resources

    nodes = json.loads((resources.files("panav") / "data" / "s3dis_topology" / f"area_{area}.json").read_text())["nodes"]
    return Counter(n["type"] for n in nodes)


@pytest.mark.parametrize("preset,area,archetype", [("area3", "3", "double-loaded"), ("area4", "4", "wings"),
                                                   ("area5a", "5a", "core")])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_area_presets_keep_the_real_areas_counts_by_type(preset, area, archetype, seed):
    b = generate_building(preset, seed=seed, spacing_m=0.5, furniture=False)
    assert PRESETS[preset].archetype == archetype == b.truth["archetype"]
    assert Counter(r.type for r in b.rooms) == _s3dis_counts(area)


@pytest.mark.parametrize("archetype", sorted(ARCHETYPES))
@pytest.mark.parametrize("seed", range(4))
def test_every_archetype_keeps_counts_and_its_layout_invariants(archetype, seed):
    b = generate_building("area4", archetype=archetype, seed=seed, spacing_m=0.5, furniture=False)
    counts = Counter(r.type for r in b.rooms)
    want = _s3dis_counts("4")
    assert {t: n for t, n in counts.items() if t != "hallway"} == {t: n for t, n in want.items() if t != "hallway"}
    assert counts["hallway"] >= 4
    b.layout.validate()
    import networkx as nx

    g = nx.Graph([tuple(e) for e in b.truth["edges"]])
    assert nx.is_connected(g) and set(g) == {r.name for r in b.rooms}
    halls = [r.name for r in b.rooms if r.type == "hallway"]
    assert len(nx.cycle_basis(g.subgraph(halls))) >= 1  # every archetype offers at least two ways round
    for name, n in Counter(d["room"] for d in b.truth["doors"]).items():
        ty = next(r.type for r in b.rooms if r.name == name)
        assert n == 1 or (n == 2 and ty in ("conferenceRoom", "openspace", "lobby", "auditorium")), (name, n)


def _inside_any(xy, rects):
    xy = np.atleast_2d(xy)
    out = np.zeros(len(xy), bool)
    for fp in rects:
        fp = np.asarray(fp)
        lo, hi = fp.min(0), fp.max(0)
        out |= ((xy >= lo) & (xy <= hi)).all(1)
    return out


@pytest.mark.parametrize("archetype", sorted(ARCHETYPES))
def test_exterior_walls_carry_no_door_and_only_they_carry_windows(archetype):
    b = generate_building("area3", archetype=archetype, seed=11, spacing_m=0.1)
    t = b.truth["wall_thickness_m"]
    foot = {r["name"]: r["footprint_m"] for r in b.truth["rooms"]}
    inside = list(foot.values()) + b.truth["voids_m"]
    normals = {"S": (0, -1), "N": (0, 1), "W": (-1, 0), "E": (1, 0)}
    for d in b.truth["doors"]:  # beyond every door lies the hallway it opens onto, never the outside
        beyond = np.asarray(d["center_m"]) + np.asarray(normals[d["side"]]) * (t / 2 + 0.1)
        assert _inside_any(beyond, [foot[d["hallway"]]])[0], d
    windows = np.concatenate([o.points[:, :2] for r in b.rooms for o in r.objects if o.cls == "window"])
    walls = np.concatenate([o.points[:, :2] for r in b.rooms for o in r.objects if o.cls == "wall"])
    assert len(windows) > 100
    # a window point has the outside right behind it: no room, hallway or void within a wall and a bit
    behind = np.stack([windows + np.asarray(n) * (t + 0.1) for n in normals.values()])
    outside = np.stack([~_inside_any(p, inside) for p in behind]).any(0)
    assert outside.mean() > 0.99
    # and every door is far from every window
    doors = np.asarray([d["center_m"] for d in b.truth["doors"]])
    dist, _ = cKDTree(windows).query(doors)
    assert dist.min() > 0.3
    assert len(walls) > len(windows)


def test_double_loaded_back_corridor_has_only_service_doors():
    b = generate_building("area3", seed=2, spacing_m=0.5, furniture=False)
    types = {r["name"]: r["type"] for r in b.truth["rooms"]}
    by_hall: dict[str, set] = {}
    for d in b.truth["doors"]:
        by_hall.setdefault(d["hallway"], set()).add(types[d["room"]])
    service = {h for h, ts in by_hall.items() if ts <= {"WC", "storage", "copyRoom", "pantry"}}
    assert service, by_hall  # some hallway pieces are reached only by service rooms: the back corridor
    assert all("office" not in by_hall[h] for h in service)


def test_corridor_widths_vary_within_the_documented_range():
    widths = [generate_building("area3", seed=s, spacing_m=0.5, furniture=False).truth["corridor_width_m"]
              for s in range(6)]
    assert all(1.5 <= w <= 2.5 for w in widths) and len(set(widths)) > 3


def test_floor_is_not_at_zero_and_matches_truth(small_building):
    z = np.concatenate([o.points[:, 2] for r in small_building.rooms for o in r.objects if o.cls == "floor"])
    assert abs(float(np.median(z)) - small_building.truth["floor_z"]) < 0.005
    assert len({round(generate_building("small", seed=s, spacing_m=0.3).truth["floor_z"], 3) for s in range(4)}) > 1


def test_walls_doors_and_junctions_give_the_promised_gaps(small_building):
    rooms = {r.name: np.concatenate([o.points for o in r.objects]) for r in small_building.rooms}
    types = {r.name: r.type for r in small_building.rooms}
    edges = {tuple(e) for e in small_building.truth["edges"]}
    for a, b in itertools.combinations(sorted(rooms), 2):
        d = _min_dist(rooms[a], rooms[b])
        joined = (a, b) in edges
        if types[a] == "hallway" and types[b] == "hallway":
            assert (d <= 3.5) == joined, (a, b, d)
        elif joined:
            assert d < 0.1, (a, b, d)  # a door: the floor runs through
        else:
            assert d >= 0.15, (a, b, d)  # a 0.2 m wall between their clouds


def test_furniture_stands_in_rooms(small_building):
    classes = {o.cls for r in small_building.rooms for o in r.objects}
    assert {"table", "chair", "bookcase", "door", "window", "beam"} <= classes


def test_bad_options():
    with pytest.raises(InputError, match="preset"):
        generate_building("huge")
    with pytest.raises(InputError, match="archetype"):
        generate_building("small", archetype="pyramid")
    with pytest.raises(InputError, match="spacing"):
        generate_building("small", spacing_m=0)


def test_synth_writes_the_forms_a_robot_s_owner_brings_and_build_reads_them(tmp_path, cli):
    """--format pcd: a lidar SLAM map and its TUM trajectory (as FAST-LIO saves them); --format map: a robot's 2-D
    map (map.yaml + map.pgm, as slam_toolbox saves it). Each builds with no option."""
    code, out, err = cli("synth", tmp_path / "d", "--preset", "small", "--seed", "2", "--format", "pcd,map")
    assert code == 0, err
    pcd, traj, yaml = (tmp_path / "d" / p for p in ("lidar/map.pcd", "lidar/trajectory.tum", "robot_map/map.yaml"))
    assert pcd.is_file() and traj.is_file() and yaml.is_file() and "map.pcd" in out
    from PIL import Image

    img = np.asarray(Image.open(yaml.with_suffix(".pgm")))
    assert {0, 205, 254} <= set(np.unique(img).tolist())  # occupied, unknown and free, trinary
    assert cli("build", pcd, "--rooms", "auto", "--trajectory", traj, "-o", tmp_path / "P")[0] == 0
    assert cli("build", yaml, "-o", tmp_path / "M")[0] == 0


def test_synth_writes_a_mesh_of_the_building_and_build_finds_its_rooms(tmp_path, cli):
    """--format mesh: the building as a coloured OBJ (Matterport, Polycam, a BIM export): exact walls with the doors
    cut out, furniture as boxes; `build --rooms auto` finds the true rooms and doors in it."""
    from panav.evaluation.segmentation import score_rooms
    from panav.ingest.scan import scan_format
    from panav.maps import load_bundle

    code, out, err = cli("synth", tmp_path / "d", "--preset", "small", "--seed", "7", "--format", "mesh")
    assert code == 0, err
    obj = tmp_path / "d" / "mesh" / "building.obj"
    assert obj.is_file() and "building.obj" in out and scan_format(obj) == "mesh"
    text = obj.read_text()
    faces = [ln for ln in text.splitlines() if ln.startswith("f ")]
    verts = [ln for ln in text.splitlines() if ln.startswith("v ")]
    assert 200 < len(faces) < 5000 and len(verts) < 2 * len(faces)  # exact surfaces, shared corners merged
    truth = json.loads((tmp_path / "d" / "truth.json").read_text())
    code, out, err = cli("build", obj, "--rooms", "auto", "--resolution", "0.05", "-o", tmp_path / "M")
    assert code == 0, err
    b = load_bundle(tmp_path / "M")
    passages = [(p["a"], p["b"], p["kind"], p["center_m"]) for p in b.segmentation["passages"]]
    s = score_rooms(b.maps.room_id, b.maps.grid, [(r.name, r.type) for r in b.maps.rooms], passages,
                    truth["rooms"], truth["doors"], offset_m=b.frame_offset_m or (0.0, 0.0))
    assert s.rooms_found == s.rooms_true == 6 and s.mean_room_iou > 0.9 and s.door_recall == 1.0
