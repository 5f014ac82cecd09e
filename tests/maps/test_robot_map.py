"""The robot's own 2-D map (map_server YAML + PGM/PNG) as an input, kept cell for cell."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from panav.errors import DataFormatError, InputError
from panav.ingest.gridmap import decode_map_image, load_map


def test_decoding_follows_map_server():
    img = np.array([[254, 0, 205, 128, 255]], np.uint8)
    np.testing.assert_array_equal(decode_map_image(img), [[0, 100, -1, -1, 0]])
    np.testing.assert_array_equal(decode_map_image(img, negate=1), [[100, 0, 100, -1, 100]])  # 205: p = 0.80
    scale = decode_map_image(img, mode="scale", occupied_thresh=0.65, free_thresh=0.196)
    assert scale[0, 0] == 0 and scale[0, 1] == 100 and 1 <= scale[0, 3] <= 99 and scale[0, 2] >= 0
    np.testing.assert_array_equal(decode_map_image(np.array([[0, 100, 101, 255]], np.uint8), mode="raw"),
                                  [[0, 100, -1, -1]])
    # an alpha channel is averaged in as a fourth channel in trinary (opaque as white) and makes scale unknown
    la = np.array([[[255, 255], [0, 255], [255, 0]]], np.uint8)
    np.testing.assert_array_equal(decode_map_image(la), [[0, 100, -1]])
    np.testing.assert_array_equal(decode_map_image(la, mode="scale")[0, 2], -1)
    rgb = np.array([[[255, 255, 255], [0, 0, 0], [205, 205, 205]]], np.uint8)
    np.testing.assert_array_equal(decode_map_image(rgb), [[0, 100, -1]])


def test_an_opaque_alpha_that_turns_grey_into_floor_is_warned_of(tmp_path):
    """ipa's test maps are grey + opaque alpha: map_server averages the alpha in (trinary), so their grey unknown
    (205) reads as free. panav reads them as map_server does, and says so; the same map without alpha does not."""
    import warnings

    from panav.ingest.gridmap import MapAlphaWarning

    grey = np.full((40, 60), 205, np.uint8)
    grey[10:30, 10:50] = 254
    grey[10, 10:50] = 0
    for name, img in (("la", np.stack([grey, np.full_like(grey, 255)], -1)), ("l", grey)):
        Image.fromarray(img).save(tmp_path / f"{name}.png")
        (tmp_path / f"{name}.yaml").write_text(f"image: {name}.png\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.warns(MapAlphaWarning, match="alpha channel.*unknown to free.*without alpha"):
        la = load_map(tmp_path / "la.yaml")
    assert la.free[0, 0] and la.occupied[10, 20]  # as map_server reads it
    with warnings.catch_warnings():
        warnings.simplefilter("error", MapAlphaWarning)
        plain = load_map(tmp_path / "l.yaml")
    assert plain.unknown[0, 0] and plain.free[20, 20] and plain.occupied[10, 20]


@pytest.fixture(scope="module")
def robot_map(small_mapdir, tmp_path_factory):
    """A map_server map the robot has: the small building's Nav2 export (map.yaml + map.pgm), in its own folder."""
    from panav.export import export_nav2
    from panav.maps import load_bundle

    out = tmp_path_factory.mktemp("robot") / "nav2"
    export_nav2(load_bundle(small_mapdir), out)
    return out / "map.yaml"


def _cells(yaml_path):
    gm = load_map(yaml_path)
    return gm, np.where(gm.free, 0, np.where(gm.occupied, 100, -1))


