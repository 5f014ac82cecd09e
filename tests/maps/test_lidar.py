"""A lidar SLAM map (panav.maps.lidar): told from a dense scan, its free space inferred, its rooms found with no option."""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from panav.errors import EmptyDataError, InputError
from panav.ingest.trajectory import TrajectoryRowsWarning, read_trajectory
from panav.maps.grid import Grid
from panav.maps.lidar import cloud_kind, lidar_free_space, HeightBands


@pytest.fixture(scope="module")
def lidar_files(small_building, tmp_path_factory):
    """The small building's VLP-16 map (at 0.45 m), as FAST-LIO writes it, with its trajectory."""
    from panav.synth.lidar import simulate

    m = simulate(small_building, "vlp16", seed=1)
    d = tmp_path_factory.mktemp("lidar")
    return m.write_pcd(d / "map.pcd"), m.write_tum(d / "traj.tum"), m


def _scores(mapdir, truth):
    from panav.evaluation.segmentation import score_rooms
    from panav.maps import load_bundle

    b = load_bundle(mapdir)
    seg = b.segmentation
    m = b.maps
    passages = [(p["a"], p["b"], p["kind"], p["center_m"]) for p in seg["passages"]]
    return score_rooms(m.room_id, m.grid, [(r.name, r.type) for r in m.rooms], passages, truth["rooms"],
                       truth["doors"], offset_m=b.frame_offset_m or (0.0, 0.0))


def test_a_voxel_filtered_lidar_map_is_told_from_a_dense_scan(lidar_files, small_building):
    from panav.synth import conditions as C

    _, _, m = lidar_files
    fz = float(small_building.truth["floor_z"])
    assert cloud_kind(m.xyz, fz).kind == "lidar-map"
    dense = np.concatenate([r.points for r in small_building.scene().rooms])
    assert cloud_kind(dense, fz).kind == "dense"
    thin, _ = C.thin(dense, np.zeros((len(dense), 3), np.uint8), spacing_m=0.10, from_spacing_m=0.04, seed=1)
    assert cloud_kind(thin, fz).kind == "dense"  # a scanner's cloud thinned at random still shows its floor


def test_the_lidar_map_builds_into_its_rooms_with_no_option(lidar_files, small_building, tmp_path, cli):
    pcd, _, _ = lidar_files
    code, out, err = cli("build", pcd, "--rooms", "auto", "-o", tmp_path / "M")
    assert code == 0, err
    scene = json.loads((tmp_path / "M" / "scene.json").read_text())
    assert scene["scan"]["cloud"]["kind"] == "lidar-map" and scene["scan"]["cloud"]["told"] == "found"
    assert scene["grid"]["resolution"] == pytest.approx(0.05)  # the lidar grid, not the scanner's 2 cm
    assert "orientation" not in scene["scan"]  # a SLAM map is never turned over
    regions = scene["segmentation"]["regions"]
    assert all(0.0 <= r["type_confidence"] <= 1.0 for r in regions)
    unsure = {r["name"] for r in regions if r.get("type_doubt")}
    text = (tmp_path / "M" / "rooms.yaml").read_text()
    assert text.count("# type uncertain") == len(unsure)  # each unsure type marked where it is corrected
    s = _scores(tmp_path / "M", small_building.truth)
    assert s.mean_room_iou >= 0.8 and s.share_iou_50 >= 0.8, s.room_iou
    code, out, _ = cli("info", tmp_path / "M")
    assert "lidar SLAM map" in out


def test_the_routes_map_keeps_every_wall_the_rooms_were_cut_along(lidar_files):
    """Returns beyond every room's outline (a wall's far face, a wall no room reached) are left out of the rooms'
    points; the routes' map is still the free space the rooms were cut from, so no wall opens on it."""
    from panav.maps.lidar import onto_grid
    from panav.pipeline import build_bundle
    from panav.pipeline.build import BuildOptions

    pcd, _, _ = lidar_files
    res = build_bundle(pcd, BuildOptions(rooms="auto", cache=False))
    first, maps = res.found.first_pass, res.bundle.maps
    placed = onto_grid(first.lidar, first.grid, maps.grid)
    assert placed is not None
    assert np.array_equal(maps.traversable, placed.traversable)
    assert not (maps.traversable & placed.walls).any()
    assert np.all(maps.room_id[maps.traversable] >= 0)  # every free cell in a room


