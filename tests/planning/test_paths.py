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


def test_a_hallway_cut_in_two_is_named_where_it_is_cut(tmp_path):
    """Three rooms in a row, A | B | C, doors between them, and a line of clutter across B from wall to wall (B's
    outline spans it: a lidar map's dashed furniture): A -> B and B -> C each realise, A -> B -> C cannot. The
    error names B as cut in two, and where, not a passage that is open or a smaller robot."""
    from PIL import Image

    from panav.pipeline import build_bundle
    from panav.pipeline.build import BuildOptions
    from panav.topology import topomap_from_bundle

    res, wall, side = 0.05, 4, 80  # 5 cm cells, 0.2 m walls, 4 m rooms
    W, H = 3 * side + wall, side + 2 * wall
    img = np.zeros((H, W), np.uint8)
    img[wall:H - wall, wall:W - wall] = 254
    for i in (1, 2):  # the partitions, each with a 0.9 m door in its middle
        c = i * side
        img[:, c:c + wall] = 0
        img[H // 2 - 9:H // 2 + 9, c:c + wall] = 254
    img[wall:H - wall, 3 * side // 2:3 * side // 2 + 3] = 0  # the clutter across B, 15 cm thick
    Image.fromarray(img).save(tmp_path / "row.pgm")
    (tmp_path / "row.yaml").write_text(f"image: row.pgm\nresolution: {res}\norigin: [0, 0, 0]\n")

    def box(x0, x1):
        return f"[[{x0}, 0.2], [{x1}, 0.2], [{x1}, {H * res - 0.2}], [{x0}, {H * res - 0.2}]]"

    (tmp_path / "rooms.yaml").write_text(
        "rooms:\n"
        f"- {{name: A, type: office, polygon: {box(0.2, 4.1)}}}\n"
        f"- {{name: B, type: hallway, polygon: {box(4.1, 8.1)}}}\n"
        f"- {{name: C, type: office, polygon: {box(8.1, 12.0)}}}\n")
    b = build_bundle(tmp_path / "row.yaml", BuildOptions(rooms=str(tmp_path / "rooms.yaml"))).bundle
    maps = b.maps
    graph = topomap_from_bundle(b.rooms, b.edges).graph()
    assert graph.has_edge("A", "B") and graph.has_edge("B", "C")
    planner = PathPlanner(maps, build_costmap(maps.traversable, res))
    planner.realise(("A", "B"))
    planner.realise(("B", "C"))
    with pytest.raises(NoRouteError, match="B is cut in two there") as err:
        plan_routes(maps, graph, "A", "C")
    x = float(err.value.message.split("near (")[1].split(",")[0])
    assert abs(x - 6.1) < 0.3  # at the clutter, 6 m from the west wall


def test_a_walk_round_a_room_cut_in_two_is_planned_and_says_why(tmp_path):
    """The same row A | B | C with B cut in two by clutter, and an office D north of B with a door into each half of
    B: no route of the rooms' graph (through hallways) can be realised, but the robot can walk A -> B -> D -> B ->
    C. That walk is the plan's one candidate, with a warning and the reason in plan.json, not exit 3."""
    from PIL import Image

    from panav.pipeline import build_bundle
    from panav.pipeline.build import BuildOptions
    from panav.planning import UnroutedWarning
    from panav.topology import topomap_from_bundle

    res, wall, side = 0.05, 4, 80  # 5 cm cells, 0.2 m walls, 4 m rooms
    W, H = 3 * side + wall, 2 * side + 3 * wall
    row0 = side + 2 * wall  # the first row of A | B | C (D above it)
    img = np.zeros((H, W), np.uint8)
    img[row0:H - wall, wall:W - wall] = 254
    img[wall:side + wall, side + wall:2 * side] = 254  # D, over B
    for c in (side, 2 * side):  # the partitions, each with a 0.9 m door in its middle
        img[row0:H - wall, c:c + wall] = 0
        img[row0 + side // 2 - 9:row0 + side // 2 + 9, c:c + wall] = 254
    img[side + wall:row0, 92:110] = img[side + wall:row0, 130:148] = 254  # D's doors into each half of B
    img[row0:H - wall, 120:123] = 0  # the clutter across B, 15 cm thick
    Image.fromarray(img).save(tmp_path / "row.pgm")
    (tmp_path / "row.yaml").write_text(f"image: row.pgm\nresolution: {res}\norigin: [0, 0, 0]\n")

    def box(x0, x1, y0, y1):
        return f"[[{x0}, {y0}], [{x1}, {y0}], [{x1}, {y1}], [{x0}, {y1}]]"

    (tmp_path / "rooms.yaml").write_text(
        "rooms:\n"
        f"- {{name: A, type: office, polygon: {box(0.2, 4.1, 0.2, 4.2)}}}\n"
        f"- {{name: B, type: hallway, polygon: {box(4.1, 8.1, 0.2, 4.2)}}}\n"
        f"- {{name: C, type: office, polygon: {box(8.1, 12.0, 0.2, 4.2)}}}\n"
        f"- {{name: D, type: office, polygon: {box(4.1, 8.1, 4.3, 8.4)}}}\n")
    b = build_bundle(tmp_path / "row.yaml", BuildOptions(rooms=str(tmp_path / "rooms.yaml"))).bundle
    graph = topomap_from_bundle(b.rooms, b.edges).graph()
    assert graph.has_edge("B", "D")
    with pytest.warns(UnroutedWarning, match="no route from A to C can be realised .* the A. path"):
        plan = plan_routes(b.maps, graph, "A", "C")
    assert len(plan.candidates) == 1
    walk = plan.candidates[0]
    assert walk.rooms[0] == "A" and walk.rooms[-1] == "C" and "D" in walk.rooms  # round the clutter through D
    assert walk.path.length_m == pytest.approx(plan.baseline.length_m)
    rec = plan.to_dict()["search"]
    assert "can be realised" in rec["fallback"] and "only candidate" in rec["fallback"]
    assert any(r["status"] == "not realised" and r["route"] == ["A", "B", "C"] for r in rec["routes"])
    assert [r["route"] for r in rec["routes"] if r.get("astar_walk")] == [list(walk.rooms)]
    assert rec["examined"] == len(rec["routes"])  # every route examined is listed, the walk among them


def _row_of_rooms(tmp_path, types: list[str], *, cut: tuple[int, ...] = (), shut: tuple[int, ...] = (),
                  topology=None):
    """A row of 4 m rooms named A, B, ... of ``types``, a 0.9 m door in each partition (none in the partitions
    ``shut``, each a 5 cm line: 1 is the one east of the first room) and a line of clutter from wall to wall across the rooms ``cut``
    (0: the first), as a map.yaml, its rooms.yaml and the bundle built (with the rooms' graph ``topology``)."""
    from PIL import Image

    from panav.pipeline import build_bundle
    from panav.pipeline.build import BuildOptions

    res, wall, side = 0.05, 4, 80  # 5 cm cells, 0.2 m walls, 4 m rooms
    n = len(types)
    W, H = n * side + wall, side + 2 * wall
    img = np.zeros((H, W), np.uint8)
    img[wall:H - wall, wall:W - wall] = 254
    for i in range(1, n):
        c = i * side
        img[:, c:c + wall] = 0
        if i in shut:  # a 5 cm partition (a glass wall's frame), no door
            img[wall:H - wall, c:c + wall] = 254
            img[:, c + wall // 2] = 0
        else:
            img[H // 2 - 9:H // 2 + 9, c:c + wall] = 254
    for i in cut:
        img[wall:H - wall, i * side + side // 2:i * side + side // 2 + 3] = 0  # 15 cm thick
    Image.fromarray(img).save(tmp_path / "row.pgm")
    (tmp_path / "row.yaml").write_text(f"image: row.pgm\nresolution: {res}\norigin: [0, 0, 0]\n")
    rows = []
    for i, ty in enumerate(types):
        x0, x1, y1 = 0.2 if i == 0 else i * side * res + 0.1, (i + 1) * side * res + 0.1, H * res - 0.2
        rows.append(f"- {{name: {'ABCDEFG'[i]}, type: {ty}, polygon: [[{x0}, 0.2], [{x1}, 0.2], [{x1}, {y1}], "
                    f"[{x0}, {y1}]]}}\n")
    (tmp_path / "rooms.yaml").write_text("rooms:\n" + "".join(rows))
    return build_bundle(tmp_path / "row.yaml", BuildOptions(rooms=str(tmp_path / "rooms.yaml"),
                                                           topology_file=topology)).bundle


def test_two_corridors_joined_only_through_an_open_plan_room_still_plan_and_say_so(tmp_path, cli):
    """A | H1 | R | H2 | E: two corridors joined only through R, a room of unknown use (an open-plan office, a
    corridor typed a room). No route passes hallways alone, but the robot walks through R: the candidates pass R,
    with a warning and plan.json saying so, not exit 3. Naming the transit types (--transit hallway) keeps them
    the only ones, as before; and where the rooms do not connect on the map at all, the error says where the way
    is cut."""
    from panav.errors import NoTransitRouteError
    from panav.planning import UnroutedWarning
    from panav.topology import topomap_from_bundle

    b = _row_of_rooms(tmp_path, ["office", "hallway", "room", "hallway", "office"])
    graph = topomap_from_bundle(b.rooms, b.edges).graph()
    with pytest.warns(UnroutedWarning, match="no route from A to E through hallway rooms: .*pass C too"):
        plan = plan_routes(b.maps, graph, "A", "E")
    assert [c.rooms for c in plan.candidates] == [("A", "B", "C", "D", "E")]
    assert plan.candidates[0].path.length_m == pytest.approx(plan.baseline.length_m, rel=0.05)
    rec = plan.to_dict()["search"]
    assert rec["through"] == ["C"] and "may pass C" in rec["fallback"]
    assert not any(r.get("astar_walk") for r in rec["routes"])
    with pytest.raises(NoTransitRouteError, match="through hallway rooms"):
        plan_routes(b.maps, graph, "A", "E", strict_transit=True)

    code, out, err = cli("build", tmp_path / "row.yaml", "--rooms", tmp_path / "rooms.yaml", "-o", tmp_path / "m")
    assert code == 0, err
    code, out, err = cli("plan", tmp_path / "m", "--start", "A", "--goal", "E", "-o", tmp_path / "p")
    assert code == 0 and "pass C too" in err
    from panav.planning import load_plan

    assert load_plan(tmp_path / "p").through_rooms == ("C",)
    assert '"route_note": "no route from A to E through hallway rooms; the routes may pass C' in \
        (tmp_path / "p" / "report.html").read_text()  # the report says it too
    # the privacy path and the frontier may pass C too (they keep to the candidates' rooms)
    code, out, err = cli("plan", tmp_path / "m", "--start", "A", "--goal", "E", "--selector", "privacy-path",
                         "--frontier", "2", "-o", tmp_path / "pp")
    assert code == 0, err
    assert "C" in load_plan(tmp_path / "pp").candidate(load_plan(tmp_path / "pp").selected).rooms
    code, out, err = cli("plan", tmp_path / "m", "--start", "A", "--goal", "E", "--transit", "hallway",
                         "-o", tmp_path / "p2")
    assert code == 3 and "through hallway rooms" in err and "Traceback" not in err
    code, out, err = cli("routes", tmp_path / "m", "--start", "A", "--goal", "E")  # what plan's candidates are
    assert code == 0 and "pass C too" in err and "A -> B -> C -> D -> E" in out
    assert cli("routes", tmp_path / "m", "--start", "A", "--goal", "E", "--transit", "hallway")[0] == 3

    (tmp_path / "cut").mkdir()
    cut = _row_of_rooms(tmp_path / "cut", ["office", "hallway", "room", "hallway", "office"], cut=(2,))
    with pytest.raises(NoRouteError, match="through hallway rooms, nor any way on the map: .*C is cut in two there"):
        plan_routes(cut.maps, topomap_from_bundle(cut.rooms, cut.edges).graph(), "A", "E")


def test_a_wall_between_two_open_rooms_is_no_opening_however_wide_the_floor_beside_it(tmp_path):
    """A | B | C with the rooms' graph of the open doors but the partition B | C a solid 5 cm line: the error says
    there is no opening where B and C meet. The open floor on both sides of the wall is no opening "wider than the
    robot" (the widest way across is measured, not the widest free cell near the wall)."""
    import json

    from panav.topology import topomap_from_bundle

    (tmp_path / "open").mkdir()
    (tmp_path / "shut").mkdir()
    b = _row_of_rooms(tmp_path / "open", ["office", "hallway", "office"])
    topo = tmp_path / "topo.json"
    topo.write_text(json.dumps({"nodes": [{"name": r.name, "type": r.type} for r in b.rooms],
                                "edges": [[e.a, e.b] for e in b.edges]}))
    shut = _row_of_rooms(tmp_path / "shut", ["office", "hallway", "office"], shut=(2,), topology=topo)
    graph = topomap_from_bundle(shut.rooms, shut.edges).graph()
    assert graph.has_edge("B", "C")
    with pytest.raises(NoRouteError, match="between B and C .* no opening where the rooms meet") as err:
        plan_routes(shut.maps, graph, "A", "C")
    assert "narrower" not in err.value.message
