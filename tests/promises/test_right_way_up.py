"""Promise: no silent wrong output. A scan saved upside down or on its side, a mesh whose walls outweigh its
floor, builds the rooms of the upright floor and says what it turned; ``--up`` names the axis when the user
knows it (issue 29, item 18)."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from panav.synth import conditions as C
from tests.maps.test_conditions import _build, _same


@pytest.fixture(scope="module")
def cloud(small_dataset):
    return C.read_cloud(small_dataset["ply"])


@pytest.fixture(scope="module")
def clean(cloud, tmp_path_factory):
    xyz, rgb = cloud
    return _build(C.write_cloud(tmp_path_factory.mktemp("clean") / "clean.ply", xyz, rgb))[0]


def _turned(xyz, R):
    return xyz @ np.asarray(R, np.float64).T


def _about_x(deg):
    a = np.radians(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


@pytest.mark.parametrize("case, R", [("upside down", np.diag([1.0, -1.0, -1.0])), ("on its side", _about_x(89.0))])
def test_a_scan_the_wrong_way_up_builds_the_upright_rooms_and_says_so(cloud, clean, tmp_path, case, R):
    from panav.maps.level import TiltWarning

    xyz, rgb = cloud
    built, told = _build(C.write_cloud(tmp_path / "s.ply", _turned(xyz, R), rgb))
    assert any(isinstance(w, TiltWarning) and case in str(w) for w in told), [str(w) for w in told]
    _same(built, clean)
    assert built.bundle.scan["orientation"]["turned_deg"] == pytest.approx(180 if case == "upside down" else 89,
                                                                           abs=1.5)


def test_up_given_by_the_user_is_taken_as_it_is(cloud, clean, tmp_path):
    xyz, rgb = cloud
    y_up = np.column_stack([xyz[:, 0], xyz[:, 2], -xyz[:, 1]])  # what a Y-up writer stores
    built, told = _build(C.write_cloud(tmp_path / "y.ply", y_up, rgb), up="y")
    _same(built, clean)
    assert "orientation" not in built.bundle.scan


def _corridor_obj(path, *, length=30.0, width=2.0, height=2.7, y_up=False):
    """A corridor mesh with no ceiling: its two walls hold 2.7x the floor's area."""
    v, f = [], []

    def quad(a, b, c, d):
        i = len(v)
        v.extend([a, b, c, d])
        f.extend([(i, i + 1, i + 2), (i, i + 2, i + 3)])

    for k in range(30):
        x0, x1 = length * k / 30, length * (k + 1) / 30
        quad((x0, 0, 0), (x1, 0, 0), (x1, width, 0), (x0, width, 0))  # floor, facing up
        quad((x0, 0, 0), (x0, 0, height), (x1, 0, height), (x1, 0, 0))  # the walls face each other
        quad((x0, width, 0), (x1, width, 0), (x1, width, height), (x0, width, height))
    p = np.array(v, float)
    if y_up:
        p = np.column_stack([p[:, 0], p[:, 2], -p[:, 1]])
    path.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in p) + "".join(f"f {a + 1} {b + 1} {c + 1}\n"
                                                                            for a, b, c in f))
    return path


@pytest.mark.parametrize("y_up", [False, True])
def test_a_mesh_whose_walls_outweigh_its_floor_stands_on_its_floor(tmp_path, y_up):
    from panav.pipeline import BuildOptions, build_bundle

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        built = build_bundle(_corridor_obj(tmp_path / "c.obj", y_up=y_up), BuildOptions(rooms="auto"))
    g = built.bundle.grid
    h, w = g.shape
    assert sorted((h * g.resolution, w * g.resolution))[0] < 3.0  # 2 m wide (plus the margin), not 2.7 m tall
    assert built.bundle.maps.traversable.sum() * g.resolution ** 2 > 40  # its floor: ~60 m2 less the walls


@pytest.mark.parametrize("seed", [4, 5])
def test_a_floor_tilted_by_a_degree_is_never_turned_over(seed):
    """Seed 4's floor tilted 1 deg was once read upside down (its floor's layer smeared over 0.7 m of z), and so was
    the same floor under a second storey (the storeys' furniture split at the middle of the two)."""
    from dataclasses import replace

    from panav.ingest.scan import merge_rooms
    from panav.maps.level import orient_scene
    from panav.synth import conditions as C
    from panav.synth import generate_building

    sc = merge_rooms(generate_building("area3", seed=seed).scene())
    pts = sc.rooms[0].points
    grey = np.zeros(pts.shape, np.uint8)
    x, _ = C.tilt(pts, grey, roll_deg=1.0)
    two, c2 = C.second_storey(pts, sc.rooms[0].colors)  # seed 4's floor under a second storey was read upside down
    lab = sc.rooms[0].labels
    for cloud, colours, labels in ((x, sc.rooms[0].colors, lab), (two, c2, np.concatenate([lab, lab]))):
        room = replace(sc.rooms[0], points=cloud.astype(np.float32), colors=colours, labels=labels)
        _, o = orient_scene(replace(sc, rooms=(room,)))
        assert not o.flipped and o.turned_deg < 1e-6
    _, o = orient_scene(replace(sc, rooms=(replace(sc.rooms[0], points=(pts * [1, -1, -1]).astype(np.float32)),)))
    assert o.flipped  # and upside down it is still turned over
