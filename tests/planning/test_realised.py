"""No candidate is lost in silence: a route A* can walk is realised; one that cannot be is listed with its reason."""
from __future__ import annotations

import json

import networkx as nx
import numpy as np
import pytest

from panav.maps.grid import Grid
from panav.maps.metric import MapParams, MetricMaps, RoomInfo
from panav.planning import plan_routes

RES = 0.05  # [m]


def _floor(*, pillar_gap_cells: int = 3) -> tuple[MetricMaps, nx.Graph]:
    """room_7 opens onto hallway_5, which runs east into hallway_3 and room_9. A pillar stands in hallway_5 with only
    ``pillar_gap_cells`` of it free beside the pillar; below that gap, an alcove typed room (room_x) opens wide onto
    the corridor: the robot's way round the pillar clips the alcove's edge. hallway_9 stands apart."""
    H, W = 90, 250
    room = np.full((H, W), -1, np.int32)
    free = np.zeros((H, W), bool)
    boxes = {"room_7": (2, 19, 10, 50), "hallway_5": (20, 41, 2, 200), "hallway_3": (20, 41, 200, 245),
             "room_x": (41, 80, 70, 140), "room_9": (42, 70, 210, 240), "hallway_9": (83, 88, 150, 200)}
    names = list(boxes)
    for i, (r0, r1, c0, c1) in enumerate(boxes.values()):
        room[r0:r1, c0:c1] = i
        free[r0:r1, c0:c1] = True
    free[19, 25:42] = True  # room_7's door
    room[19, 25:42] = 0
    free[41, 218:232] = True  # room_9's door
    room[41, 218:232] = 4
    free[41, 140:218] = False  # the wall between the corridor and room_9
    free[20:41 - pillar_gap_cells, 100:112] = False  # the pillar
    grid = Grid(RES, (0.0, 0.0), (H, W))
    infos = []
    for i, n in enumerate(names):
        r, c = np.argwhere((room == i) & free).mean(axis=0)
        cell = tuple(int(v) for v in np.argwhere((room == i) & free)[
            np.argmin(np.sum((np.argwhere((room == i) & free) - [r, c]) ** 2, axis=1))])
        x, y = grid.cell_to_world(cell[0], cell[1])
        infos.append(RoomInfo(n, "hallway" if n.startswith("hallway") else "office", i, (float(x), float(y)), cell,
                              (0.0, 0.0, 1.0, 1.0), 100, int((room == i).sum())))
    maps = MetricMaps(grid, np.zeros((H, W, 3), np.uint8), free & (room >= 0), room,
                      np.zeros((H, W), np.float32), tuple(infos), 0.0, MapParams(resolution=RES))
    g = nx.Graph()
    for r in infos:
        g.add_node(r.name, type=r.type, pos=r.center_m)
    g.add_edges_from([("room_7", "hallway_5"), ("hallway_5", "hallway_3"), ("hallway_3", "room_9"),
                      ("hallway_5", "room_x")])
    return maps, g


def test_a_corridor_split_by_the_robot_s_size_is_walked_round_the_alcove_it_clips():
    maps, g = _floor()
    plan = plan_routes(maps, g, "room_7", "room_9", k=3)
    assert [c.rooms for c in plan.candidates] == [("room_7", "hallway_5", "hallway_3", "room_9")]
    assert plan.candidates[0].path.length_m <= plan.baseline.length_m * 1.1  # the A* baseline's way, not a detour
    assert plan.search.unrealised == []
    listed = plan.to_dict()["search"]["routes"]
    assert listed == [{"route": ["room_7", "hallway_5", "hallway_3", "room_9"], "status": "candidate",
                       "candidate": 0}]


def test_a_route_that_truly_cannot_be_walked_is_listed_with_its_reason(tmp_path):
    from panav.errors import NoRouteError
    from panav.planning import load_plan, save_plan

    maps, g = _floor()
    g.add_edge("room_7", "room_x")  # a passage the map does not have
    g.add_edges_from([("room_7", "hallway_9"), ("hallway_9", "hallway_3")])
    plan = plan_routes(maps, g, "room_7", "room_9", k=3)
    assert [c.rooms for c in plan.candidates] == [("room_7", "hallway_5", "hallway_3", "room_9")]
    (route, why), = plan.search.unrealised
    assert route == ("room_7", "hallway_9", "hallway_3", "room_9") and "hallway_9" in why
    save_plan(plan, tmp_path / "plan.json")
    d = json.loads((tmp_path / "plan.json").read_text())
    statuses = {tuple(r["route"]): r["status"] for r in d["search"]["routes"]}
    assert statuses[route] == "not realised"
    assert load_plan(tmp_path / "plan.json").search.unrealised == plan.search.unrealised
    with pytest.raises(NoRouteError):  # no gap at all beside the pillar and no alcove: no route
        m2, g2 = _floor(pillar_gap_cells=0)
        m2.traversable[41:80, 70:140] = False
        plan_routes(m2, g2, "room_7", "room_9", k=3)