def test_a_robot_map_goes_build_plan_export_in_its_own_grid(robot_map, tmp_path, cli):
    code, out, err = cli("build", robot_map, "-o", tmp_path / "MAP")
    assert code == 0, err
    assert "cell for cell" in out
    scene = json.loads((tmp_path / "MAP" / "scene.json").read_text())
    gm, cells_in = _cells(robot_map)
    assert scene["grid"]["shape"] == list(gm.values.shape)
    assert scene["grid"]["resolution"] == gm.resolution
    assert scene["grid"]["origin_m"] == [gm.origin[0], gm.origin[1]]
    assert scene["input_map"]["mode"] == "trinary"
    rooms = [r for r in scene["rooms"] if r["type"] != "hallway"]
    halls = [r for r in scene["rooms"] if r["type"] == "hallway"]
    assert len(rooms) >= 5 and halls and scene["edges"]
    assert all(r["type"] in ("room", "storage") for r in rooms)  # 'room' stays occupied until labelled
    a, b = rooms[0]["name"], rooms[-1]["name"]
    code, out, err = cli("plan", tmp_path / "MAP", "--start", a, "--goal", b, "--selector", "privacy-path",
                         "-o", tmp_path / "PLAN")
    assert code == 0, err
    code, out, err = cli("export", "nav2", tmp_path / "MAP", "--plan", tmp_path / "PLAN" / "plan.json",
                         "-o", tmp_path / "NAV2")
    assert code == 0, err
    gm_out, cells_out = _cells(tmp_path / "NAV2" / "map.yaml")
    np.testing.assert_array_equal(cells_out, cells_in)  # free, occupied, unknown: cell for cell
    assert gm_out.origin == gm.origin and gm_out.resolution == gm.resolution
    wp = json.loads((tmp_path / "NAV2" / "waypoints.json").read_text())["poses"]
    x0, x1 = gm.origin[0], gm.origin[0] + gm.values.shape[1] * gm.resolution
    y0, y1 = gm.origin[1], gm.origin[1] + gm.values.shape[0] * gm.resolution
    assert wp and all(x0 <= p["position"]["x"] <= x1 and y0 <= p["position"]["y"] <= y1 for p in wp)


def test_a_robot_map_with_rooms_given_as_polygons(robot_map, small_dataset, tmp_path):
    from panav.ingest import load_rooms_file
    from panav.pipeline import BuildOptions, build_bundle

    rooms_file = small_dataset["rooms_file"]
    built = build_bundle(robot_map, BuildOptions(rooms=rooms_file))
    names = {r.name for r in built.bundle.rooms}
    assert names == {p.name for p in load_rooms_file(rooms_file)}
    assert built.found is None and built.files["rooms.yaml"]