def test_the_trajectory_carves_free_space_and_a_dense_scan_refuses_it(lidar_files, small_building, small_dataset,
                                                                       tmp_path, cli):
    pcd, traj, m = lidar_files
    code, _, err = cli("build", pcd, "--rooms", "auto", "--trajectory", traj, "-o", tmp_path / "T")
    assert code == 0, err
    scene = json.loads((tmp_path / "T" / "scene.json").read_text())
    assert scene["scan"]["cloud"]["trajectory_poses"] == len(m.poses)
    assert _scores(tmp_path / "T", small_building.truth).mean_room_iou >= 0.8
    code, _, err = cli("build", small_dataset["ply"], "--rooms", "auto", "--trajectory", traj, "-o", tmp_path / "D")
    assert code == 2 and "dense" in err and "--cloud lidar-map" in err
    code, _, err = cli("build", pcd, "--rooms", "auto", "--trajectory", tmp_path / "none.tum", "-o", tmp_path / "N")
    assert code == 2 and "no such trajectory file" in err


def test_tum_and_kitti_poses_are_read_and_malformed_rows_counted(tmp_path):
    tum = tmp_path / "a.tum"
    tum.write_text("# t x y z qx qy qz qw\n0 1 2 0.5 0 0 0 1\n1 2 3 0.5 0 0 0 1\nbad row\n2 3 4 0.5 0 0\n")
    with pytest.warns(TrajectoryRowsWarning, match=r"2 malformed row\(s\) skipped \(first at line 4\)"):
        xyz = read_trajectory(tum)
    np.testing.assert_allclose(xyz, [[1, 2, 0.5], [2, 3, 0.5]])
    kitti = tmp_path / "a.kitti"
    kitti.write_text("1 0 0 5 0 1 0 6 0 0 1 0.4\n1 0 0 7 0 1 0 8 0 0 1 0.4\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_allclose(read_trajectory(kitti), [[5, 6, 0.4], [7, 8, 0.4]])
    (tmp_path / "empty.tum").write_text("# nothing\n")
    with pytest.raises(EmptyDataError):
        read_trajectory(tmp_path / "empty.tum")
    with pytest.raises(InputError, match="no such trajectory"):
        read_trajectory(tmp_path / "missing.tum")


def _two_rooms():
    """Two 4 x 4 m rooms side by side at 5 cm, a wall between them with a 1 m door, walls seen as sparse returns."""
    res = 0.05
    H, W = 100, 180
    obst = np.zeros((H, W), bool)
    obst[8:12, 8:173] = obst[88:92, 8:173] = True  # walls 20 cm thick
    obst[8:92, 8:12] = obst[8:92, 169:173] = True
    obst[8:92, 88:92] = True
    obst[45:66, 88:92] = False  # the door
    rng = np.random.default_rng(0)
    sparse = obst & (rng.random(obst.shape) < 0.7)  # the voxel filter's gaps along the walls
    return res, Grid(res, (0.0, 0.0), (H, W)), obst, sparse


def test_floor_evidence_spreads_to_the_walls_and_fills_what_they_enclose():
    res, grid, walls, sparse = _two_rooms()
    floor = np.zeros(walls.shape, bool)
    floor[40:60, 30:60] = floor[40:60, 120:150] = True  # floor seen near the sensor's path only
    table = np.zeros(walls.shape, bool)
    table[20:34, 40:68] = True  # a free-standing table seen from below (0.7 x 1.4 m)
    fs = lidar_free_space(floor, sparse | table, grid=grid)
    inner = np.zeros(walls.shape, bool)
    inner[13:87, 13:87] = inner[13:87, 93:168] = True
    assert fs.room_space[inner].mean() > 0.97  # the whole of both rooms, the table's footprint included
    assert not fs.traversable[table].any()  # ... which the robot may not cross
    assert not fs.room_space[:8].any() and not fs.room_space[:, :8].any()  # nothing outside the outer walls
    assert fs.walls[walls].mean() > 0.8 and not fs.walls[table].any()  # the gaps of the filter closed, mostly


@pytest.mark.parametrize("apart_m", [2.5, 3.0])
def test_two_stretches_of_seen_floor_leave_no_seam_across_a_corridor(apart_m):
    """A 2 m corridor whose floor was seen at two spots 2.5 or 3 m apart (more than twice the spread's reach: a
    seam of 0.1 or 0.55 m between the spreads; the real FAST-LIO map leaves 0.6 m between a room and its
    corridor), a door in its wall between them onto a space never seen: the corridor is one piece of floor, not two
    cut by a strip of unknown cells, and the unseen space beyond the door stays outside."""
    from scipy import ndimage

    res = 0.05
    H, W = 120, 200
    obst = np.zeros((H, W), bool)
    obst[40:44, 5:195] = obst[84:88, 5:195] = True  # the corridor's walls, 2 m apart
    far = 70 + round(apart_m / res)
    obst[40:44, 90:110] = False  # a 1 m door onto the unseen space north of it, over the seam
    floor = np.zeros((H, W), bool)
    floor[46:82, 70] = floor[46:82, far] = True  # floor returns along two lines across the corridor
    fs = lidar_free_space(floor, obst, grid=Grid(res, (0.0, 0.0), (H, W)))
    lab, _ = ndimage.label(fs.traversable)
    assert lab[60, 70] > 0 and lab[60, 70] == lab[60, far]  # one corridor
    assert fs.traversable[46:82, 80:far - 10].all()
    assert not fs.room_space[:30].any()  # the space beyond the door is no floor of the map


def test_floor_evidence_does_not_slip_through_a_gap_in_a_wall_into_the_void_behind_it():
    """A corridor seen along its floor, a 0.3 m gap in its north wall (narrower than a person) onto a void between
    two walls no one walks: the void stays out of the floor; a 0.9 m door in the same wall lets it in."""
    res = 0.05
    H, W = 100, 200
    obst = np.zeros((H, W), bool)
    obst[10:14, 5:195] = obst[40:44, 5:195] = obst[84:88, 5:195] = True  # the void between 10 and 44, the corridor
    obst[10:88, 5:9] = obst[10:88, 191:195] = True  # end walls
    floor = np.zeros((H, W), bool)
    floor[50:80:4, 20:180:4] = True  # the corridor's floor returns
    grid = Grid(res, (0.0, 0.0), (H, W))
    gap = obst.copy()
    gap[40:44, 100:106] = False  # 0.3 m
    fs = lidar_free_space(floor, gap, grid=grid)
    assert fs.traversable[46:82, 20:180].mean() > 0.95  # the corridor
    assert not fs.room_space[16:38, 20:180].any()  # not the void
    door = obst.copy()
    door[40:44, 100:118] = False  # 0.9 m
    fs = lidar_free_space(floor, door, grid=grid)
    assert fs.room_space[16:38, 90:128].mean() > 0.5  # the room behind a door is floor the sensor saw into


def test_a_few_returns_scattered_behind_a_wall_make_no_floor_but_a_room_seen_through_a_window_does():
    """Range noise puts a floor return at a thin wall's foot on its far side, into a void no one walks (a shaft, a
    building's core): a handful of such returns make no floor there. A closed room whose floor was seen through a
    window (no door, dozens of returns) is floor all the same."""
    res = 0.05
    H, W = 140, 200
    obst = np.zeros((H, W), bool)
    obst[10:12, 5:195] = obst[48:50, 5:195] = obst[90:92, 5:195] = obst[130:132, 5:195] = True  # 10 cm walls
    obst[10:132, 5:7] = obst[10:132, 193:195] = True  # end walls
    floor = np.zeros((H, W), bool)
    floor[54:88:4, 20:180:4] = True  # the corridor's floor returns (rows 50-90)
    floor[51, 60] = floor[51, 61] = floor[52, 140] = False
    floor[46, 60] = floor[45, 61] = floor[46, 140] = True  # three returns just beyond the north wall: the void
    floor[100:124:3, 80:104:3] = True  # 64 returns seen through a window in the south wall: a closed room
    fs = lidar_free_space(floor, obst, grid=Grid(res, (0.0, 0.0), (H, W)))
    assert fs.traversable[54:88, 20:180].mean() > 0.95  # the corridor
    assert not fs.room_space[13:47].any()  # no floor in the void, not even around the stray returns
    assert fs.room_space[96:128, 60:120].mean() > 0.9  # the room behind the window is floor


def test_a_thin_wall_between_two_doors_stays_a_wall_when_seen_tall_and_low():
    res, grid, walls, _ = _two_rooms()
    obst = walls.copy()
    obst[8:12, 60:80] = obst[8:12, 100:120] = False  # two doors in the north wall ...
    floor = np.zeros(walls.shape, bool)
    floor[40:60, 30:150] = True
    fs_plain = lidar_free_space(floor, obst, grid=grid)
    piece = np.zeros(walls.shape, bool)
    piece[8:12, 80:100] = True  # ... with the wall between them standing alone (1 m)
    low = upper = tall = piece & obst
    fs = lidar_free_space(floor, obst, grid=grid, bands=HeightBands(low, upper, tall))
    assert fs.walls[piece & obst].all()
    none = np.zeros_like(obst)
    fs_table = lidar_free_space(floor, obst, grid=grid, bands=HeightBands(none, upper, none))
    assert not fs_table.walls[piece & obst].any()  # seen at one height only: a table's edge, not a wall
    assert fs_plain.walls[piece & obst].all()  # with no heights, a thin long piece is a wall


def _bands(walls, **extra):
    """Height bands with the walls seen low, upper and tall, and each extra mask added to the bands it names."""
    b = {"low": walls.copy(), "upper": walls.copy(), "tall": walls.copy(), "middle": np.zeros_like(walls)}
    for name, mask in extra.items():
        for band in name.split("_"):
            b[band] = b[band] | mask
    return HeightBands(b["low"], b["upper"], b["tall"], b["middle"])


def test_a_desk_seen_only_at_its_top_is_furniture_even_against_a_wall():
    res, grid, walls, _ = _two_rooms()
    desk = np.zeros(walls.shape, bool)
    desk[12:26, 30:58] = True
    desk[13:25, 31:57] = False  # a desk's top seen from below its edge: an outline 1.4 x 0.7 m, joined to the wall
    floor = np.zeros(walls.shape, bool)
    floor[40:60, 30:60] = floor[40:60, 120:150] = True
    fs = lidar_free_space(floor, walls | desk, grid=grid, bands=_bands(walls))
    assert not fs.walls[16:, :][desk[16:, :]].any()  # beyond the wall's own face (the filter's gap)
    assert fs.room_space[13:87, 13:87].mean() > 0.97  # the desk's footprint is room, not a wall cutting it off
    assert not fs.traversable[desk].any()


def test_a_wall_between_two_doors_keeps_its_cells_when_joined_to_a_chair_beside_it():
    res, grid, walls, _ = _two_rooms()
    obst = walls.copy()
    obst[8:12, 20:40] = obst[8:12, 60:80] = False  # two doors in the west room's north wall ...
    piece = np.zeros(walls.shape, bool)
    piece[8:12, 40:60] = True  # ... the 1 m of wall between them standing alone
    chair = np.zeros(walls.shape, bool)
    chair[14:26, 44:56] = True  # a 0.6 m chair 10 cm from it: the filter's gap closing joins the two
    floor = np.zeros(walls.shape, bool)
    floor[40:60, 30:150] = True
    fs = lidar_free_space(floor, obst | chair, grid=grid, bands=_bands(obst & ~piece, low_upper_tall=piece,
                                                                       low_middle=chair))
    assert fs.walls[piece].all()
    assert not fs.walls[16:, :][chair[16:, :]].any()  # beyond the piece's own face (the filter's gap)


def _glass_front():
    """Two rooms (5 m tall) parted by a glass front seen only as dashes of its frame: 25 cm dashes, 45 cm apart."""
    res = 0.05
    H, W = 120, 180
    walls = np.zeros((H, W), bool)
    walls[8:12, 8:173] = walls[108:112, 8:173] = True
    walls[8:112, 8:12] = walls[8:112, 169:173] = True
    dashes = np.zeros((H, W), bool)
    for r0 in range(12, 108, 14):
        dashes[r0:r0 + 5, 88:91] = True
    floor = np.zeros((H, W), bool)
    floor[20:100, 20:80] = floor[20:100, 100:160] = True
    return res, Grid(res, (0.0, 0.0), (H, W)), walls, dashes, floor


def test_a_glass_front_seen_as_dashes_of_its_frame_is_a_wall():
    from scipy import ndimage

    res, grid, walls, dashes, floor = _glass_front()
    fs = lidar_free_space(floor, walls | dashes, grid=grid, bands=_bands(walls, low=dashes))
    assert fs.walls[12:108, 88:91].mean() > 0.9  # the dashes and the gaps between them
    assert ndimage.label(fs.room_space)[1] == 2  # two rooms, not one
    # the same dashes seen above the frame's height too (a sofa's back, a row of chairs) stay furniture
    fs_sofa = lidar_free_space(floor, walls | dashes, grid=grid, bands=_bands(walls, low_middle=dashes))
    assert not fs_sofa.walls[20:100][dashes[20:100]].any()  # (the end dashes touch the walls: walls)
    assert ndimage.label(fs_sofa.room_space)[1] == 1


def test_a_glass_front_between_two_doors_is_a_wall():
    """An office's front: 2.6 m of frame dashes (25 cm, 20 cm apart) between two doors of 0.8 and 1.2 m. The
    rooms stay joined through the doors; the front itself is a wall, not a row of furniture."""
    res, grid, walls, _, floor = _glass_front()
    dashes = np.zeros(walls.shape, bool)
    for r0 in range(28, 80, 9):  # rows 28-77; the doors 12-27 and 78-107
        dashes[r0:r0 + 5, 88:91] = True
    fs = lidar_free_space(floor, walls | dashes, grid=grid, bands=_bands(walls, low=dashes))
    assert fs.walls[28:78, 88:91].mean() > 0.9
    assert not fs.walls[14:26, 80:100].any() and not fs.walls[80:106, 80:100].any()  # the doors stay open


def test_a_glass_front_parted_by_a_door_is_one_wall_with_the_door_open():
    """An office's front seen as dots of its frame 45 cm apart (the real FAST-LIO office map's), between two doors
    and parted by a third (0.95 m): 1.45 m of dots, the door, 0.55 m of dots. Neither stretch is the 2.5 m a line of
    dashes needs alone; the front as a whole (3 m, six dots) is. Its gaps narrower than a door are closed, the
    doors stay open. Two pieces of furniture in such a line are no front."""
    res, grid, walls, _, floor = _glass_front()
    dots = np.zeros(walls.shape, bool)
    for r0 in (26, 35, 44, 53, 74, 83):  # rows 26-54 and 74-84; the doors 12-25, 55-73 and 85-107
        dots[r0:r0 + 2, 88:91] = True
    fs = lidar_free_space(floor, walls | dots, grid=grid, bands=_bands(walls, low=dots))
    assert fs.walls[26:55, 88:91].mean() > 0.9 and fs.walls[74:85, 88:91].mean() > 0.9
    for door in ((14, 24), (57, 72), (87, 106)):
        assert not fs.walls[door[0]:door[1], 80:100].any(), door  # the doors stay open
    pair = np.zeros(walls.shape, bool)
    pair[26:50, 88:91] = pair[68:85, 88:91] = True  # a cabinet's and a desk's sides in a line, 0.9 m apart
    fs = lidar_free_space(floor, walls | pair, grid=grid, bands=_bands(walls, low=pair))
    assert not fs.walls[pair].any()


def _frameless_front():
    """A row of three offices (each 6 x 4 m) over a corridor 2.8 m wide. The middle office's front is frameless
    glass beside its door (0.95 m, 15 cm jambs): the map holds each pane as a few short dashes at the sensor's
    height (10 cm, 40 cm apart), where the sensor passed square to it. Its neighbours' fronts are solid walls on the
    same line. Inside it, a desk's edge: a thin line of dashes (1.6 m) from its back wall."""
    res = 0.05
    H, W = 180, 380
    walls = np.zeros((H, W), bool)
    walls[8:12, 8:372] = walls[164:168, 8:372] = True  # the back walls and the corridor's far wall
    walls[8:168, 8:12] = walls[8:168, 368:372] = True
    for c in (128, 248):  # the offices' side walls
        walls[8:92, c:c + 4] = True
    walls[88:92, 8:128] = walls[88:92, 252:372] = True  # the neighbours' fronts
    walls[88:92, 60:70] = walls[88:92, 308:318] = False  # ... with their doors
    door = (slice(88, 92), slice(178, 197))  # the middle office's door (0.95 m) ...
    walls[88:92, 175:178] = walls[88:92, 197:200] = True  # ... and its jambs
    dashes = np.zeros((H, W), bool)
    for c0 in list(range(136, 172, 8)) + list(range(204, 246, 8)):  # the panes beside it
        dashes[89:91, c0:c0 + 2] = True
    desk = np.zeros((H, W), bool)
    desk[12:44:6, 150:152] = True  # a desk's edge: dashes 30 cm apart down from the back wall
    floor = np.zeros((H, W), bool)
    floor[20:80, 20:120] = floor[20:80, 140:240] = floor[20:80, 260:360] = True
    floor[100:160, 20:360] = True
    return res, Grid(res, (0.0, 0.0), (H, W)), walls, dashes, desk, door, floor


def test_a_frameless_glass_front_seen_as_a_few_dashes_on_the_walls_line_is_a_wall():
    from scipy import ndimage

    res, grid, walls, dashes, desk, door, floor = _frameless_front()
    fs = lidar_free_space(floor, walls | dashes | desk, grid=grid,
                          bands=_bands(walls, low=dashes | desk, middle=dashes | desk))
    front = np.zeros(walls.shape, bool)
    front[89:91, 134:174] = front[89:91, 202:246] = True
    assert fs.walls[front].mean() > 0.9  # the panes and the gaps between their dashes
    assert not fs.walls[88:92, 180:195].any() and fs.traversable[88:92, 181:194].all()  # the door stays open
    assert not fs.walls[16:44, 146:156].any()  # the desk's edge is furniture: no wall's line runs on into it
    # the office is its own room: with its door cut, its floor is apart from the corridor's
    cut = fs.room_space.copy()
    cut[door] = cut[88:92, 60:70] = cut[88:92, 308:318] = False
    lab = ndimage.label(cut)[0]
    assert lab[50, 190] != lab[130, 190]


@pytest.mark.parametrize("turn_deg", [20.0, -25.0])
def test_the_walls_lines_are_the_walls_own_when_the_map_is_turned(turn_deg):
    """The corridor, its 0.3 m gap and the void behind it of the test above, turned on the map (a SLAM map's frame
    is wherever the robot started): the rules close along the walls' own lines (the axis found on the image, whose
    rows run south, is turned back to +x), so the floor still does not slip through the gap."""
    res = 0.05
    H = W = 240
    rr, cc = np.indices((H, W), dtype=np.float64)
    a = np.radians(turn_deg)
    # each cell in the corridor's own frame (u along it, v across it, rows of the upright test), turned about the
    # middle; row 0 north, so a turn anticlockwise on the map is clockwise in (row, col)
    x, y = cc - W / 2, (H / 2) - rr
    u = x * np.cos(a) + y * np.sin(a) + 100
    v = -(-x * np.sin(a) + y * np.cos(a)) + 50

    def box(v0, v1, u0, u1):
        return (v >= v0) & (v < v1) & (u >= u0) & (u < u1)

    obst = box(10, 14, 5, 195) | box(40, 44, 5, 100) | box(40, 44, 106, 195) | box(84, 88, 5, 195)
    obst |= box(10, 88, 5, 9) | box(10, 88, 191, 195)
    floor = box(50, 80, 20, 180) & (np.mod(u, 4) < 1) & (np.mod(v, 4) < 1)
    fs = lidar_free_space(floor, obst, grid=Grid(res, (0.0, 0.0), (H, W)))
    assert fs.traversable[box(46, 82, 20, 180)].mean() > 0.9  # the corridor
    assert fs.room_space[box(16, 38, 20, 180)].mean() < 0.05  # not the void


def _filtered_walls(voxel_m: float, keep: str, seed: int = 0) -> np.ndarray:
    """The four walls of a 10 x 6 m room, 2.5 m high, densely sampled (1 cm noise), through a ``voxel_m`` voxel
    filter keeping each voxel's first point or its points' centroid (FAST-LIO's and PCL's kinds)."""
    rng = np.random.default_rng(seed)
    n = 150_000
    t, h, side = rng.random(n), rng.random(n) * 2.5, rng.integers(0, 4, n)
    x = np.where(side < 2, t * 10, np.where(side == 2, 0.0, 10.0))
    y = np.where(side >= 2, t * 6, np.where(side == 0, 0.0, 6.0))
    p = np.column_stack([x, y, h]) + rng.normal(0, 0.01, (n, 3))
    key = np.floor(p / voxel_m).astype(np.int64) + 8  # >= 0 (1 cm noise about walls from 0 m)
    _, first, inv = np.unique((key[:, 0] * 1000 + key[:, 1]) * 1000 + key[:, 2], return_index=True,
                              return_inverse=True)
    if keep == "first":
        return p[np.sort(first)]
    inv = inv.ravel()
    return np.column_stack([np.bincount(inv, weights=p[:, j]) for j in range(3)]) / np.bincount(inv)[:, None]


@pytest.mark.parametrize("keep", ["first", "centroid"])
def test_the_voxel_filter_is_read_from_the_map_and_a_coarse_one_closes_wider_gaps(keep):
    from panav.maps.lidar import gap_m, voxel_size_m, wall_gap_m

    for v in (0.12, 0.2, 0.3):
        assert v <= voxel_size_m(_filtered_walls(v, keep)) <= 1.25 * v
    assert wall_gap_m(_filtered_walls(0.1, keep)) == gap_m  # a 10 or 12 cm filter's map: the gaps it leaves
    coarse = wall_gap_m(_filtered_walls(0.2, keep))
    assert 0.2 <= coarse <= 0.3  # a 20 cm filter leaves wider ones


def _office_with_a_framed_front():
    """An office (4.4 x 3.4 m) beside a corridor (1.9 m wide) and a second room with a solid front. The office's front
    is a frame seen at its foot only (10 cm, 1.5 m and 1.2 m either side of its 1 m doorway, 35 cm short of the side
    walls: the real FAST-LIO office map's west office), too short to pass for a wall; in the office, a desk."""
    res = 0.05
    H, W = 132, 200
    walls = np.zeros((H, W), bool)
    walls[8:12, 8:192] = walls[120:124, 8:192] = True
    walls[8:124, 8:12] = walls[8:124, 188:192] = True
    walls[12:80, 100:104] = True  # between the office and the other room
    walls[78:82, 104:188] = True  # the other room's front ...
    walls[78:82, 130:150] = False  # ... with its door
    frame = np.zeros((H, W), bool)
    frame[79:81, 19:49] = frame[79:81, 69:93] = True
    desk = np.zeros((H, W), bool)
    desk[30:46, 40:72] = True
    floor = np.zeros((H, W), bool)
    floor[14:76, 14:98] = floor[14:76, 106:186] = floor[84:118, 14:186] = True
    return res, Grid(res, (0.0, 0.0), (H, W)), walls, frame, desk, floor


def test_a_front_held_as_a_short_low_frame_parts_the_office_from_its_corridor_for_the_rooms_only():
    """The frame is furniture to the robot (it drives round it, the floor reaches the side walls through the gaps
    at its ends), yet the rooms are cut along it: the office is a room of its own, not part of the corridor. A desk
    and a shelf's foot 1 m before a wall (it would part an alcove off) are no partitions."""
    from panav.maps import segment_free_space

    res, grid, walls, frame, desk, floor = _office_with_a_framed_front()
    shelf = np.zeros(walls.shape, bool)  # in the other room, a shelf's foot 1 m before its back wall: an alcove
    shelf[32:34, 110:150] = True
    low = frame | desk | shelf
    fs = lidar_free_space(floor, walls | low, grid=grid, bands=_bands(walls, low=low, middle=desk))
    assert not fs.walls[frame].any() and not fs.traversable[frame].any()  # furniture, not a wall
    assert fs.partitions[frame].all()
    assert not fs.partitions[desk].any() and not fs.partitions[shelf].any()
    assert fs.traversable[79:81, 13:18].all()  # the gaps at the frame's ends stay open to the robot
    with_frame = segment_free_space(fs.room_space & ~fs.partitions, grid=grid)
    office, corridor = with_frame.labels[20, 20], with_frame.labels[100, 60]
    assert office >= 0 and corridor >= 0 and office != corridor
    assert with_frame.labels[20, 120] not in (office, corridor)
    # without the partitions (the frame counted as floor, as any furniture) the office and the corridor are one
    joined = segment_free_space(fs.room_space, grid=grid)
    assert joined.labels[20, 20] == joined.labels[100, 60]


def _office_with_a_screen():
    """The office and corridor of :func:`_office_with_a_framed_front`, the office's front a screen: 2.5 m of short
    dashes (25 cm, 30 cm apart) from 40 cm off its west wall to a 1 m doorway, then 0.5 m of solid wall. The map holds it as
    returns scattered at every height (a partition or a glass wall seen through: the real FAST-LIO map's partition
    south of its west corridor), none at its foot."""
    res, grid, walls, _, desk, floor = _office_with_a_framed_front()
    walls[78:82, 90:100] = True
    screen = np.zeros(walls.shape, bool)
    for c in range(20, 70, 11):
        screen[79:81, c:c + 5] = True
    return res, grid, walls, screen, desk, floor


def test_a_screen_of_tall_dashes_parts_the_office_from_its_corridor_and_a_row_of_bookcases_does_not():
    """Dashes seen above a person's head in a line longer than a room's door part the rooms (their gaps closed:
    each dash alone is clutter the segmentation would free); the same dashes seen only at a desk's height are
    furniture, and so is a row of bookcases 0.35 m deep, seen as tall, standing 0.4 m off a wall."""
    from panav.maps import segment_free_space

    res, grid, walls, screen, desk, floor = _office_with_a_screen()
    books = np.zeros(walls.shape, bool)  # in the other room: three bookcases 0.8 m wide, 0.4 m apart
    for c in (112, 136, 160):
        books[40:47, c:c + 16] = True
    fs = lidar_free_space(floor, walls | screen | desk | books, grid=grid,
                          bands=_bands(walls, upper_tall_middle=screen | books, middle=desk, low=books))
    assert not fs.walls[screen].any() and not fs.walls[books].any()  # furniture to the robot
    assert fs.partitions[screen].all() and fs.partitions[79:81, 20:69].all()  # the line, its gaps closed
    assert not fs.partitions[books].any() and not fs.partitions[desk].any()
    seg = segment_free_space(fs.room_space & ~fs.partitions, grid=grid, barriers=fs.partitions)
    office, corridor = seg.labels[20, 20], seg.labels[100, 60]
    assert office >= 0 and corridor >= 0 and office != corridor
    assert seg.labels[20, 120] == seg.labels[60, 120]  # the bookcases part nothing
    # the same dashes seen at a desk's height only: no screen, the office and the corridor are one
    low = lidar_free_space(floor, walls | screen | desk, grid=grid, bands=_bands(walls, middle=screen | desk))
    assert not low.partitions[screen].any()
    joined = segment_free_space(low.room_space & ~low.partitions, grid=grid, barriers=low.partitions)
    assert joined.labels[20, 20] == joined.labels[100, 60]
