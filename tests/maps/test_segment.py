"""--rooms auto's segmentation: hand-made floors with known answers, invariants, and a synthetic building."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from panav.errors import EmptyDataError, InputError
from panav.maps import Grid, segment_free_space

RES = 0.02  # [m]


def floor(w_m: float, h_m: float):
    """An empty grid of w x h metres (all blocked) with its Grid."""
    H, W = int(round(h_m / RES)), int(round(w_m / RES))
    return np.zeros((H, W), bool), Grid(RES, (0.0, 0.0), (H, W))


def box(free, grid, x0, x1, y0, y1, value=True):
    """Set the cells whose centres lie in [x0, x1] x [y0, y1] [m]."""
    H, W = grid.shape
    r0, c0 = grid.world_to_cell(x0, y1)
    r1, c1 = grid.world_to_cell(x1, y0)
    free[max(0, r0):min(H, r1 + 1), max(0, c0):min(W, c1 + 1)] = value


def two_rooms(door_w: float, door_y: float = 2.0, wall=0.2):
    """Two 4 x 4 m rooms side by side, a wall of ``wall`` m between them with an opening of ``door_w`` m."""
    free, g = floor(9.0, 5.0)
    box(free, g, 0.3, 4.3, 0.5, 4.5)
    box(free, g, 4.3 + wall, 8.3 + wall, 0.5, 4.5)
    box(free, g, 4.3, 4.3 + wall, door_y - door_w / 2, door_y + door_w / 2)
    return free, g


def overhead_over(grid, x0, x1, y0, y1):
    over = np.zeros(grid.shape, bool)
    box(over, grid, x0, x1, y0, y1)
    return over


def test_a_door_separates_two_rooms_and_is_found_where_it_is():
    free, g = two_rooms(0.9)
    seg = segment_free_space(free, grid=g)
    assert len(seg.regions) == 2
    assert all(r.type == "room" for r in seg.regions)
    assert len(seg.passages) == 1
    p = seg.passages[0]
    assert p.kind == "door" and abs(p.center_m[0] - 4.4) < 0.2 and abs(p.center_m[1] - 2.0) < 0.3
    assert 0.7 < p.width_m < 1.1
    for r in seg.regions:  # each room's outline is its 4 x 4 m square (grown 0.1 m into the walls)
        assert 15.0 < r.area_m2 < 16.5
        x, y = r.polygon_m[:, 0], r.polygon_m[:, 1]
        area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        assert 15.5 < area < 18.5


def test_an_opening_wider_than_a_door_joins_the_rooms():
    free, g = two_rooms(2.0)
    assert len(segment_free_space(free, grid=g).regions) == 1
    assert len(segment_free_space(free, grid=g, door_width_max_m=2.5).regions) == 2


def test_a_cabinet_parts_a_room_only_where_no_lintel_is_seen():
    """A 4 x 4 m room with a 2 m row of cabinets across its middle (1 m gaps either side): with a ceiling and no
    wall over the gaps it is one room; the same gaps with a lintel over them are doors: two rooms."""
    free, g = floor(5.0, 5.0)
    box(free, g, 0.3, 4.3, 0.5, 4.5)
    box(free, g, 1.3, 3.3, 2.4, 2.6, value=False)  # the cabinets
    seg_no = segment_free_space(free, grid=g, overhead=np.zeros(g.shape, bool))
    assert len(seg_no.regions) == 1
    lintels = overhead_over(g, 0.3, 4.3, 2.35, 2.65)
    seg_yes = segment_free_space(free, grid=g, overhead=lintels)
    assert len(seg_yes.regions) == 2


def corridor_floor(length_m=30.0, doors=(3.0, 9.0, 15.0, 21.0, 27.0)):
    """A 2 m corridor along x with 5 x 4 m rooms north of it, one door each at ``doors`` [m]."""
    free, g = floor(length_m + 1.0, 8.0)
    box(free, g, 0.5, 0.5 + length_m, 1.0, 3.0)
    for k, x in enumerate(doors):
        x0 = 0.5 + 6.0 * k
        box(free, g, x0 + 0.1, x0 + 5.9, 3.2, 7.2)
        box(free, g, x - 0.45, x + 0.45, 3.0, 3.2)
    return free, g


def test_a_long_corridor_is_a_hallway_cut_into_segments_clear_of_doors():
    free, g = corridor_floor()
    seg = segment_free_space(free, grid=g)
    halls = [r for r in seg.regions if r.type == "hallway"]
    rooms = [r for r in seg.regions if r.type != "hallway"]
    assert len(rooms) == 5 and len(halls) in (3, 4)  # 30 m cut into about equal pieces of at most 10 m
    for h in halls:
        assert h.width_m < 2.2
        extent = h.polygon_m[:, 0].max() - h.polygon_m[:, 0].min()
        assert 6.0 < extent < 10.3
    junctions = [p for p in seg.passages if p.kind == "junction"]
    assert len(junctions) == len(halls) - 1
    for j in junctions:  # no cut within 0.5 m of a doorway
        assert min(abs(j.center_m[0] - x) for x in (3.0, 9.0, 15.0, 21.0, 27.0)) >= 0.45
    doors = [p for p in seg.passages if p.kind == "door"]
    assert len(doors) == 5
    for p in doors:  # each room's door opens onto one hallway segment
        assert {p.a, p.b} & {h.name for h in halls}


def test_a_turned_building_is_cut_across_its_corridor():
    """The same corridor floor turned by 30 degrees: the cuts run across the corridor, not along the grid."""
    from scipy import ndimage

    free, g = corridor_floor()
    turned = ndimage.rotate(free.astype(np.uint8), 30, order=0, reshape=True).astype(bool)
    g2 = Grid(RES, (0.0, 0.0), turned.shape)
    seg = segment_free_space(turned, grid=g2)
    halls = [r for r in seg.regions if r.type == "hallway"]
    assert len([r for r in seg.regions if r.type != "hallway"]) == 5
    assert 2 <= len(halls) <= 4
    for h in halls:  # a piece cut across a 2 m corridor is a strip 2 m wide, not a sliver
        assert h.width_m > 1.5


def test_names_follow_s3dis_and_small_rooms_are_storage():
    free, g = floor(10.0, 5.0)
    box(free, g, 0.3, 4.3, 0.5, 4.5)
    box(free, g, 4.5, 6.0, 2.0, 3.8)  # a 1.5 x 1.8 m closet, door to the room
    box(free, g, 4.3, 4.5, 2.5, 3.3)
    seg = segment_free_space(free, grid=g)
    assert sorted((r.type, r.name) for r in seg.regions) == [("room", "room_1"), ("storage", "storage_1")]


def test_labels_cover_the_free_space_and_polygons_are_valid_rooms_files(tmp_path):
    from panav.ingest.scan import RoomPolygon, format_rooms_file, load_rooms_file

    free, g = corridor_floor()
    seg = segment_free_space(free, grid=g)
    assert (seg.labels[free] >= 0).mean() > 0.99
    assert (seg.labels[~free] >= 0).mean() < 0.3  # only wall cells within 0.1 m of a region
    text = format_rooms_file([RoomPolygon(r.name, r.type, r.polygon_m) for r in seg.regions], header="test")
    p = tmp_path / "rooms.yaml"
    p.write_text(text)
    back = load_rooms_file(p)  # names, types, no crossing edges, no duplicate
    assert [(r.name, r.type) for r in back] == [(r.name, r.type) for r in seg.regions]


@settings(max_examples=25, deadline=None)
@given(door_w=st.floats(0.7, 1.2), door_y=st.floats(1.0, 3.0), wall=st.floats(0.1, 0.3))
def test_any_ordinary_door_in_any_wall_gives_two_rooms_and_one_passage_at_it(door_w, door_y, wall):
    free, g = two_rooms(door_w, door_y, wall)
    seg = segment_free_space(free, grid=g)
    assert len(seg.regions) == 2
    assert len(seg.passages) == 1
    assert abs(seg.passages[0].center_m[1] - door_y) < 0.35


def test_a_barrier_of_short_pieces_parts_two_rooms_that_clutter_of_its_size_would_not():
    """A lidar map's partition (a front's frame) is held as pieces no longer than a cabinet with cell-wide gaps
    between them: step 1 frees such obstacles as clutter, so without ``barriers`` the two rooms are one; named as
    barriers they part the rooms, with one door where the frame leaves its gap."""
    free, g = floor(9.0, 5.0)
    box(free, g, 0.3, 8.5, 0.5, 4.5)  # one 8.2 x 4 m hall ...
    bar = np.zeros_like(free)
    for y0 in (0.5, 1.55, 3.1):  # ... parted at x = 4.3-4.4 m by pieces of 1.0, 1.0 and 1.4 m with a 0.55 m door
        box(bar, g, 4.3, 4.4, y0, min(y0 + 1.0 if y0 < 3 else 4.5, 4.5))
    free &= ~bar
    assert len(segment_free_space(free, grid=g).regions) == 1
    seg = segment_free_space(free, grid=g, barriers=bar)
    assert len(seg.regions) == 2 and len(seg.passages) == 1
    assert abs(seg.passages[0].center_m[1] - 2.85) < 0.35
    # on cells coarser than the barrier is thick (10 cm: a cell is free where half of it is) it still parts them
    thin = bar & (np.arange(bar.shape[1]) < np.flatnonzero(bar.any(axis=0))[0] + 2)[None, :]  # 4 cm of it
    free2 = (free | bar) & ~thin
    coarse = segment_free_space(free2, grid=g, barriers=thin, resolution_m=0.1)
    assert len(coarse.regions) == 2 and len(coarse.passages) == 1


def test_options_are_checked_and_an_empty_map_is_an_error():
    free, g = two_rooms(0.9)
    with pytest.raises(InputError, match="--door-width-max"):
        segment_free_space(free, grid=g, door_width_max_m=0.2)
    with pytest.raises(InputError, match="--seg-resolution"):
        segment_free_space(free, grid=g, resolution_m=0.01)
    with pytest.raises(InputError, match="--hall-width-max"):
        segment_free_space(free, grid=g, hall_width_max_m=float("nan"))
    with pytest.raises(EmptyDataError):
        segment_free_space(np.zeros_like(free), grid=g)


def test_a_synthetic_building_is_segmented_as_its_truth(small_dataset):
    """The small preset's unlabelled PLY: every room found, doors found (the benchmark does the big floors)."""
    from panav.evaluation.segmentation import score_segmentation
    from panav.ingest import load_scene
    from panav.maps import auto_rooms

    truth = small_dataset["truth_data"]
    found = auto_rooms(load_scene(small_dataset["ply"], rooms="auto"))
    s = score_segmentation(found.segmentation, truth["rooms"], truth["doors"])
    assert s.mean_room_iou >= 0.85 and s.share_iou_50 == 1.0
    assert s.door_recall >= 0.9 and s.door_precision >= 0.9
    assert s.corridor_iou >= 0.85
    assert s.rooms_found == s.rooms_true