def test_a_clipped_corner_is_not_a_visit_in_the_rooms_a_path_lists():
    from panav.planning.costmap import build_costmap
    from panav.planning.paths import PathPlanner, excursion_max_m

    maps, _ = _floor()
    pl = PathPlanner(maps, build_costmap(maps.traversable, RES))
    row = 40  # hallway_5's last row; room_x lies below it from column 70 to 139
    dip = int(excursion_max_m / RES) - 4  # shorter than a visit
    cells = np.array([(row, c) for c in range(60, 90)] + [(41, c) for c in range(90, 90 + dip)]
                     + [(row, c) for c in range(90 + dip, 150)])
    assert pl.rooms_along(cells) == ("hallway_5",)
    long = np.array([(row, c) for c in range(60, 80)] + [(45, c) for c in range(80, 130)] + [(row, 131)])
    assert pl.rooms_along(long) == ("hallway_5", "room_x", "hallway_5")  # a metre and more inside: a visit


def test_an_office_reached_only_through_another_room_is_routed_through_it():
    """A suite: room_9's inner office (room_10) opens only into room_9. The free-space rule joins them (a door,
    whatever the types) and every route to room_10 walks through room_9."""
    from dataclasses import replace

    from panav.topology import topology_from_maps

    maps, _ = _floor(pillar_gap_cells=12)  # room to pass the pillar inside the corridor
    room, free = maps.room_id.copy(), maps.traversable.copy()
    room[72:88, 210:240] = 6  # below room_9, a wall between them with a door
    free[72:88, 210:240] = True
    free[70:72, 210:240] = False
    free[70:72, 220:230] = True
    room[70:72, 220:230] = 4
    r9 = maps.rooms[4]
    inner = replace(r9, name="room_10", id=6, center_m=tuple(maps.grid.cell_to_world(80, 225)), center_cell=(80, 225))
    maps = replace(maps, room_id=room, traversable=free & (room >= 0), rooms=maps.rooms + (inner,))
    with pytest.warns(Warning, match="hallway_9"):  # the stand-alone hallway of the floor, as it should
        topo = topology_from_maps(maps)
    assert any({e.a, e.b} == {"room_9", "room_10"} and e.kind == "door" for e in topo.edges)
    plan = plan_routes(maps, topo.graph(), "room_7", "room_10", k=3)
    assert plan.candidates and all(c.rooms[-2:] == ("room_9", "room_10") for c in plan.candidates)
    # the privacy path may pass the anteroom too (it was kept to the hallways and found no way in)
    from panav.planning.costmap import build_costmap
    from panav.planning.paths import PathPlanner
    from panav.planning.privacy_path import budgeted_privacy_path

    assert "room_9" in plan.through_rooms
    pl = PathPlanner(maps, build_costmap(maps.traversable, RES))
    got = budgeted_privacy_path(pl, "room_7", "room_10", np.zeros(maps.traversable.shape, np.float32),
                                max_detour=3.0, through=plan.through_rooms)
    assert got.path.rooms[-2:] == ("room_9", "room_10")


@pytest.mark.parametrize("lam", [0.0, 8.0])
def test_the_privacy_path_walks_where_the_candidate_does_round_the_alcove_it_clips(lam):
    """The privacy path keeps to the corridors, start and goal, yet where those alone do not connect on the map it
    clips the cells near them as a route's realisation does: it is found wherever the candidate is."""
    from panav.planning import build_costmap, privacy_path
    from panav.planning.paths import PathPlanner

    maps, g = _floor()
    cm = build_costmap(maps.traversable, RES)
    cand = plan_routes(maps, g, "room_7", "room_9", k=3).candidates[0]
    exposure = np.zeros(maps.traversable.shape, np.float32)
    exposure[41:80, 70:140] = 1.0  # the alcove is an office: exposed
    p = privacy_path(PathPlanner(maps, cm), "room_7", "room_9", exposure, privacy_weight=lam, costmap=cm)
    assert p.length_m <= cand.path.length_m * 1.05
    if lam:  # the alcove exposed: no deeper into it than the candidate goes
        assert p.rooms == cand.rooms
