"""Metric maps: top view, traversability, room map and room centres."""
from __future__ import annotations

import numpy as np
import pytest

from panav.errors import EmptyDataError, InputError
from panav.ingest import CLASS_INDEX, Room, Scene
from panav.maps import NO_ROOM, build_maps, estimate_floor_z


def _room(name, pts, cols=None, labels=None):
    pts = np.asarray(pts, np.float32)
    cols = np.asarray(cols if cols is not None else np.full((len(pts), 3), 100), np.uint8)
    return Room(name, name.split("_")[0], pts, cols, None if labels is None else np.asarray(labels, np.int8))


def _cell(maps, x, y):
    r, c = maps.grid.world_to_cell(x, y)
    return int(r), int(c)


def test_top_view_keeps_the_highest_point_below_the_ceiling_cut():
    floor = [[x, y, 0.0] for x in np.arange(0, 1, 0.01) for y in np.arange(0, 1, 0.01)]
    pts = floor + [[0.505, 0.505, 0.5], [0.505, 0.505, 1.0], [0.505, 0.505, 2.5]]
    cols = [[100, 100, 100]] * len(floor) + [[255, 0, 0], [0, 255, 0], [0, 0, 255]]
    labels = [CLASS_INDEX["floor"]] * len(floor) + [CLASS_INDEX["clutter"]] * 3
    m = build_maps(Scene("t", (_room("office_1", pts, cols, labels),)), resolution=0.05, close_holes_m=0)
    r, c = _cell(m, 0.505, 0.505)
    assert m.top_view[r, c].tolist() == [0, 255, 0]  # the 2.5 m point is above the 1.5 m cut
    assert m.height[r, c] == pytest.approx(1.0)
    assert np.isnan(m.height[0, 0]) and m.top_view[0, 0].tolist() == [0, 0, 0]  # margin: unobserved
    assert m.floor_z == pytest.approx(0.0)


def test_traversable_needs_floor_and_no_structure_in_the_band():
    xs = np.arange(0, 2, 0.02)
    floor = [[x, y, 1.0] for x in xs for y in xs]
    wall = [[1.0, y, 1.0 + z] for y in xs for z in np.arange(0, 2.5, 0.05)]  # a wall at x = 1 m
    table = [[x, y, 1.75] for x in np.arange(0.2, 0.6, 0.02) for y in np.arange(0.2, 0.6, 0.02)]
    m = build_maps(Scene("t", (_room("office_1", floor + wall + table),)), resolution=0.05)
    assert m.floor_z == pytest.approx(1.0, abs=0.01)  # from the z histogram (no classes)
    assert m.traversable[_cell(m, 0.5, 1.5)] and m.traversable[_cell(m, 1.5, 1.5)]
    assert not m.traversable[_cell(m, 1.0, 1.5)]
    assert m.traversable[_cell(m, 0.4, 0.4)]  # a table (0.75 m) is not an obstacle by default
    m2 = build_maps(Scene("t", (_room("office_1", floor + wall + table),)), resolution=0.05,
                    furniture_band_m=(0.1, 1.2))
    assert not m2.traversable[_cell(m2, 0.4, 0.4)]
    assert not m.traversable[0, 0]  # unobserved is not free


def test_room_vote_majority_and_tie_to_lower_id():
    a = _room("office_1", [[0.01, 0.01, 0.0]] * 3 + [[0.51, 0.51, 0.0]])
    b = _room("office_2", [[0.01, 0.01, 0.0]] * 2 + [[0.51, 0.51, 0.0]])
    m = build_maps(Scene("t", (a, b)), resolution=0.1, close_holes_m=0, floor_z=0.0)
    assert m.room_id[_cell(m, 0.01, 0.01)] == 0
    assert m.room_id[_cell(m, 0.51, 0.51)] == 0  # 1 : 1, the lower id wins
    m_rev = build_maps(Scene("t", (b, a)), resolution=0.1, close_holes_m=0, floor_z=0.0)
    assert m_rev.rooms[m_rev.room_id[_cell(m_rev, 0.01, 0.01)]].name == "office_1"


