"""Topological map from point clouds: equals the synthetic building's true graph."""
from __future__ import annotations

import numpy as np
import pytest

from panav.errors import DataFormatError
from panav.ingest import Room, Scene
from panav.synth import generate_building
from panav.topology import (IsolatedRoomsWarning, apply_given_topology, build_topology, cloud_gap, load_topology,
                            parse_topology)


@pytest.mark.parametrize("preset,archetype,seed", [
    ("small", None, 7), ("small", None, 2), ("area3", None, 4), ("area4", None, 1), ("area3", "ring", 3),
    ("area3", "core", 5), ("area4", "double-loaded", 2), ("area3", "wings", 6)])
def test_graph_equals_the_generators_truth(preset, archetype, seed):
    b = generate_building(preset, archetype=archetype, seed=seed, spacing_m=0.05)
    topo = build_topology(b.scene())
    assert {(e.a, e.b) for e in topo.edges} == {tuple(e) for e in b.truth["edges"]}
    kinds = {(e.a, e.b): e.kind for e in topo.edges}
    for d in b.truth["doors"]:  # door edges carry a portal near the true door
        key = tuple(sorted((d["room"], d["hallway"])))
        assert kinds[key] == "door"
        e = next(e for e in topo.edges if (e.a, e.b) == key)
        assert e.gap_m < 0.1
        if sum(1 for dd in b.truth["doors"] if tuple(sorted((dd["room"], dd["hallway"]))) == key) == 1:
            assert np.hypot(*(np.asarray(e.portal_m) - d["center_m"])) < 0.6


def _plane(x0, x1, y0, y1, z=0.0, step=0.02):
    xs, ys = np.meshgrid(np.arange(x0, x1, step), np.arange(y0, y1, step))
    return np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, z)]).astype(np.float32)


def test_cloud_gap_measures_the_distance():
    a, b = _plane(0, 1, 0, 1), _plane(1.3, 2, 0, 1)
    gap, portal = cloud_gap(a, b, within_m=0.5)
    assert gap == pytest.approx(0.3, abs=0.06)
    assert 0.9 < portal[0] < 1.4
    assert cloud_gap(a, b, within_m=0.2) is None


def test_isolated_room_is_warned_and_has_no_edge():
    col = np.zeros((1, 3), np.uint8)
    rooms = (Room("hallway_1", "hallway", _plane(0, 5, 0, 2), np.repeat(col, len(_plane(0, 5, 0, 2)), 0)),
             Room("office_1", "office", _plane(0, 2, 2.05, 4), np.repeat(col, len(_plane(0, 2, 2.05, 4)), 0)),
             Room("office_2", "office", _plane(20, 22, 20, 22), np.repeat(col, len(_plane(20, 22, 20, 22)), 0)))
    with pytest.warns(IsolatedRoomsWarning, match="office_2"):
        topo = build_topology(Scene("t", rooms))
    assert [(e.a, e.b) for e in topo.edges] == [("hallway_1", "office_1")]
    assert topo.isolated() == ["office_2"]


def test_shared_s3dis_topologies_load(s3dis_graphs):
    sizes = {a: (len(t.nodes), len(t.edges)) for a, t in s3dis_graphs.items()}
    assert sizes == {"3": (21, 21), "4": (41, 62), "5a": (66, 79)}
    g = s3dis_graphs["4"].graph()
    assert g.nodes["hallway_1"]["type"] == "hallway" and g.nodes["hallway_1"]["pos"] is None


def test_topology_file_errors():
    with pytest.raises(DataFormatError, match="unknown room"):
        parse_topology({"nodes": [{"name": "a"}], "edges": [["a", "b"]]})
    with pytest.raises(DataFormatError, match="twice"):
        parse_topology({"nodes": [{"name": "a"}, {"name": "a"}], "edges": []})
    with pytest.raises(DataFormatError, match="itself"):
        parse_topology({"nodes": [{"name": "a"}], "edges": [["a", "a"]]})
    with pytest.raises(DataFormatError, match="nodes"):
        parse_topology({"edges": []})
    topo = parse_topology({"nodes": [{"name": "office_1", "x": 1, "y": 2}, "hallway_1"],
                           "edges": [["office_1", "hallway_1"], ["hallway_1", "office_1"]]})
    assert topo.nodes[0].center_m == (1.0, 2.0) and topo.nodes[1].type == "hallway" and len(topo.edges) == 1
    with pytest.raises(DataFormatError, match="not in the scan"):
        apply_given_topology(["office_1"], topo)


def test_yaml_topology_file(tmp_path):
    p = tmp_path / "t.yaml"
    p.write_text("nodes:\n  - {name: office_1}\n  - {name: hallway_1, x: 0.5, y: 1.5}\nedges:\n  - [office_1, hallway_1]\n")
    topo = load_topology(p)
    assert topo.neighbours("office_1") == ["hallway_1"]


@pytest.mark.parametrize("data,needle", [
    ({"nodes": [{"name": None}], "edges": []}, "needs a name"),
    ({"nodes": [{"name": "office_1", "x": float("nan"), "y": 0}], "edges": []}, "finite"),
    ({"nodes": [{"name": "office_1", "type": 3}], "edges": []}, "type must be a word"),
])
def test_topology_files_are_validated(data, needle):
    with pytest.raises(DataFormatError, match=needle):
        parse_topology(data)


def test_unknown_room_types_in_a_topology_warn():
    from panav.errors import PanavWarning

    with pytest.warns(PanavWarning, match="not an S3DIS type"):
        parse_topology({"nodes": [{"name": "lab_1", "type": "lab"}, "hallway_1"], "edges": [["lab_1", "hallway_1"]]})


def test_free_space_rule_finds_the_true_doors_and_junctions(small_maps, small_dataset):
    """topology_from_maps on the small building's maps: exactly the truth's edges, portals in the doorways."""
    from panav.topology import topology_from_maps

    truth = small_dataset["truth_data"]
    topo = topology_from_maps(small_maps)
    assert {(e.a, e.b) for e in topo.edges} == {tuple(sorted(e)) for e in truth["edges"]}
    doors: dict = {}
    for d in truth["doors"]:  # a room may have two doors onto one hallway
        doors.setdefault(tuple(sorted((d["room"], d["hallway"]))), []).append(d["center_m"])
    for e in topo.edges:
        assert e.kind == ("door" if (e.a, e.b) in doors else "junction")
        if e.kind == "door":  # the portal is a cell of the shared free boundary: in one of the doorways
            assert min(np.hypot(e.portal_m[0] - c[0], e.portal_m[1] - c[1]) for c in doors[(e.a, e.b)]) < 0.6


def test_free_space_rule_needs_a_passage_as_wide_as_asked(small_maps):
    from panav.errors import InputError
    from panav.topology import topology_from_maps

    wide = topology_from_maps(small_maps, min_passage_m=5.0)  # no doorway is 5 m wide
    assert all(e.kind == "junction" for e in wide.edges)
    with pytest.raises(InputError, match="--min-passage"):
        topology_from_maps(small_maps, min_passage_m=-1)
