"""panav align --to: the scan finds its place in the robot's own map, or says it is not sure."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image

from panav.export.frames import Alignment


@pytest.mark.parametrize("yaw_deg, shift", [(137.0, (12.5, -40.0)), (-71.0, (-3.0, 8.0))])
def test_align_to_a_robot_map_puts_the_waypoints_in_its_frame(small_auto_mapdir, tmp_path, cli, yaw_deg, shift):
    """The issue's "done when": build --rooms auto, align --to, export nav2: no number typed by hand."""
    import shutil

    from panav.maps import load_bundle
    from panav.synth.robotmap import robot_map

    mapdir = tmp_path / "MAP"
    shutil.copytree(small_auto_mapdir, mapdir)
    bundle = load_bundle(mapdir)
    rm = robot_map(bundle.maps, tmp_path / "robot", yaw_rad=math.radians(yaw_deg), shift_m=shift, seed=4)
    code, out, err = cli("align", mapdir, "--to", rm.yaml)
    assert code == 0, err
    assert "overlap" in out and (mapdir / "alignment.png").is_file()
    stored = json.loads((mapdir / "scene.json").read_text())["alignment"]
    a, truth = Alignment.from_dict(stored), Alignment(rm.x_m, rm.y_m, rm.yaw_rad)
    corners = np.array([[0, 0], [20, 0], [20, 15], [0, 15]], np.float64)
    assert np.hypot(*(a.apply(corners) - truth.apply(corners)).T).max() < 0.05
    assert abs(math.remainder(a.yaw_rad - truth.yaw_rad, 2 * math.pi)) < math.radians(0.5)
    assert stored["confidence"] > 0.1 and stored["robot_map"] == str(rm.yaml)
    rooms = [r.name for r in bundle.rooms if r.type != "hallway"]
    code, _, err = cli("plan", mapdir, "--start", rooms[0], "--goal", rooms[-1], "-o", tmp_path / "PLAN")
    assert code == 0, err
    code, _, err = cli("export", "nav2", mapdir, "--plan", tmp_path / "PLAN" / "plan.json",
                       "-o", tmp_path / "NAV2")
    assert code == 0, err
    wp = json.loads((tmp_path / "NAV2" / "waypoints.json").read_text())["poses"]
    plan = json.loads((tmp_path / "PLAN" / "plan.json").read_text())
    goal = bundle.maps.room(rooms[-1]).center_m
    last = np.array([wp[-1]["position"]["x"], wp[-1]["position"]["y"]])
    assert np.hypot(*(last - truth.apply(np.array([goal]))[0])) < 3.0  # the goal room, in the robot's frame
    import yaml

    robot_yaml = yaml.safe_load(rm.yaml.read_text())
    robot_img = np.asarray(Image.open(rm.yaml.parent / robot_yaml["image"]))
    mask_yaml = yaml.safe_load((tmp_path / "NAV2" / "privacy_mask.yaml").read_text())
    mask = np.asarray(Image.open(tmp_path / "NAV2" / "privacy_mask.pgm"))
    assert mask.shape == robot_img.shape  # the robot map's grid, cell for cell
    assert mask_yaml["resolution"] == robot_yaml["resolution"]
    np.testing.assert_allclose(mask_yaml["origin"], robot_yaml["origin"], atol=1e-6)
    assert not (tmp_path / "NAV2" / "map.pgm").exists()  # Nav2 keeps the robot's own map
    assert (mask < 255).mean() > 0.01  # exposure near the rooms, on the robot's grid
    robot_free = robot_img >= 250
    assert (mask[robot_free] < 255).mean() > (mask[~robot_free] < 255).mean()  # ... where the robot's floor is
    code, _, err = cli("export", "nav2", mapdir, "--plan", tmp_path / "PLAN" / "plan.json", "-o", tmp_path / "N2",
                       "--with-map")
    assert code == 0, err
    assert np.asarray(Image.open(tmp_path / "N2" / "map.pgm")).shape == robot_img.shape
    assert plan  # (the plan is unchanged by the alignment: it lives in the scan's frame)
    # the report shows the robot map's walls on the scan's: a layer, through the stored transform
    from scipy import ndimage

    from panav.report import robot_map_layer

    assert "robot map (aligned)" in (tmp_path / "PLAN" / "report.html").read_text()
    m = load_bundle(mapdir).maps
    layer = robot_map_layer(m, stored)[..., 3] > 0
    true = {**stored, "x_m": truth.x_m, "y_m": truth.y_m, "yaw_rad": truth.yaw_rad}
    want = ndimage.binary_dilation(robot_map_layer(m, true)[..., 3] > 0, iterations=2)
    assert layer.sum() > 1000 and (layer & want).sum() / layer.sum() > 0.95  # drawn where the true pose puts it
    walls = ndimage.binary_dilation(~np.isnan(m.height) & ~m.traversable, iterations=3)
    assert (layer & walls).sum() / layer.sum() > 0.5  # on the scan's walls (the rest: the map's speckle, clutter)