def test_synthetic_building_maps_match_the_truth(small_maps, small_dataset):
    m, truth = small_maps, small_dataset["truth_data"]
    assert m.grid.resolution == 0.02
    assert m.floor_z == pytest.approx(truth["floor_z"], abs=0.01)
    ids = {r.name: r.id for r in m.rooms}
    for tr in truth["rooms"]:
        fp = np.asarray(tr["footprint_m"])
        cx, cy = fp.mean(axis=0)
        assert m.room_id[_cell(m, cx, cy)] == ids[tr["name"]], tr["name"]
        info = m.room(tr["name"])
        r, c = info.center_cell
        assert info.center_free and m.traversable[r, c] and m.room_id[r, c] == info.id
        (x0, y0), (x1, y1) = fp.min(0), fp.max(0)
        assert x0 - 0.05 <= info.center_m[0] <= x1 + 0.05 and y0 - 0.05 <= info.center_m[1] <= y1 + 0.05
    for d in truth["doors"]:  # the opening in the wall is traversable
        assert m.traversable[_cell(m, *d["center_m"])], d
    # the middle of the wall between two rooms of a block is not
    lower = [r for r in truth["rooms"] if r["type"] != "hallway"]
    for tr in lower:
        fp = np.asarray(tr["footprint_m"])
        (x0, y0), (x1, y1) = fp.min(0), fp.max(0)
        for x, y in [(x0 - 0.1, (y0 + y1) / 2), (x1 + 0.1, (y0 + y1) / 2)]:
            if any(np.hypot(x - d["center_m"][0], y - d["center_m"][1]) < 0.6 for d in truth["doors"]):
                continue
            assert not m.traversable[_cell(m, x, y)]
            assert m.room_id[_cell(m, x, y)] == NO_ROOM
    assert m.top_view.dtype == np.uint8 and m.room_id.dtype == np.int32 and m.height.dtype == np.float32


def test_floor_from_floor_class_points(small_dataset):
    from panav.ingest import load_scene

    scene = load_scene(small_dataset["s3dis"])
    assert estimate_floor_z(scene) == pytest.approx(small_dataset["truth_data"]["floor_z"], abs=0.005)


def test_bad_parameters_and_empty_scene():
    room = _room("office_1", [[0, 0, 0], [1, 1, 0]])
    with pytest.raises(InputError, match="resolution"):
        build_maps(Scene("t", (room,)), resolution=0)
    with pytest.raises(InputError, match="band"):
        build_maps(Scene("t", (room,)), obstacle_band_m=(2.0, 1.0))
    with pytest.raises(EmptyDataError):
        build_maps(Scene("t", ()))


def test_a_point_kilometres_away_does_not_size_the_grid(small_building):
    import warnings

    from panav.ingest import Room, Scene
    from panav.maps.metric import OutliersWarning

    sc = small_building.scene()
    r0 = sc.rooms[0]
    far = np.array([[3000.0, 5.0, r0.points[0, 2]]], np.float32)
    rooms = (Room(r0.name, r0.type, np.vstack([r0.points, far]), np.vstack([r0.colors, [[0, 0, 0]]]).astype(np.uint8),
                  np.append(r0.labels, r0.labels[0])),) + sc.rooms[1:]
    plain = build_maps(sc)
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        m = build_maps(Scene(sc.name, rooms))
    w = [str(x.message) for x in got if issubclass(x.category, OutliersWarning)]
    assert w and "1 point(s)" in w[0] and "x=3000.0" in w[0]
    assert m.grid.shape == plain.grid.shape and m.grid.origin_m == plain.grid.origin_m
    np.testing.assert_array_equal(m.room_id, plain.room_id)
    np.testing.assert_array_equal(m.traversable, plain.traversable)


def test_a_grid_that_would_not_fit_in_memory_is_refused_naming_a_resolution(small_building, monkeypatch):
    monkeypatch.setattr("panav._limits.memory_left", lambda: (50_000_000, "free on this machine"))  # 50 MB
    with pytest.raises(InputError, match="GB") as e:
        build_maps(small_building.scene(), resolution=0.005)
    hint = e.value.hint
    assert "--resolution" in hint
    fit = float(hint.split("--resolution ")[1].split()[0])
    assert fit > 0.005
    build_maps(small_building.scene(), resolution=fit)  # and that resolution does fit
