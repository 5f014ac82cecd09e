"""Own scans: PLY and LAS with a hand-drawn rooms file, or a per-point room label."""
from __future__ import annotations

import laspy
import numpy as np
import pytest
import yaml
from plyfile import PlyData, PlyElement

from panav.errors import DataFormatError, InputError, PanavWarning, UnassignedPointsWarning
from panav.ingest import assign_rooms, load_rooms_file, load_scan, load_scene
from panav.ingest.scan import RoomPolygon, points_in_polygon


def test_ply_with_hand_drawn_rooms_matches_the_truth(small_dataset, small_building):
    scene = load_scene(small_dataset["ply"], rooms=small_dataset["rooms_file"])
    assert scene.unassigned_points == 0  # door strips etc. are within the 0.25 m tolerance
    truth = {r.name: sum(len(o.points) for o in r.objects) for r in small_building.rooms}
    got = {r.name: r.n_points for r in scene.rooms}
    assert set(got) == set(truth)
    # hand-drawn outlines are off by up to 5 cm: nearly every point lands in its true room
    for name in truth:
        assert abs(got[name] - truth[name]) / truth[name] < 0.03


def test_points_in_polygon_even_odd_on_an_l_shape():
    poly = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    pts = np.array([[0.5, 0.5], [1.5, 0.5], [1.5, 1.5], [0.5, 1.5], [3, 3], [-0.1, 0.5]])
    assert points_in_polygon(pts, poly).tolist() == [True, True, False, True, False, False]


def test_tolerance_assigns_near_points_and_counts_the_rest():
    rooms = [RoomPolygon("office_1", "office", np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)),
             RoomPolygon("hallway_1", "hallway", np.array([[2.5, 0], [4, 0], [4, 2], [2.5, 2]], float))]
    xy = np.array([[1, 1], [2.1, 1], [2.4, 1], [3, 1], [5, 1], [1, 2.3]])
    assert assign_rooms(xy, rooms, tolerance_m=0.25).tolist() == [0, 0, 1, 1, -1, -1]
    assert assign_rooms(xy, rooms, tolerance_m=0.0).tolist() == [0, -1, -1, 1, -1, -1]


def _ply(path, xyz, rgb=None, label=None):
    fields = [("x", "f4"), ("y", "f4"), ("z", "f4")]
    if rgb is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    if label is not None:
        fields += [("room_id", "i4")]
    v = np.empty(len(xyz), dtype=fields)
    v["x"], v["y"], v["z"] = xyz.T
    if rgb is not None:
        v["red"], v["green"], v["blue"] = rgb.T
    if label is not None:
        v["room_id"] = label
    PlyData([PlyElement.describe(v, "vertex")], text=True).write(str(path))


def test_per_point_label_is_used_and_unassigned_points_warned(tmp_path):
    xyz = np.array([[0, 0, 0], [1, 1, 1], [5, 5, 0], [9, 9, 9]], np.float32)
    _ply(tmp_path / "s.ply", xyz, np.full((4, 3), 9, np.uint8), np.array([0, 0, 1, -1]))
    rooms = tmp_path / "rooms.yaml"
    rooms.write_text(yaml.safe_dump({"rooms": [{"name": "office_1", "polygon": [[0, 0], [1, 0], [1, 1]]},
                                               {"name": "WC_1", "type": "WC", "polygon": [[5, 5], [6, 5], [6, 6]]}]}))
    with pytest.warns(UnassignedPointsWarning, match="1 of 4 points"):
        scene = load_scan(tmp_path / "s.ply", rooms=rooms)
    assert [(r.name, r.type, r.n_points) for r in scene.rooms] == [("office_1", "office", 2), ("WC_1", "WC", 1)]
    assert scene.unassigned_points == 1


def test_las_with_16_bit_colours(tmp_path):
    hdr = laspy.LasHeader(point_format=3, version="1.2")
    hdr.scales = [0.001] * 3
    las = laspy.LasData(hdr)
    las.x = np.array([0.5, 1.5, 0.5])
    las.y = np.array([0.5, 0.5, 1.5])
    las.z = np.array([0.0, 0.0, 2.0])
    las.red = las.green = las.blue = np.array([65535, 0, 32896], np.uint16)
    las.write(str(tmp_path / "s.las"))
    rooms = [RoomPolygon("office_1", "office", np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float))]
    scene = load_scan(tmp_path / "s.las", rooms=rooms)
    r = scene.rooms[0]
    assert r.n_points == 3 and r.colors[:, 0].tolist() == [255, 0, 128]
    np.testing.assert_allclose(r.points[:, 2], [0, 0, 2])