def _ring_map(path, *, yaw_deg: float = 0.0, shift=(0.0, 0.0)):
    """A floor with a 180-degree symmetry: two rows of identical rooms on a central corridor, drawn as a
    map_server map at 5 cm (turned and shifted when asked)."""
    res = 0.05
    H, W = 300, 500
    img = np.full((H, W), 254, np.uint8)
    img[:4, :] = img[-4:, :] = 0
    img[:, :4] = img[:, -4:] = 0
    for r in (118, 178):  # corridor walls with a door in the middle of each room (exactly symmetric)
        img[r:r + 4, :] = 0
        for c0 in range(50, W, 100):
            img[r:r + 4, c0 - 9:c0 + 9] = 254
    for c in range(100, W, 100):  # room walls
        img[:118, c - 2:c + 2] = 0
        img[182:, c - 2:c + 2] = 0
    if yaw_deg:
        pil = Image.fromarray(img).rotate(yaw_deg, expand=True, fillcolor=205, resample=Image.NEAREST)
        img = np.asarray(pil)
    Image.fromarray(img).save(path.with_suffix(".pgm"))
    path.write_text(f"image: {path.with_suffix('.pgm').name}\nresolution: {res}\norigin: [{shift[0]}, {shift[1]}, 0]\n"
                    "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return path


def test_a_symmetric_floor_is_reported_unsure_with_both_poses(tmp_path, cli):
    import warnings

    from panav.pipeline import build_bundle, write_bundle

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        write_bundle(build_bundle(_ring_map(tmp_path / "scan.yaml")), tmp_path / "MAP")
    robot = _ring_map(tmp_path / "robot.yaml", yaw_deg=33.0, shift=(4.0, -2.0))
    before = (tmp_path / "MAP" / "scene.json").read_text()
    code, out, err = cli("align", tmp_path / "MAP", "--to", robot)
    assert code == 2
    assert "two poses fit" in err and "--pair" in err and "--near" in err
    assert (tmp_path / "MAP" / "scene.json").read_text() == before  # nothing stored
    # a rough guess near either pose the message names picks that one
    import re

    from panav.export.register import register_to_map
    from panav.ingest.gridmap import load_map
    from panav.maps import load_bundle

    poses = [(float(x), float(y), math.radians(float(a))) for x, y, a in
             re.findall(r"x (-?[\d.]+) m, y (-?[\d.]+) m, yaw (-?[\d.]+) deg", err)]
    assert len(poses) == 2
    first, second = poses
    assert abs(abs(math.degrees(math.remainder(first[2] - second[2], 2 * math.pi))) - 180) < 2
    bundle, gm = load_bundle(tmp_path / "MAP"), load_map(robot)
    for want in (first, second):
        guess = (want[0] + 0.4, want[1] - 0.3, want[2] + math.radians(4))
        got = register_to_map(bundle, gm, near=guess).alignment
        assert abs(math.remainder(got.yaw_rad - want[2], 2 * math.pi)) < math.radians(0.5)
        assert math.hypot(got.x_m - want[0], got.y_m - want[1]) < 0.1


def test_align_needs_a_robot_map_or_pairs(small_auto_mapdir, tmp_path, cli):
    code, _, err = cli("align", small_auto_mapdir)
    assert code == 2 and "--to" in err