def test_a_type_near_the_corridor_rules_is_marked_uncertain_either_way():
    from panav.maps.segment import type_confidence, type_uncertain_below

    # index 0 unused; 1: a clear corridor; 2: a clear office; 3: a corridor 2.9 m wide (limit 3.0);
    # 4: a room 3.1 m wide that is long and joins three (a corridor but for 10 cm); 5: a room long 2.8 widths
    width = np.array([0.0, 1.8, 4.5, 2.9, 3.1, 2.0])
    elong = np.array([0.0, 12.0, 1.2, 6.0, 6.0, 2.8])
    degree = np.array([0, 4, 1, 3, 3, 3])
    conf, doubt = type_confidence(width, elong, degree, hall_width_max_m=3.0, hall_elongation=3.0)
    assert conf[1] == 1.0 and conf[2] == 1.0 and doubt[1] == doubt[2] == ""
    assert all(conf[j] < type_uncertain_below for j in (3, 4, 5))
    assert "width 2.9 m" in doubt[3] and "width 3.1 m" in doubt[4] and "length 2.8 widths" in doubt[5]


def _hall_with_offices(n_offices: int):
    """A hall 8 x 5 m with ``n_offices`` 2.5 x 3 m offices along its north side, each opening into it alone
    through a 0.9 m door."""
    free, g = floor(9.0, 9.5)
    box(free, g, 0.5, 8.5, 0.5, 5.5)  # the hall
    for i in range(n_offices):
        x0 = 0.5 + i * 2.7
        box(free, g, x0, x0 + 2.5, 5.7, 8.7)  # an office behind a 0.2 m wall
        box(free, g, x0 + 0.8, x0 + 1.7, 5.5, 5.7)  # its door
    return free, g


