"""Real scan conditions: a tilted floor, storeys, no colour, glass walls, a room with no way out."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from panav.errors import InputError, NoRouteError
from panav.synth import conditions as C


@pytest.fixture(scope="module")
def cloud(small_dataset):
    """The small building's scan: xyz float64 (N, 3) [m], rgb uint8 (N, 3), its truth."""
    return (*C.read_cloud(small_dataset["ply"]), small_dataset["truth_data"])


def _build(path, **opts):
    from panav.pipeline import BuildOptions, build_bundle

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        built = build_bundle(path, BuildOptions(rooms="auto", cache=False, **opts))
    return built, [w.message for w in seen]


def _rooms(built):
    res = built.bundle.grid.resolution
    return sorted((r.type, round(r.n_cells * res * res)) for r in built.bundle.rooms)


@pytest.fixture(scope="module")
def clean(cloud, tmp_path_factory):
    xyz, rgb, _ = cloud
    return _build(C.write_cloud(tmp_path_factory.mktemp("clean") / "clean.ply", xyz, rgb))[0]


def _same(a, b, tol=0.06):
    """The same rooms (types and areas); corridors the same area in all (their split into segments at every
    10 m may move with a few cm of length)."""
    ra, rb = _rooms(a), _rooms(b)
    rooms_a, rooms_b = [x for x in ra if x[0] != "hallway"], [x for x in rb if x[0] != "hallway"]
    assert [t for t, _ in rooms_a] == [t for t, _ in rooms_b]
    for (_, x), (_, y) in zip(rooms_a, rooms_b):
        assert abs(x - y) <= max(1.0, tol * x)
    ha, hb = sum(x for t, x in ra if t == "hallway"), sum(x for t, x in rb if t == "hallway")
    assert abs(ha - hb) <= max(2.0, tol * hb)


def test_a_tilted_colourless_pcd_builds_the_rooms_of_the_level_coloured_floor(cloud, clean, tmp_path):
    """The issue's "done when": 1.5 deg of tilt, intensity and no colour, as a FAST-LIO PCD."""
    pypcd4 = pytest.importorskip("pypcd4")
    xyz, rgb, _ = cloud
    x, _ = C.tilt(xyz, rgb, roll_deg=1.2, pitch_deg=-0.9)
    grey = rgb.astype(np.float32) @ np.array([0.3, 0.5, 0.2], np.float32) * 20
    pc = pypcd4.PointCloud.from_xyzi_points(np.column_stack([x, grey]).astype(np.float32))
    pc.save(str(tmp_path / "tilted.pcd"), encoding=pypcd4.Encoding.BINARY_COMPRESSED)
    built, told = _build(tmp_path / "tilted.pcd")
    _same(built, clean)
    lv = built.bundle.scan["level"]
    assert lv["applied"] and lv["tilt_deg"] == pytest.approx(1.5, abs=0.1)
    assert built.bundle.scan["colour"] == "intensity"
    top = built.bundle.maps.top_view[built.bundle.maps.traversable].astype(float)
    assert top.std() > 8  # not one flat grey: furniture and floor differ


def test_without_levelling_the_tilted_floor_loses_rooms(cloud, clean, tmp_path):
    xyz, rgb, _ = cloud
    x, _ = C.tilt(xyz, rgb, roll_deg=1.5)
    path = C.write_cloud(tmp_path / "t.ply", x, rgb)
    try:
        flat, _ = _build(path, level=False)
    except InputError:  # nothing left to segment: as wrong as can be
        return
    assert _rooms(flat) != _rooms(clean)


def test_a_steep_tilt_is_levelled_and_warned(cloud, clean, tmp_path):
    from panav.maps.level import TiltWarning

    xyz, rgb, _ = cloud
    x, _ = C.tilt(xyz, rgb, pitch_deg=7.0)
    built, told = _build(C.write_cloud(tmp_path / "steep.ply", x, rgb))
    assert any(isinstance(w, TiltWarning) and "7.0 deg" in str(w) for w in told)
    _same(built, clean)


