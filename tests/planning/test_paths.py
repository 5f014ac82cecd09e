"""Metric paths on a synthetic building: in order, only through the route's rooms, clear of walls."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from panav.errors import NoRouteError
from panav.planning import PathPlanner, build_costmap, plan_routes, simplify


@pytest.fixture(scope="module")
def planner(small_maps):
    return PathPlanner(small_maps, build_costmap(small_maps.traversable, small_maps.grid.resolution))


def _room_sequence(maps, cells):
    ids = maps.room_id[cells[:, 0], cells[:, 1]]
    keep = np.concatenate([[True], ids[1:] != ids[:-1]])
    return [maps.rooms[i].name for i in ids[keep]]


def test_every_candidate_follows_its_route(small_maps, small_topology, planner):
    g = small_topology.graph()
    offices = [r.name for r in small_maps.rooms if r.type != "hallway"]
    cm = planner.costmap
    checked = 0
    for s in offices:
        for t in offices:
            if s >= t:
                continue
            plan = plan_routes(small_maps, g, s, t, k=5, costmap=cm)
            for c in plan.candidates:
                cells = c.path.cells
                assert (np.abs(np.diff(cells, axis=0)).max(axis=1) == 1).all()
                assert np.isfinite(cm.cost[cells[:, 0], cells[:, 1]]).all()  # never in an inflated wall
                assert _room_sequence(small_maps, cells) == list(c.rooms)  # in order, no foreign room
                assert c.path.length_cells == len(cells)
                checked += 1
            lengths = [c.path.length_m for c in plan.candidates]
            assert lengths == sorted(lengths)
            assert plan.baseline.length_m <= lengths[0] + 1e-6  # ignoring rooms is never longer
    assert checked >= 20


def test_ring_building_offers_both_ways_round(small_maps, small_topology):
    g = small_topology.graph()
    rooms = {r.name: r for r in small_maps.rooms}
    # any two rooms on different hallways of the ring have two ways round
    s, t = "office_1", "WC_1"
    plan = plan_routes(small_maps, g, s, t, k=5)
    assert len(plan.candidates) >= 2
    a, b = plan.candidates[0].path.cells, plan.candidates[1].path.cells
    shared = len({tuple(x) for x in a} & {tuple(x) for x in b}) / len(b)
    assert shared < 0.5
    assert rooms[s].center_free


def test_blocked_centre_is_moved_and_reported(small_maps, small_topology):
    info = small_maps.room("office_1")
    r, c = info.center_cell
    trav = small_maps.traversable.copy()
    trav[r - 15:r + 16, c - 15:c + 16] = False  # clutter over the centre
    maps = dataclasses.replace(small_maps, traversable=trav)
    plan = plan_routes(maps, small_topology.graph(), "office_1", "WC_1", k=1)
    assert plan.candidates[0].path.start_moved_m > 0.3
    assert plan.candidates[0].path.goal_moved_m == 0


def test_unrealisable_route_raises(planner):
    with pytest.raises(NoRouteError, match="cannot be realised"):
        planner.realise(("office_1", "WC_1"))  # no door between them


def test_simplify_stays_within_tolerance():
    t = np.linspace(0, 10, 500)
    pts = np.column_stack([t, np.sin(t)])
    s = simplify(pts, 0.05)
    assert len(s) < 60 and (s[0] == pts[0]).all() and (s[-1] == pts[-1]).all()
    a, b = s[:-1], s[1:]  # distance of every original point to the nearest simplified segment
    ab = b - a
    t = np.clip(((pts[:, None, :] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1)[None], 0, 1)
    dist = np.linalg.norm(pts[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=-1).min(axis=1)
    assert dist.max() <= 0.05 + 1e-9