def test_a_georeferenced_las_is_shifted_to_a_local_origin_with_its_millimetres(tmp_path):
    """UTM coordinates (500 km E, 5000 km N): the points come back near zero, exact to 1 mm once the recorded
    shift is added; the rooms file's polygons, in the scan's UTM frame, still select the right points."""
    hdr = laspy.LasHeader(point_format=3, version="1.2")
    hdr.scales = [0.001] * 3
    hdr.offsets = [500000.0, 5000000.0, 0.0]
    las = laspy.LasData(hdr)
    x = 500123.456 + np.array([0.0, 1.001, 0.002, 3.5])
    y = 5000456.789 + np.array([0.0, 0.003, 1.004, 3.5])
    las.x, las.y, las.z = x, y, np.array([0.0, 0.0, 2.0, 0.0])
    las.write(str(tmp_path / "utm.las"))
    box = np.array([[-1, -1], [2, -1], [2, 2], [-1, 2]], float) + [500123.456, 5000456.789]
    scene = load_scan(tmp_path / "utm.las", rooms=[RoomPolygon("office_1", "office", box)])
    off = np.array(scene.offset_m)
    assert off[0] == 500100.0 and off[1] == 5000500.0 and off[2] == 0.0
    r = scene.rooms[0]
    assert r.n_points == 3 and scene.unassigned_points == 1  # the fourth point lies outside the polygon
    assert np.abs(r.points[:, :2]).max() < 100
    np.testing.assert_allclose(r.points[:, 0].astype(np.float64) + off[0], x[:3], atol=1e-3)
    np.testing.assert_allclose(r.points[:, 1].astype(np.float64) + off[1], y[:3], atol=1e-3)


def test_rooms_files_round_trip_and_retyping_keeps_the_rest(tmp_path):
    from panav.errors import DataFormatError
    from panav.ingest.scan import format_rooms_file, retype_rooms_file

    rooms = [RoomPolygon("room_1", "room", np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)),
             RoomPolygon("hallway_1", "hallway", np.array([[2, 0], [9, 0], [9, 2], [2, 2]], float))]
    text = format_rooms_file(rooms, header="made by a test\nsecond line", comments={"room_1": "found by area"})
    assert text.startswith("# made by a test\n# second line\nrooms:\n")
    p = tmp_path / "rooms.yaml"
    p.write_text(text.replace("- name: hallway_1", "# the long corridor\n- name: hallway_1"))
    back = load_rooms_file(p)
    assert [(r.name, r.type) for r in back] == [("room_1", "room"), ("hallway_1", "hallway")]
    np.testing.assert_allclose(back[0].polygon, rooms[0].polygon)
    new = retype_rooms_file(p.read_text(), {"room_1": ("office", "two desks\nby test-vlm")})
    p.write_text(new)
    assert [(r.name, r.type) for r in load_rooms_file(p)] == [("room_1", "office"), ("hallway_1", "hallway")]
    assert "# the long corridor" in new and "  # panav label: two desks\n  # panav label: by test-vlm\n  type: office" in new
    again = retype_rooms_file(new, {"room_1": ("WC", "tiles")})
    assert again.count("panav label") == 1 and "type: WC" in again
    with pytest.raises(DataFormatError, match="room_9"):
        retype_rooms_file(new, {"room_9": ("WC", "")})