def test_a_hall_that_is_the_only_way_into_several_rooms_is_a_hallway():
    free, g = _hall_with_offices(3)
    seg = segment_free_space(free, grid=g)
    hall = seg.regions[int(seg.labels[g.world_to_cell(4.5, 2.0)])]
    assert hall.type == "hallway"  # 8 x 5 m: no corridor's shape, but every office opens into it alone
    offices = {seg.regions[int(seg.labels[g.world_to_cell(0.5 + i * 2.7 + 1.25, 7.2)])].name for i in range(3)}
    assert len(offices) == 3 and all(r.type == "room" for r in seg.regions if r.name in offices)
    doors = [p for p in seg.passages if hall.name in (p.a, p.b)]
    assert len(doors) == 3 and all(p.kind == "door" for p in doors)
    # with two offices it stays a room: a suite's anteroom, whose offices are reached through it
    seg2 = segment_free_space(_hall_with_offices(2)[0], grid=g)
    assert seg2.regions[int(seg2.labels[g.world_to_cell(4.5, 2.0)])].type == "room"


def _line_cells(r0: float, c0: float, angle_rad: float, length_cells: int):
    """The cells of a digital line (8-connected, one cell thick) from (r0, c0) at ``angle_rad`` (row 0 north)."""
    t = np.arange(length_cells * 2) * 0.5
    r = np.round(r0 - t * np.sin(angle_rad)).astype(int)
    c = np.round(c0 + t * np.cos(angle_rad)).astype(int)
    return r, c


