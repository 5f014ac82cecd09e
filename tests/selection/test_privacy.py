"""The offline privacy selector: exposure to occupied rooms' doors, weighted by what is carried."""
from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

import panav.selection.privacy as privacy_mod
from panav.maps import load_bundle
from panav.selection import WEIGHTS, object_kind, room_doors, select_privacy
from panav.topology import topomap_from_bundle


@pytest.mark.parametrize("text,kind", [
    ("send a classified file from the office to the HR office", "confidential"),
    ("send fragile equipment from the office to the meeting room", "fragile"),
    ("send medicine from the office to the bathroom", "medicine"),
    ("bring the mail", "default"),
    ("", "default"),
])
def test_object_kind_table(text, kind):
    assert object_kind(text) == kind


def test_scores_match_a_direct_computation_and_the_lowest_wins(small_mapdir):
    from panav.planning import plan_routes

    b = load_bundle(small_mapdir)
    g = topomap_from_bundle(b.rooms, b.edges).graph()
    doors = room_doors(b.rooms, b.edges)
    plan = plan_routes(b.maps, g, "office_1", "WC_1", instruction="send a classified file", k=5)
    select_privacy(plan, doors)
    rec = plan.selection["privacy"]
    assert rec["object"] == "confidential" and rec["weights"] == WEIGHTS["confidential"]
    types = {r.name: r.type for r in b.rooms}
    for c, s in zip(plan.candidates, rec["scores"]):
        xy = np.column_stack(b.grid.cell_to_world(c.path.cells[:, 0], c.path.cells[:, 1]))
        expect = 0.0
        for d in doors:
            if d.name in ("office_1", "WC_1"):
                continue
            dist = np.sqrt(((xy[:, None, :] - d.doors_m[None]) ** 2).sum(-1)).min(axis=1)
            expect += WEIGHTS["confidential"].get(d.type, 0) * (dist <= 2.0).sum() * b.grid.resolution
        assert s["score"] == pytest.approx(expect, abs=1e-3)
        assert all(types[n] != "hallway" for n in s["rooms"])
    best = min(rec["scores"], key=lambda s: (s["score"], plan.candidate(s["id"]).path.length_m))
    assert plan.selected == best["id"] and plan.selector == "privacy"


def test_door_points_come_from_the_topology_portals(small_mapdir):
    b = load_bundle(small_mapdir)
    doors = {d.name: d for d in room_doors(b.rooms, b.edges)}
    office = doors["office_1"]
    portals = [e["portal_m"] for e in b.edges if "office_1" in (e["a"], e["b"])]
    assert len(office.doors_m) == len(portals) and np.allclose(sorted(map(tuple, office.doors_m)), sorted(map(tuple, portals)))


def test_privacy_rule_never_reads_the_risk_field():
    tree = ast.parse(inspect.getsource(privacy_mod))
    mods = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    mods += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not any("evaluation" in m for m in mods)