def test_bad_scan_inputs(tmp_path):
    _ply(tmp_path / "s.ply", np.zeros((3, 3), np.float32))
    with pytest.raises(InputError, match="--rooms"):
        load_scan(tmp_path / "s.ply")
    (tmp_path / "bad.ply").write_bytes(b"not a ply")
    with pytest.raises(DataFormatError):
        load_scan(tmp_path / "bad.ply", rooms=[])
    (tmp_path / "r.yaml").write_text("rooms: [{name: a, polygon: [[0, 0], [1]]}]")
    with pytest.raises(DataFormatError, match="polygon"):
        load_rooms_file(tmp_path / "r.yaml")
    (tmp_path / "r2.yaml").write_text("rooms: [{name: a, polygon: [[0,0],[1,0],[1,1]]}, {name: a, polygon: [[0,0],[1,0],[1,1]]}]")
    with pytest.raises(DataFormatError, match="twice"):
        load_rooms_file(tmp_path / "r2.yaml")
    (tmp_path / "r3.yaml").write_text("rooms: [unclosed")
    with pytest.raises(DataFormatError, match="not valid"):
        load_rooms_file(tmp_path / "r3.yaml")
    (tmp_path / "x.xyz").write_text("")
    with pytest.raises(InputError, match="unknown"):
        load_scene(tmp_path / "x.xyz")


def test_a_semantic_class_field_never_replaces_the_rooms_files_polygons(tmp_path):
    """A per-point field of another meaning (classes of a segmentation network) is left out, and said so."""
    xyz = np.array([[0.2, 0.1, 0], [0.8, 0.3, 1], [5.5, 5.2, 0], [5.8, 5.5, 0]], np.float32)
    fields = [("x", "f4"), ("y", "f4"), ("z", "f4"), ("label", "i4")]
    v = np.empty(4, dtype=fields)
    v["x"], v["y"], v["z"] = xyz.T
    v["label"] = [2, 1, 2, 0]  # floor, wall, floor, chair
    PlyData([PlyElement.describe(v, "vertex")], text=True).write(str(tmp_path / "s.ply"))
    rooms = tmp_path / "rooms.yaml"
    rooms.write_text(yaml.safe_dump({"rooms": [{"name": "office_1", "polygon": [[0, 0], [1, 0], [1, 1]]},
                                               {"name": "WC_1", "type": "WC", "polygon": [[5, 5], [6, 5], [6, 6]]}]}))
    scene = load_scan(tmp_path / "s.ply", rooms=rooms)
    assert [(r.name, r.n_points) for r in scene.rooms] == [("office_1", 2), ("WC_1", 2)]
    with pytest.warns(PanavWarning, match="'label'"):
        asked = load_scan(tmp_path / "s.ply", room_field="label")  # asked for: used, and said so
    assert len(asked.rooms) == 3
    with pytest.raises(InputError, match="no per-point room field") as e:
        load_scan(tmp_path / "s.ply")
    assert "--room-field" in e.value.hint and "label" in e.value.hint
    with pytest.raises(InputError, match="no per-point integer field 'room'"):
        load_scan(tmp_path / "s.ply", room_field="room")


def test_the_crs_a_las_header_declares_is_read(tmp_path):
    from laspy.vlrs.known import GeoKeyDirectoryVlr, GeoKeyEntryStruct, WktCoordinateSystemVlr

    from panav.ingest.scan import las_crs

    def las_with(vlr):
        hdr = laspy.LasHeader(point_format=3, version="1.4")
        if vlr is not None:
            hdr.vlrs.append(vlr)
        las = laspy.LasData(hdr)
        las.x, las.y, las.z = np.array([1.0]), np.array([2.0]), np.array([0.0])
        las.write(str(tmp_path / "s.las"))
        return laspy.read(str(tmp_path / "s.las"))

    keys = GeoKeyDirectoryVlr()
    entries = []
    for key_id, value in ((1024, 1), (3072, 32633)):
        e = GeoKeyEntryStruct()
        e.id, e.tiff_tag_location, e.count, e.value_offset = key_id, 0, 1, value
        entries.append(e)
    keys.geo_keys = entries
    keys.geo_keys_header.number_of_keys = len(entries)
    assert las_crs(las_with(keys)) == "EPSG:32633"
    wkt = WktCoordinateSystemVlr('PROJCS["ETRS89 / UTM zone 32N",GEOGCS["ETRS89",AUTHORITY["EPSG","4258"]],'
                                 'AUTHORITY["EPSG","25832"]]')
    assert las_crs(las_with(wkt)) == "EPSG:25832"
    assert las_crs(las_with(None)) is None