def test_a_yawed_robot_map_is_written_back_with_its_yaw(robot_map, tmp_path):
    import shutil

    from panav.export import export_nav2
    from panav.maps import load_bundle
    from panav.maps.occupancy import MapYawWarning
    from panav.pipeline import build_bundle, write_bundle

    folder = tmp_path / "yawed"
    folder.mkdir()
    shutil.copy(robot_map.parent / "map.pgm", folder / "map.pgm")
    gm = load_map(robot_map)
    yaw = 0.3
    (folder / "map.yaml").write_text(f"image: map.pgm\nresolution: {gm.resolution}\norigin: [{gm.origin[0]}, "
                                     f"{gm.origin[1]}, {yaw}]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with pytest.warns(MapYawWarning):
        built = build_bundle(folder / "map.yaml")
    write_bundle(built, tmp_path / "M")
    export_nav2(load_bundle(tmp_path / "M"), tmp_path / "N")
    out = load_map(tmp_path / "N" / "map.yaml")
    assert out.origin[2] == pytest.approx(yaw)
    np.testing.assert_array_equal(out.values, gm.values)
    # rooms.geojson is in the map frame: a room centre turned by the yaw about the origin
    room = built.bundle.rooms[0]
    geo = json.loads((tmp_path / "N" / "rooms.geojson").read_text())
    ring = np.array(next(f for f in geo["features"] if f["properties"].get("name") == room.name)
                    ["geometry"]["coordinates"][0])
    c, s = math.cos(yaw), math.sin(yaw)
    ox, oy = gm.origin[:2]
    x, y = room.center_m
    turned = np.array([ox + c * (x - ox) - s * (y - oy), oy + s * (x - ox) + c * (y - oy)])
    lo, hi = ring.min(axis=0), ring.max(axis=0)
    assert np.all(turned >= lo - 0.5) and np.all(turned <= hi + 0.5)


@pytest.mark.parametrize("text, error, match", [
    ("resolution: 0.05\norigin: [0, 0, 0]\n", DataFormatError, "no 'image'"),
    ("image: nothere.pgm\nresolution: 0.05\n", InputError, "does not exist"),
    ("image: m.pgm\nresolution: 0.05\nmode: fancy\n", DataFormatError, "unknown mode"),
    ("image: m.pgm\nresolution: 0.05\nfree_thresh: 0.8\noccupied_thresh: 0.6\n", DataFormatError, "below"),
    ("image: m.pgm\nresolution: -1\n", DataFormatError, "out of range"),
    ("image: m.pgm\nresolution: 0.05\norigin: [a, b]\n", DataFormatError, "origin"),
])
def test_a_malformed_map_yaml_is_one_clear_error(text, error, match, tmp_path):
    Image.fromarray(np.full((4, 4), 254, np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "map.yaml").write_text(text)
    with pytest.raises(error, match=match):
        load_map(tmp_path / "map.yaml")


def test_the_cli_says_a_missing_map_image_in_one_line(tmp_path, cli):
    (tmp_path / "map.yaml").write_text("image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    code, out, err = cli("build", tmp_path / "map.yaml", "-o", tmp_path / "M")
    assert code == 2
    assert "gone.pgm does not exist" in err and "Traceback" not in err and err.count("\n") <= 2


def _cubicles_map(path):
    """A robot's map of two rows of open cubicles (3 m x 2.4 m, a 0.9 m stub on one side of a 2.1 m mouth) facing
    each other across a 1.6 m corridor, with a shelf out from one cubicle's wall; 5 cm cells."""
    res, n = 0.05, 5
    wall = 4  # [cells] 0.2 m
    W = n * 60 + wall
    H = 48 + 32 + 48 + 2 * wall
    img = np.full((H + 20, W + 20), 205, np.uint8)
    y0, x0 = 10, 10
    img[y0:y0 + H, x0:x0 + W] = 254
    img[y0:y0 + wall, x0:x0 + W] = img[y0 + H - wall:y0 + H, x0:x0 + W] = 0  # outer walls
    img[y0:y0 + H, x0:x0 + wall] = img[y0:y0 + H, x0 + W - wall:x0 + W] = 0
    top, bottom = y0 + wall + 48, y0 + H - wall - 48  # the corridor between the rows
    for i in range(n + 1):  # partitions from the outer wall to the corridor
        c = x0 + i * 60
        img[y0:top, c:c + wall] = 0
        img[bottom:y0 + H, c:c + wall] = 0
    for i in range(n):  # the front stubs, 0.9 m, at the corridor's edge
        c = x0 + i * 60
        img[top - wall:top, c:c + 18] = 0
        img[bottom:bottom + wall, c + 42:c + 60] = 0
    img[top - 26:top - 21, x0 + 64:x0 + 76] = 0  # a shelf 0.6 m out from a partition, half-way in: no room behind
    Image.fromarray(img).save(path.with_suffix(".pgm"))
    path.write_text(f"image: {path.with_suffix('.pgm').name}\nresolution: {res}\norigin: [0, 0, 0]\n")
    return path


def _segmented(yaml):
    """The map's ``--rooms auto`` maps with the wall-tip cuts (the default for map input) and without them."""
    import warnings

    from panav.maps.occupancy import maps_from_grid_map

    gm = load_map(yaml)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return maps_from_grid_map(gm), maps_from_grid_map(gm, segment_options={"wall_gaps": False})


def test_cubicles_open_to_a_corridor_are_rooms_of_their_own(tmp_path):
    """A 2-D map shows no lintel: a cubicle's 2.1 m mouth is wider than any door, and two cubicles facing each
    other across the corridor used to make one corridor segment with it. The cut from the stub's tip closes each."""
    made, before = _segmented(_cubicles_map(tmp_path / "cubicles.yaml"))
    regions = made.segmentation.regions
    rooms = [r for r in regions if r.type != "hallway"]
    assert len(rooms) == 10 and all(5.6 < r.area_m2 < 8.0 for r in rooms)  # each cubicle (6.7 m2 inside), the shelf's too, whole
    assert [r.type for r in regions].count("hallway") >= 1
    assert sum(r.type == "hallway" for r in regions) + len(rooms) == len(regions)
    halls = [r for r in regions if r.type == "hallway"]
    assert sum(r.area_m2 for r in halls) < 16.0 * 1.6 * 1.3  # the corridor, no cubicle in it
    assert len([r for r in before.segmentation.regions if r.type != "hallway"]) < 10  # what it was
    doors = [p for p in made.segmentation.passages if p.kind == "door"]
    assert len(doors) >= 10 and all(p.width_m > 1.3 for p in doors if p.width_m)  # the mouths, wider than doors


def _open_fronts_map(path):
    """A robot's map (5 cm cells) of a 20 x 8 m floor: a 2.5 m corridor along the south; north of it an alcove
    between two walls that both stop at the corridor (2.2 m front), a room whose front is the 3.3 m gap between a
    wall stopping 0.5 m short of the corridor and a wall along it, and an office with a 0.9 m door, an open door
    leaf (one cell thick) and a round blob of clutter near its north wall."""
    res = 0.05

    def c(m):  # [m] -> cells
        return int(round(m / res))

    H, W, t = c(8.0), c(20.0), c(0.2)
    y0, x0 = 10, 10
    img = np.full((H + 20, W + 20), 205, np.uint8)

    def row(y):  # [m] north of the south wall's inside -> image row
        return y0 + H - t - c(y)

    img[y0:y0 + H, x0:x0 + W] = 254
    img[y0:y0 + t, x0:x0 + W] = img[y0 + H - t:y0 + H, x0:x0 + W] = 0
    img[y0:y0 + H, x0:x0 + t] = img[y0:y0 + H, x0 + W - t:x0 + W] = 0
    img[y0:row(2.5), x0 + c(2.0):x0 + c(2.0) + t] = 0  # the alcove's walls, both stopping at the corridor
    img[y0:row(3.0), x0 + c(4.2):x0 + c(4.2) + t] = 0  # ... the second one 0.5 m short of it
    img[row(2.5):row(2.5) + t, x0 + c(7.5):x0 + c(10.0) + t] = 0  # the open room's wall along the corridor
    img[y0:row(2.5) + t, x0 + c(10.0):x0 + c(10.0) + t] = 0  # the office's west wall
    img[row(2.5):row(2.5) + t, x0 + c(10.0):x0 + W] = 0  # the office's south wall ...
    img[row(2.5):row(2.5) + t, x0 + c(14.0):x0 + c(14.9)] = 254  # ... with its door
    img[row(2.5) - c(0.9):row(2.5), x0 + c(14.9):x0 + c(14.9) + 1] = 0  # the open door leaf
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    img[(yy - row(4.6)) ** 2 + (xx - (x0 + c(15.3))) ** 2 <= c(0.3) ** 2] = 0  # clutter, 0.9 m off the north wall
    Image.fromarray(img).save(path.with_suffix(".pgm"))
    path.write_text(f"image: {path.with_suffix('.pgm').name}\nresolution: {res}\norigin: [0, 0, 0]\n")
    return path


def test_open_fronts_between_wall_tips_are_closed_and_an_office_stays_whole(tmp_path):
    """An alcove's front between two wall ends, and a room open through the offset gap between the tips of two
    walls, are rooms of their own (no lintel on a 2-D map says so; the cut between the tips does); the office's door
    leaf and clutter cut nothing; the corridor's segments name the one corridor they are."""
    from panav.maps.segment import segmentation_dict

    made, before = _segmented(_open_fronts_map(tmp_path / "fronts.yaml"))
    regions = made.segmentation.regions

    def at(x, y, seg=made.segmentation):  # the region at (x, y) [m] north of the floor's south-west inside corner
        r, c = seg.grid.world_to_cell(0.7 + x, 0.7 + y)
        return int(seg.labels[int(r), int(c)])

    alcove, open_room, office, corridor = at(3.1, 5.0), at(7.0, 5.0), at(15.0, 5.5), at(5.0, 1.2)
    assert len({alcove, open_room, office, corridor}) == 4 and min(alcove, open_room, office, corridor) >= 0
    assert regions[alcove].type == regions[open_room].type == regions[office].type == "room"
    assert 9.0 < regions[alcove].area_m2 < 12.5  # 2.0 x 5.3 m, not a piece of the corridor
    assert 26.0 < regions[open_room].area_m2 < 33.0  # 5.6 x 5.3 m, whole, no strip of the corridor in it
    assert 45.0 < regions[office].area_m2 < 56.0  # 9.8 x 5.3 m: the leaf and the blob split nothing
    assert regions[corridor].type == "hallway"
    halls = [r for r in regions if r.type == "hallway"]
    assert len(halls) >= 2 and {r.corridor for r in halls} == {"corridor_1"}  # the segments of one 20 m corridor
    assert all(r.corridor == "" for r in regions if r.type != "hallway")
    assert [r.get("corridor") for r in segmentation_dict(made.segmentation)["regions"]] == [r.corridor or None
                                                                                            for r in regions]
    old = before.segmentation  # what it was: both open fronts onto the corridor
    assert at(3.1, 5.0, old) == at(5.0, 1.2, old) and at(7.0, 5.0, old) == at(5.0, 1.2, old)


def _variant(robot_map, folder, *, image=None, yaml_extra: dict | None = None):
    """A copy of the robot map in ``folder``: its image replaced by ``image`` (uint8 (H, W)), YAML keys changed."""
    import yaml as pyyaml

    folder.mkdir()
    d = pyyaml.safe_load(robot_map.read_text())
    img = np.asarray(Image.open(robot_map.parent / d["image"])) if image is None else image
    Image.fromarray(img).save(folder / "map.pgm", format="PPM")
    d.update(image="map.pgm", **(yaml_extra or {}))
    (folder / "map.yaml").write_text(pyyaml.safe_dump(d))
    return folder / "map.yaml"


def test_map_savers_legacy_threshold_builds_as_the_fixed_one(robot_map, tmp_path):
    """Nav2 Humble's map_saver wrote free_thresh 0.25 beside unknown cells of 205, which map_server reads as free:
    panav reads 205 as unknown, warns, and builds what the same map saved with 0.196 builds."""
    import warnings

    from panav.ingest.gridmap import MapSaverWarning
    from panav.pipeline import BuildOptions, build_bundle

    legacy = _variant(robot_map, tmp_path / "humble", yaml_extra={"free_thresh": 0.25})
    fixed = _variant(robot_map, tmp_path / "jazzy", yaml_extra={"free_thresh": 0.196})
    with pytest.warns(MapSaverWarning, match="free_thresh: 0.196"):
        a = build_bundle(legacy, BuildOptions(rooms="auto"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", MapSaverWarning)
        b = build_bundle(fixed, BuildOptions(rooms="auto"))
    np.testing.assert_array_equal(a.bundle.maps.traversable, b.bundle.maps.traversable)
    np.testing.assert_array_equal(a.bundle.maps.room_id, b.bundle.maps.room_id)
    strict = load_map(legacy, strict=True)  # --strict-map: as map_server reads it, 205 free
    with pytest.warns(MapSaverWarning):
        read = load_map(legacy)
    assert strict.free.sum() > read.free.sum() and strict.unknown.sum() < read.unknown.sum()


def test_speckle_of_unknown_cells_blocks_no_corridor(robot_map, tmp_path, cli):
    """1 % of the free cells left unknown as single pixels (a slam_toolbox map): every room pair still plans with
    the default robot radius."""
    import itertools

    gm = load_map(robot_map)
    img = np.asarray(Image.open(gm.image_path)).copy()
    rng = np.random.default_rng(0)
    free = np.flatnonzero(gm.free.ravel())
    pick = rng.choice(free, int(0.01 * len(free)), replace=False)
    img.ravel()[pick] = 205
    speckled = _variant(robot_map, tmp_path / "speckled", image=img)
    m = tmp_path / "m"
    code, _, err = cli("-q", "build", speckled, "-o", m)
    assert code == 0, err
    rooms = [r["name"] for r in json.loads((m / "scene.json").read_text())["rooms"] if r["type"] != "hallway"]
    for k, (a, b) in enumerate(itertools.combinations(sorted(rooms), 2)):
        code, _, err = cli("-q", "routes", m, "--start", a, "--goal", b)
        assert code == 0, (a, b, err)
    for a, b in list(itertools.combinations(sorted(rooms), 2))[:3]:
        code, _, err = cli("-q", "plan", m, "--start", a, "--goal", b, "-o", tmp_path / f"p_{a}_{b}")
        assert code == 0, (a, b, err)


def test_a_floor_of_rooms_with_no_corridor_is_warned_of(tmp_path):
    """Rooms in a row opening into each other (or corridors cut into rooms: a sparse lidar map's dashed walls): no
    region is a hallway, so no route can run through one; the build says so instead of ending in silence."""
    from panav.pipeline import build_bundle
    from panav.pipeline.build import NoCorridorWarning

    res, wall, side = 0.05, 4, 80  # 5 cm cells, 0.2 m walls, 4 m rooms
    n = 4
    W, H = n * side + wall, side + 2 * wall
    img = np.full((H + 20, W + 20), 205, np.uint8)
    y0, x0 = 10, 10
    img[y0:y0 + H, x0:x0 + W] = 254
    img[y0:y0 + wall, x0:x0 + W] = img[y0 + H - wall:y0 + H, x0:x0 + W] = 0
    for i in range(n + 1):  # partitions, each but the outer ones with a 0.9 m door in its middle
        c = x0 + i * side
        img[y0:y0 + H, c:c + wall] = 0
        if 0 < i < n:
            img[y0 + H // 2 - 9:y0 + H // 2 + 9, c:c + wall] = 254
    yaml = tmp_path / "suite.yaml"
    Image.fromarray(img).save(yaml.with_suffix(".pgm"))
    yaml.write_text(f"image: suite.pgm\nresolution: {res}\norigin: [0, 0, 0]\n")
    with pytest.warns(NoCorridorWarning, match="no corridor found among 4 regions"):
        built = build_bundle(yaml)
    assert sum(r.type != "hallway" for r in built.bundle.rooms) == 4


def test_a_blocked_passage_says_what_blocks_it(robot_map, tmp_path, cli):
    """A doorway narrower than the robot names its width and the robot's; a doorway painted shut names its occupied
    cells, one painted unknown its cells never observed."""
    m = tmp_path / "m"
    assert cli("-q", "build", robot_map, "-o", m)[0] == 0
    scene = json.loads((m / "scene.json").read_text())
    halls = {r["name"] for r in scene["rooms"] if r["type"] == "hallway"}
    door = next(p for p in scene["segmentation"]["passages"]
                if p["kind"] == "door" and (p["a"] in halls) != (p["b"] in halls))
    room = door["b"] if door["a"] in halls else door["a"]
    other = next(r["name"] for r in scene["rooms"] if r["type"] != "hallway" and r["name"] != room)
    code, _, err = cli("-q", "plan", m, "--start", room, "--goal", other, "--robot-radius", "0.8", "-o", tmp_path / "p")
    assert code == 3 and "narrower than the robot (1.60 m)" in err, err
    # the same door painted shut, then unknown, with the rooms and their graph kept
    topo = tmp_path / "topo.json"
    topo.write_text(json.dumps({"nodes": [{"name": r["name"], "type": r["type"]} for r in scene["rooms"]],
                                "edges": scene["edges"]}))
    gm = load_map(robot_map)
    H = gm.values.shape[0]
    c = int((door["center_m"][0] - gm.origin[0]) / gm.resolution)
    r = H - 1 - int((door["center_m"][1] - gm.origin[1]) / gm.resolution)  # row 0 north
    for value, words in ((0, "occupied"), (205, "never observed")):
        img = np.asarray(Image.open(gm.image_path)).copy()
        k = 20  # [cells] 1 m either side of the door's middle
        img[max(0, r - k):r + k + 1, max(0, c - k):c + k + 1] = np.where(
            img[max(0, r - k):r + k + 1, max(0, c - k):c + k + 1] > 200, value, 0)
        shut = _variant(robot_map, tmp_path / f"shut{value}", image=img)
        mm = tmp_path / f"m{value}"
        code, _, err = cli("-q", "build", shut, "--rooms", m / "rooms.yaml", "--topology", topo, "-o", mm)
        assert code == 0, err
        code, _, err = cli("-q", "plan", mm, "--start", room, "--goal", other, "-o", tmp_path / f"p{value}")
        assert code == 3 and words in err and "no opening where the rooms meet" in err, err


def _laser_room():
    """A 5 cm map of a 6 x 4 m office as a planar laser sees it: a 1.2 x 0.6 m desk against the north wall with its
    unknown shadow down to the wall, a grey (unknown) line drawn across the room as a drawn plan's wall is, a gap in
    the east wall with a ray fanned through it into the unseen outside, and unknown all round."""
    res = 0.05
    free = np.zeros((100, 140), bool)
    free[10:90, 10:130] = True
    occupied = np.zeros_like(free)
    occupied[8:10, 8:132] = occupied[90:92, 8:132] = occupied[8:92, 8:10] = occupied[8:92, 130:132] = True
    occupied[30:32, 40:64] = True  # the desk's front, seen from the room
    free[10:30, 40:64] = False  # its shadow, up to the north wall
    free[60:62, 11:129] = False  # a drawn wall: a grey line across the room (2 cells)
    occupied[50:52, 130:132] = False  # a gap in the east wall ...
    free[50:52, 130:139] = True  # ... a ray through it into the unseen outside
    free &= ~occupied
    unknown = ~free & ~occupied
    return free, occupied, unknown, res


def test_a_laser_map_s_furniture_shadows_are_the_room_s_and_its_spray_is_not():
    from panav.maps.occupancy import laser_room_space

    free, occupied, unknown, res = _laser_room()
    room_free, room_unknown = laser_room_space(free, occupied, unknown, resolution=res)
    assert room_free[14:26, 44:60].all()  # the desk's shadow (clear of the desk and the wall): the room's floor
    assert not room_free[60:62, 20:120].any()  # a drawn line of wall is no shadow
    assert not room_free[50:52, 135:139].any() and room_unknown[50:52, 135:139].all()  # the spray: unseen
    assert room_free[free & ~((np.arange(140) >= 130)[None, :])].all()  # the floor seen stays floor
    assert not (room_free & occupied).any() and not (room_free & room_unknown).any()


def test_a_shadow_that_hides_the_wall_behind_it_is_still_the_room_s():
    """A cabinet 0.8 m from the west wall: its shadow reaches the wall and hides 1 m of it, so the shadow runs on
    into the unseen outside. The wall's hits either side, in line, close it: the shadow is the room's floor, the
    outside stays unseen, and the east wall's gap with a ray through it is not closed into the room."""
    from panav.maps.occupancy import laser_room_space

    free, occupied, unknown, res = _laser_room()
    occupied[35:55, 26:28] = True  # the cabinet's front
    free[35:55, 10:26] = False  # its shadow ...
    occupied[35:55, 8:10] = False  # ... and the wall behind it, unseen
    unknown = ~free & ~occupied
    room_free, room_unknown = laser_room_space(free, occupied, unknown, resolution=res)
    assert room_free[37:53, 12:21].all()  # the shadow (clear of the cabinet's seal): the room's floor
    assert not room_free[:, :8].any() and room_unknown[30:60, :6].all()  # beyond the wall: unseen
    assert not room_free[50:52, 135:139].any()  # the ray through the east wall's gap: still spray
    assert room_free[14:26, 44:60].all()  # the desk's shadow as before


def test_a_table_seen_all_round_is_the_room_s_and_a_closet_never_entered_is_not():
    """A 10 x 6 m room on a 5 cm laser map: a 1.6 x 0.8 m table in its middle (its edges hit, its inside unknown) is
    the room's floor for the segmentation, as a dense scan's clutter is. A 2.2 x 2.2 m closet standing free (its
    walls hit, never entered), a drawn map's black table, and a piece of wall between two doors are not."""
    from panav.maps.occupancy import laser_room_space

    res = 0.05
    occupied = np.zeros((140, 220), bool)
    occupied[8:10, 8:212] = occupied[130:132, 8:212] = occupied[8:132, 8:10] = occupied[8:132, 210:212] = True
    table = np.zeros_like(occupied)
    table[40:56, 30:62] = True
    occupied[40:56, 30:62] = True
    unknown = np.zeros_like(occupied)
    unknown[41:55, 31:61] = True  # the table's inside, unseen
    occupied[41:55, 31:61] = False
    occupied[80:124, 150:194] = True  # the closet: its walls ...
    unknown[82:122, 152:192] = True  # ... and its inside
    occupied[82:122, 152:192] = False
    occupied[90:106, 40:72] = True  # a drawn table: black through
    occupied[70, 100:140] = occupied[73, 100:140] = True  # a 2 m piece of wall between two doors, 0.2 m thick:
    unknown[71:73, 100:140] = True  # its faces hit from either side, its core unseen
    unknown[:8] = unknown[132:] = unknown[:, :8] = unknown[:, 212:] = True  # the outside
    unknown &= ~occupied
    free = ~occupied & ~unknown
    room_free, room_unknown = laser_room_space(free, occupied, unknown, resolution=res)
    assert room_free[table].all() and not room_unknown[table].any()
    assert not room_free[80:124, 150:194].any()
    assert not room_free[90:106, 40:72].any() and not room_free[70:74, 100:140].any()
    assert room_free[free].all()


def test_a_wall_one_cell_thin_on_a_fine_map_still_parts_its_rooms(tmp_path):
    """A 2.5 cm map (segmented on 5 cm cells, where a cell is free when half of it is): two rooms with a wall one cell
    thick between them and a 0.9 m door in it are two rooms with a door, not one (the 2.5 cm laser maps of every
    archetype: room IoU 0.78 and door recall 0.63 before)."""
    from panav.ingest.gridmap import load_map
    from panav.maps.occupancy import maps_from_grid_map
    from panav.synth.robotmap import write_map

    img = np.full((200, 360), 205, np.uint8)  # unknown outside
    img[20:180, 20:340] = 254
    img[19, 19:341] = img[180, 19:341] = img[19:181, 19] = img[19:181, 340] = 0
    img[20:180, 180] = 0  # the wall between, one cell thick ...
    img[82:118, 180] = 254  # ... and its door
    out = maps_from_grid_map(load_map(write_map(img, tmp_path, resolution=0.025, origin_m=(0.0, 0.0))))
    assert len(out.maps.rooms) == 2
    (door,) = out.segmentation.passages
    assert door.kind == "door" and abs(door.center_m[0] - 4.5) < 0.1 and abs(door.width_m - 0.9) < 0.1


def test_a_robot_s_laser_map_of_the_synthetic_floor_gives_its_rooms_whole(tmp_path):
    """The README's stand-in robot map (a planar lidar carried through every room, as slam_toolbox maps): its rooms
    whole, not cut by the shadows of their desks (8 regions for its 6 rooms and room IoU 0.74 before)."""
    from panav.evaluation.segmentation import score_rooms
    from panav.maps import load_bundle
    from panav.synth import generate_building
    from panav.synth.lidar import robot_grid_map

    b = generate_building("small", seed=3)
    yaml = robot_grid_map(b, tmp_path / "rm", seed=3)
    from panav.cli import main

    assert main(["-q", "build", str(yaml), "-o", str(tmp_path / "M")]) == 0
    m = load_bundle(tmp_path / "M")
    passages = [(p["a"], p["b"], p["kind"], p["center_m"]) for p in m.segmentation["passages"]]
    s = score_rooms(m.maps.room_id, m.maps.grid, [(r.name, r.type) for r in m.maps.rooms], passages,
                    b.truth["rooms"], b.truth["doors"])
    assert s.rooms_found == s.rooms_true == 6 and s.mean_room_iou > 0.9 and s.door_recall >= 0.85


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.integers(0, 2 ** 32 - 1), st.floats(0.0, 0.4), st.floats(0.0, 0.5), st.sampled_from([0.05, 0.1]))
def test_the_laser_room_space_only_moves_cells_between_free_and_unknown(seed, occupied_share, unknown_share, res):
    """Whatever the map: no cell is both free and unknown in the room space, a cell leaves the free space only into
    the unknown (spray), the unknown only into the free space (a shadow), and an obstacle becomes room only as a
    piece of furniture: off the map's edge, each piece at most ``island_max_m2``."""
    from scipy import ndimage

    from panav.maps import occupancy as O
    from panav.maps.grid import edge_labels

    rng = np.random.default_rng(seed)
    occupied = ndimage.binary_dilation(rng.random((60, 70)) < occupied_share * 0.1, iterations=1)
    unknown = ndimage.binary_dilation(rng.random((60, 70)) < unknown_share * 0.1, iterations=2) & ~occupied
    unknown[:3] = unknown[-3:] = True
    unknown &= ~occupied
    free = ~occupied & ~unknown
    room_free, room_unknown = O.laser_room_space(free, occupied, unknown, resolution=res)
    assert not (room_free & room_unknown).any()
    assert not (room_unknown & occupied).any()
    assert ((room_free | room_unknown) & ~occupied == (free | unknown)).all()
    lab, n = ndimage.label(room_free & occupied, structure=np.ones((3, 3), bool))
    if n:
        assert not set(edge_labels(lab).tolist()) - {0}
        assert np.bincount(lab.ravel())[1:].max() * res ** 2 <= O.island_max_m2


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(0, 2 ** 32 - 1), st.floats(0.02, 0.8), st.sampled_from([0.025, 0.03, 0.05, 0.1]))
def test_the_wall_bridges_are_the_closing_of_the_wall_pieces_cell_for_cell(seed, share, res):
    """The laser room space's wall bridges (run lengths along rows and columns, in time independent of the bridge's
    length) are scipy's opening by a line of the wall piece's length, then its closing by a line of the bridge's,
    cell for cell, borders and even lengths included."""
    from scipy import ndimage

    from panav.maps import occupancy as O

    rng = np.random.default_rng(seed)
    occupied = rng.random((int(rng.integers(3, 50)), int(rng.integers(3, 50)))) < share
    piece = max(2, int(round(O.wall_piece_m / res)))
    span = max(3, int(round(O.wall_bridge_m / res)) + 1)
    want = np.zeros_like(occupied)
    for line, bridge in (((1, piece), (1, span)), ((piece, 1), (span, 1))):
        walls = ndimage.binary_opening(occupied, np.ones(line, bool))
        want |= ndimage.binary_closing(walls, np.ones(bridge, bool)) & ~walls
    assert np.array_equal(O._wall_bridges(occupied, resolution=res), want)