def test_a_step_in_the_floor_is_measured_from_the_local_floor(cloud, clean, tmp_path):
    """Half the floor 4 cm higher (a raised floor, a threshold): heights count from the local floor."""
    xyz, rgb, _ = cloud
    x = xyz.copy()
    x[x[:, 0] > np.median(x[:, 0]), 2] += 0.05
    built, _ = _build(C.write_cloud(tmp_path / "step.ply", x, rgb))
    assert built.bundle.scan["level"]["flattened_share"] > 0.1
    _same(built, clean)
    free = built.bundle.maps.traversable.sum() / clean.bundle.maps.traversable.sum()
    assert free == pytest.approx(1.0, abs=0.03)


def test_two_storeys_are_named_and_either_is_built(cloud, clean, tmp_path, capsys):
    from panav.cli import main
    from panav.maps.level import StoreysWarning

    xyz, rgb, _ = cloud
    x, c = C.second_storey(xyz, rgb, storey_height_m=3.3)
    path = C.write_cloud(tmp_path / "two.ply", x, c)
    built, told = _build(path)
    msg = next(str(w) for w in told if isinstance(w, StoreysWarning))
    floors = built.bundle.scan["storeys"]["floors_z"]
    assert len(floors) == 2 and floors[1] - floors[0] == pytest.approx(3.3, abs=0.1)
    assert "2 storeys" in msg and "--storey" in msg and f"{floors[1]:+.2f}" in msg
    _same(built, clean)
    upper, _ = _build(path, storey=2)
    assert upper.bundle.maps.floor_z == pytest.approx(floors[1], abs=0.1)
    _same(upper, clean)
    code = main(["build", str(path), "--rooms", "auto", "--storey", "3", "-o", str(tmp_path / "M")])
    assert code == 2 and "has 2 storey(s)" in capsys.readouterr().err


def test_a_colourless_cloud_shows_its_heights(cloud, tmp_path):
    xyz, _, _ = cloud
    built, _ = _build(C.write_cloud(tmp_path / "bare.ply", xyz))
    m = built.bundle.maps
    assert built.bundle.scan["colour"] == "none"
    floor = m.top_view[m.traversable & (m.height < 0.05)].mean(axis=0)
    tall = m.top_view[np.isfinite(m.height) & (m.height > 1.2)].mean(axis=0)
    assert floor.mean() > tall.mean() + 60  # the floor light, walls and tall furniture dark
    assert (m.top_view[np.isnan(m.height)] == 0).all()


@pytest.mark.slow  # benchmark bench_conditions ("glass wall") scores the rooms of this floor on five seeds
def test_a_glass_wall_over_a_rail_is_kept_as_a_wall(cloud, clean, tmp_path):
    from panav.maps.glass import GlassWallWarning

    xyz, rgb, truth = cloud
    x, c, (a, b) = C.glass_wall(xyz, rgb, truth, "conferenceRoom_1")
    path = C.write_cloud(tmp_path / "glass.ply", x, c)
    built, told = _build(path)
    assert any(isinstance(w, GlassWallWarning) for w in told)
    _same(built, clean)
    seen = np.array(built.bundle.scan["glass_walls_m"]).reshape(-1, 2)
    line = np.array([a, b], np.float64)
    along = 0 if abs(line[1, 0] - line[0, 0]) > abs(line[1, 1] - line[0, 1]) else 1
    assert np.abs(seen[:, 1 - along] - line[0, 1 - along]).max() < 0.3  # on the wall's line
    off, _ = _build(path, glass=False)  # the same scan without the glass rule: the room opens onto the corridor
    assert _rooms(off) != _rooms(clean)