def test_a_wall_drawn_one_cell_thick_at_an_angle_still_parts_two_rooms():
    """A 10 cm robot map of a floor turned 36 deg: its walls are single diagonal cells, 8-connected. They are walls,
    not a row of specks each small enough to pass for clutter."""
    res = 0.1
    H = W = 90
    g = Grid(res, (0.0, 0.0), (H, W))
    rr, cc = np.indices((H, W))
    a = np.radians(36.0)
    u = (cc - 45) * np.cos(a) - (45 - rr) * np.sin(a)  # [cells] along the floor's long axis
    v = (cc - 45) * np.sin(a) + (45 - rr) * np.cos(a)  # [cells] across it
    free = (np.abs(u) < 38) & (np.abs(v) < 18)  # a 7.6 x 3.6 m floor, turned
    r, c = _line_cells(45 + 19 * np.cos(a), 45 - 19 * np.sin(a), np.pi / 2 - a, 38)  # the partition, u = 0
    pv = (c - 45) * np.sin(a) + (45 - r) * np.cos(a)
    shut = np.abs(pv) >= 5  # a 1 m door in its middle
    wall = np.zeros((H, W), bool)
    wall[r[shut], c[shut]] = True
    assert not (wall[:-1] & wall[1:]).all()  # (a diagonal line: its cells touch at corners)
    seg = segment_free_space(free & ~wall, grid=g, resolution_m=res)
    west = seg.labels[int(round(45 - 20 * np.sin(a))), int(round(45 - 20 * np.cos(a)))]  # u = -2 m, v = 0
    east = seg.labels[int(round(45 + 20 * np.sin(a))), int(round(45 + 20 * np.cos(a)))]
    assert west >= 0 and east >= 0 and west != east, seg.regions
    names = {seg.regions[west].name, seg.regions[east].name}
    assert any(p.kind == "door" and {p.a, p.b} == names for p in seg.passages)


def test_laser_spray_behind_a_wall_is_no_room():
    """A 2-D SLAM map's laser spray (10 cm cells, as Willow's): rays of free cells fanned through a wall's gaps into
    unknown space, no door onto anything. It is no region; a room shut off by a closed door (walls all round,
    nothing unknown beside it) stays one."""
    res = 0.1
    H, W = 60, 140
    g = Grid(res, (0.0, 0.0), (H, W))
    free = np.zeros((H, W), bool)
    free[5:55, 5:45] = True  # a 4 x 5 m room
    free[5:55, 55:75] = True  # a 2 x 5 m room behind a closed door: walls all round
    unknown = np.ones((H, W), bool)
    unknown[2:58, 2:78] = False  # what the robot saw: the two rooms and their walls
    fan = np.zeros((H, W), bool)
    fan[24:37, 79:92] = True  # the spray behind the east wall: a 1.3 m wedge ...
    fan[24:37:4, 92:132] = True  # ... and its rays, a cell wide, 4 m long, unknown between them
    free |= fan
    unknown &= ~fan
    seg = segment_free_space(free, grid=g, resolution_m=res, unobserved=unknown)
    assert (seg.labels[fan] < 0).all()  # no region
    assert seg.labels[30, 25] >= 0 and seg.labels[30, 65] >= 0 and seg.labels[30, 25] != seg.labels[30, 65]
    assert len(seg.regions) == 2
