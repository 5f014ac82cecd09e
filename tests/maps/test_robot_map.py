"""The robot's own 2-D map (map_server YAML + PGM/PNG) as an input, kept cell for cell."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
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
