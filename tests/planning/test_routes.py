"""Candidate routes: valid, distinct, not detours; the ring and loop cases; bounds and errors."""
from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from panav.errors import InputError, NoRouteError, UnknownRoomError
from panav.planning import candidate_routes, iter_routes


def _pairs(topo, n=12):
    g = topo.graph()
    offices = [x.name for x in topo.nodes if x.type == "office" and g.degree(x.name)]
    goals = [x.name for x in topo.nodes if x.type in ("WC", "conferenceRoom", "office") and g.degree(x.name)]
    rng = np.random.default_rng(0)
    out = []
    while len(out) < n:
        s, t = rng.choice(offices), rng.choice(goals)
        if s != t:
            out.append((str(s), str(t)))
    return g, out


@pytest.mark.parametrize("area", ["3", "4", "5a"])
@pytest.mark.parametrize("rule", ["combined", "paper"])
def test_routes_on_real_s3dis_graphs_are_valid_and_distinct(s3dis_graphs, area, rule):
    g, pairs = _pairs(s3dis_graphs[area])
    for s, t in pairs:
        res = candidate_routes(g, s, t, k=5, rule=rule)
        seqs = [r.rooms for r in res.routes]
        assert 1 <= len(seqs) <= 5 and len(set(seqs)) == len(seqs)
        for rooms in seqs:
            assert rooms[0] == s and rooms[-1] == t and len(set(rooms)) == len(rooms)
            assert all(g.nodes[x]["type"] == "hallway" for x in rooms[1:-1])
            assert all(g.has_edge(a, b) for a, b in zip(rooms, rooms[1:]))
        if rule == "paper":  # no candidate visits every room of another
            for a in seqs:
                for b in seqs:
                    assert a == b or not set(a) <= set(b)
        hops = [r.hops for r in res.routes]
        assert hops == sorted(hops)  # without positions: increasing hop count


def test_area4_has_many_simple_paths_but_the_search_stays_small(s3dis_graphs):
    g = s3dis_graphs["4"].graph()
    res = candidate_routes(g, "office_14", "office_9", k=5)
    assert len(res.routes) == 5 and res.examined < 200 and res.bound is None


def _ring():
    """A 4-hallway ring with positions: s on h1, g on h2 (adjacent hallways)."""
    g = nx.Graph()
    pos = {"h1": (0, 0), "h2": (10, 0), "h3": (10, 10), "h4": (0, 10), "s": (0, -3), "t": (10, -3)}
    for n, p in pos.items():
        g.add_node(n, type="hallway" if n.startswith("h") else "office", pos=p)
    g.add_edges_from([("h1", "h2"), ("h2", "h3"), ("h3", "h4"), ("h4", "h1"), ("s", "h1"), ("t", "h2")])
    return g


def _polyline_cells(points, step=0.1):
    pts = np.asarray(points, float)
    out = [pts[0]]
    for a, b in zip(pts, pts[1:]):
        n = max(1, int(np.linalg.norm(b - a) / step))
        out.extend(a + (b - a) * (i / n) for i in range(1, n + 1))
    return np.round(np.asarray(out) / step).astype(int)


def test_ring_corridor_keeps_both_directions_combined_but_not_paper():
    g = _ring()

    def cells(rooms):  # metric paths through the hallways' centres
        return _polyline_cells([g.nodes[r]["pos"] for r in rooms])

    both = candidate_routes(g, "s", "t", k=5, path_cells=cells, resolution=0.1)
    assert [r.rooms for r in both.routes] == [("s", "h1", "h2", "t"), ("s", "h1", "h4", "h3", "h2", "t")]
    paper = candidate_routes(g, "s", "t", k=5, rule="paper", path_cells=cells, resolution=0.1)
    assert [r.rooms for r in paper.routes] == [("s", "h1", "h2", "t")]
    assert paper.rejected == [(("s", "h1", "h4", "h3", "h2", "t"), ("s", "h1", "h2", "t"))]


def test_a_loop_through_a_junction_corner_is_a_detour():
    g = _ring()
    g.add_node("h5", type="hallway", pos=(5, 0.5))  # a stub at the h1-h2 junction
    g.add_edges_from([("h1", "h5"), ("h5", "h2")])

    def cells(rooms):  # the stub adds only a small bump to the path along h1-h2
        pts = [g.nodes[r]["pos"] for r in rooms]
        return _polyline_cells(pts)

    res = candidate_routes(g, "s", "t", k=5, path_cells=cells, resolution=0.1)
    seqs = [r.rooms for r in res.routes]
    assert ("s", "h1", "h5", "h2", "t") not in seqs
    assert (("s", "h1", "h5", "h2", "t"), ("s", "h1", "h2", "t")) in res.rejected
    assert ("s", "h1", "h4", "h3", "h2", "t") in seqs  # the other way round the ring stays


def test_unrealisable_routes_are_skipped_and_bounds_reported():
    g = _ring()
    res = candidate_routes(g, "s", "t", k=5, path_cells=lambda r: None if "h4" in r else _polyline_cells(
        [g.nodes[x]["pos"] for x in r]), resolution=0.1)
    assert all("h4" not in r.rooms for r in res.routes)
    res = candidate_routes(g, "s", "t", k=5, max_examined=1)
    assert res.bound == "examined 1 routes" and len(res.routes) == 1


def test_iter_routes_is_lazy_and_in_increasing_length():
    g = _ring()
    it = iter_routes(g, "s", "t")
    first = next(it)
    assert first.rooms == ("s", "h1", "h2", "t") and first.weight == pytest.approx(3 + 10 + 3)
    assert next(it).weight > first.weight


def test_route_errors():
    g = _ring()
    with pytest.raises(UnknownRoomError) as e:
        candidate_routes(g, "s", "h22")
    assert "did you mean" in str(e.value)
    with pytest.raises(InputError, match="same room"):
        candidate_routes(g, "s", "s")
    g.add_node("lonely", type="office", pos=(50, 50))
    with pytest.raises(NoRouteError, match="left out of routing"):
        candidate_routes(g, "s", "lonely")
    g.add_node("lobby_1", type="lobby", pos=(20, 0))
    g.add_node("office_far", type="office", pos=(25, 0))
    g.add_edges_from([("h2", "lobby_1"), ("lobby_1", "office_far")])
    # an office whose only door opens into another room (a suite's anteroom): reached through it
    res = candidate_routes(g, "s", "office_far")
    assert res.routes[0].rooms[-2:] == ("lobby_1", "office_far")
    assert all(r.rooms[-2:] == ("lobby_1", "office_far") for r in res.routes)
    res = candidate_routes(g, "s", "office_far", transit=("hallway", "lobby"))
    assert res.routes[0].rooms[-2:] == ("lobby_1", "office_far")
    g.add_nodes_from([("island_a", {"type": "office", "pos": (60, 60)}), ("island_b", {"type": "office", "pos": (61, 60)})])
    g.add_edge("island_a", "island_b")  # two rooms joined to each other and to nothing else
    with pytest.raises(NoRouteError, match="no route"):
        candidate_routes(g, "s", "island_a")
    with pytest.raises(InputError, match="detour rule"):
        candidate_routes(g, "s", "t", rule="nope")
