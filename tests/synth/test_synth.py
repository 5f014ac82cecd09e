"""Synthetic buildings: S3DIS layout, determinism, walls, doors and junctions as promised."""
from __future__ import annotations

import itertools
import json
import re

import numpy as np
import pytest
from scipy.spatial import cKDTree

from panav.errors import InputError
from panav.ingest import S3DIS_CLASSES
from panav.synth import PRESETS, generate_building, synthesize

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
    assert {"rooms", "edges", "doors", "junctions", "floor_z"} <= set(truth)


def test_same_seed_same_building_other_seed_other_building(tmp_path):
    a = synthesize(tmp_path / "a", preset="small", seed=5)
    b = synthesize(tmp_path / "b", preset="small", seed=5)
    c = synthesize(tmp_path / "c", preset="small", seed=6)
    fa = (tmp_path / "a/Area_1/hallway_1/hallway_1.txt").read_bytes()
    assert fa == (tmp_path / "b/Area_1/hallway_1/hallway_1.txt").read_bytes()
    assert fa != (tmp_path / "c/Area_1/hallway_1/hallway_1.txt").read_bytes()
    assert a["points"] == b["points"] != c["points"]


@pytest.mark.parametrize("preset,lo,hi", [("small", 8, 12), ("area3", 20, 30), ("area4", 35, 50), ("area5a", 58, 72)])
def test_presets_are_sized_like_the_papers_scenes(preset, lo, hi):
    b = generate_building(preset, seed=1, spacing_m=0.25)
    n = len(b.rooms)
    assert lo <= n <= hi
    types = [r.type for r in b.rooms]
    assert types.count("office") >= 2 and "conferenceRoom" in types and "WC" in types
    hall = PRESETS[preset]
    assert types.count("hallway") == (hall.blocks_y + 1) * hall.blocks_x + (hall.blocks_x + 1) * hall.blocks_y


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


def test_hallway_network_has_loops(small_building):
    import networkx as nx

    g = nx.Graph([tuple(e) for e in small_building.truth["edges"]])
    halls = [r.name for r in small_building.rooms if r.type == "hallway"]
    assert len(nx.cycle_basis(g.subgraph(halls))) >= 1
    for r in small_building.rooms:
        assert g.degree(r.name) >= 1


def test_furniture_stands_in_rooms(small_building):
    classes = {o.cls for r in small_building.rooms for o in r.objects}
    assert {"table", "chair", "bookcase", "door", "window", "beam"} <= classes


def test_bad_options():
    with pytest.raises(InputError, match="preset"):
        generate_building("huge")
    with pytest.raises(InputError, match="spacing"):
        generate_building("small", spacing_m=0)