def test_a_room_with_no_passage_is_named_with_where_its_way_out_should_be(small_built):
    from dataclasses import replace

    from panav.pipeline import PlanOptions, plan_candidates

    b = small_built.bundle
    cut = replace(b, edges=tuple(e for e in b.edges if "office_1" not in (e.a, e.b)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(NoRouteError) as err:
            plan_candidates(cut, "office_1", "office_3", "", PlanOptions(max_image_px=128))
    msg = err.value.message
    assert "office_1 has no passage" in msg and "towards hallway" in msg and " m (a closed door?)" in msg
    assert "robot-radius" not in (err.value.hint or "")


def test_shading_is_array_in_array_out():
    from panav.maps.metric import shade_heights

    h = np.full((20, 30), np.nan, np.float32)
    h[:, 5:25] = 0.0
    h[8:12, 10:20] = 0.75
    h[:, 24] = 1.5
    out = shade_heights(h, ceiling_cut_m=1.5, resolution=0.02)
    assert out.shape == (20, 30, 3) and out.dtype == np.uint8
    assert (out[:, :5] == 0).all()
    assert out[2, 7].mean() > out[10, 15].mean() > out[2, 24].mean()


def test_the_floor_fit_does_not_depend_on_the_order_of_the_points():
    """Property (hypothesis): the floor plane, its columns and their inliers are the same whatever order a file
    holds its points in, ties of equal heights included (the fit sorts each column by height)."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from panav.maps.level import fit_floor_plane

    @settings(max_examples=12, deadline=None, derandomize=True)
    @given(seed=st.integers(0, 2 ** 31 - 1), tilt=st.floats(-0.03, 0.03), rounded=st.booleans())
    def check(seed, tilt, rounded):
        rng = np.random.default_rng(seed)
        n = 30_000
        xy = rng.uniform(0.0, 18.0, (n, 2))
        z = tilt * xy[:, 0] + rng.normal(0.0, 0.004, n)  # the floor
        top = rng.random(n) < 0.3
        z[top] += rng.uniform(0.4, 2.8, int(top.sum()))  # furniture, walls and a ceiling above it
        if rounded:
            z = np.round(z, 2)  # a file that stores cm: many equal heights in a column
        xyz = np.column_stack([xy, z])
        a = fit_floor_plane(xyz)
        b = fit_floor_plane(xyz[rng.permutation(n)])
        assert np.allclose(a[0], b[0], atol=1e-12) and a[1] == pytest.approx(b[1], abs=1e-12)
        assert np.array_equal(a[2], b[2]) and np.array_equal(a[3], b[3])
        assert abs(a[0][0] - tilt) < 0.002  # and the tilt is found

    check()



def test_a_floor_seen_far_less_than_its_ceiling_is_still_the_floor(cloud, tmp_path):
    """The scan's floor thinned to 2 % of its points and a ceiling twice as dense (as a lidar map that sees its
    ceiling far better than its floor has them): the ceiling is the lowest strong layer of points, but it has the
    rooms under it, so it is no floor: the floor is the bottom of the walls, for the maps and for the storeys."""
    from panav.ingest import load_scene
    from panav.maps.level import find_storeys
    from panav.maps.metric import estimate_floor_z

    xyz, rgb, truth = cloud
    floor_z = float(truth["floor_z"])
    on_floor = np.abs(xyz[:, 2] - floor_z) < 0.05
    keep = ~on_floor | (np.random.default_rng(0).random(len(xyz)) < 0.02)
    top = xyz[:, 2].max()
    ceiling = xyz[on_floor][::2] * [1, 1, 0] + [0, 0, top]
    path = C.write_cloud(tmp_path / "sparse_floor.ply", np.vstack([xyz[keep], ceiling]),
                         np.vstack([rgb[keep], rgb[on_floor][::2]]))
    scene = load_scene(path, rooms="auto", cache=False)
    assert estimate_floor_z(scene) == pytest.approx(floor_z, abs=0.03)
    st = find_storeys(scene)
    assert st.floors_z == (pytest.approx(floor_z, abs=0.03),) and st.ceilings_z == (pytest.approx(top, abs=0.1),)


def test_a_lidar_map_that_sees_its_ceiling_better_than_its_floor_builds_on_its_floor(small_building, tmp_path):
    """A Livox Mid-360's map (its field rises to 52 deg, drops to -7) with 1 % of its floor's returns (a dark floor):
    the ceiling was taken for the floor (one room, 3 m up); now the floor is the building's (the map's voxel filter
    puts its floor returns about 4 cm up) and every room is found."""
    from panav.pipeline import BuildOptions, build_bundle
    from panav.synth.lidar import simulate

    thin = simulate(small_building, "mid360", seed=1, floor_keep=0.01)
    built = build_bundle(thin.write_pcd(tmp_path / "thin.pcd"), BuildOptions(rooms="auto", cache=False))
    assert built.bundle.maps.floor_z == pytest.approx(small_building.truth["floor_z"], abs=0.06)
    assert len(built.bundle.rooms) >= len(small_building.truth["rooms"])
