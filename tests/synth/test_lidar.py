"""The lidar simulator: a lidar SLAM map of a synthetic building (panav.synth.lidar)."""
from __future__ import annotations

import numpy as np
import pytest

from panav.synth.lidar import SENSORS, simulate


@pytest.fixture(scope="module")
def vlp(small_building):
    return simulate(small_building, "vlp16", seed=1)


def test_the_walk_visits_every_room(vlp, small_building):
    xy = vlp.poses[:, :2]
    for r in small_building.truth["rooms"]:
        fp = np.asarray(r["footprint_m"])
        inside = ((xy >= fp.min(axis=0)) & (xy <= fp.max(axis=0))).all(axis=1)
        assert inside.any(), r["name"]
    assert np.allclose(vlp.poses[:, 2], small_building.truth["floor_z"] + SENSORS["vlp16"].mount_m)


def test_returns_lie_on_the_buildings_surfaces_thinned_by_the_map_voxel(vlp, small_building):
    from scipy.spatial import cKDTree

    dense = np.concatenate([r.points for r in small_building.scene().rooms])
    d, _ = cKDTree(dense).query(vlp.xyz, k=1)
    assert np.quantile(d, 0.99) < 0.05 + 4 * SENSORS["vlp16"].noise_m  # first returns: on a surface
    key = np.floor(vlp.xyz.astype(np.float64) / 0.12).astype(np.int64)
    assert len(np.unique(key, axis=0)) >= 0.999 * len(key)  # one point per map voxel (float32 may move a few)
    assert 0 <= vlp.intensity.min() and vlp.intensity.max() <= 255 and vlp.intensity.std() > 10
    floor = np.abs(vlp.xyz[:, 2] - small_building.truth["floor_z"]) < 0.06
    assert 0.05 < floor.mean() < 0.6  # some floor, seen at grazing angles, and mostly walls and furniture


def test_the_same_seed_gives_the_same_map_and_sensors_differ(vlp, small_building):
    again = simulate(small_building, "vlp16", seed=1)
    np.testing.assert_array_equal(again.xyz, vlp.xyz)
    mid = simulate(small_building, "mid360", seed=1, ceiling_crop_m=2.0)
    assert mid.xyz[:, 2].max() <= small_building.truth["floor_z"] + 2.0 + 1e-3
    assert len(mid.xyz) != len(vlp.xyz)


def test_a_dark_floor_keeps_that_share_of_its_returns_and_nothing_else_changes(vlp, small_building):
    fz = small_building.truth["floor_z"]
    dark = simulate(small_building, "vlp16", seed=1, floor_keep=0.01)
    on_floor = np.abs(vlp.xyz[:, 2] - fz) < 0.06
    dark_floor = np.abs(dark.xyz[:, 2] - fz) < 0.06
    assert dark_floor.sum() < 0.6 * on_floor.sum()  # (the map's voxel filter keeps a voxel any of its hits saw)
    above = vlp.xyz[vlp.xyz[:, 2] > fz + 0.2]
    assert abs(int((dark.xyz[:, 2] > fz + 0.2).sum()) - len(above)) <= 0.01 * len(above)  # walls, furniture
    from panav.errors import InputError

    with pytest.raises(InputError, match="floor_keep"):
        simulate(small_building, "vlp16", floor_keep=1.5)


def _on_panes(xyz, building, rooms):
    """Map points on the panes of ``rooms``' glass fronts (bool (N,)), their edges and the frame left out."""
    from panav.synth.conditions import _glass_span
    from panav.synth.lidar import glass_low_m

    top = float(building.truth["ceiling_height_m"]) - 0.3
    on = np.zeros(len(xyz), bool)
    for room in rooms:
        on |= _glass_span(xyz.astype(np.float64), building.truth, room, 0.3, low_m=glass_low_m + 0.1,
                          high_m=top)[0]
    return on


def test_a_glass_front_is_seen_through_and_held_as_a_few_returns_where_the_sensor_passed_square_to_it(
        vlp, small_building):
    from panav.errors import InputError
    from panav.synth.lidar import glass_rooms

    rooms = glass_rooms(small_building, 1.0, seed=1)
    doors = {d["room"] for d in small_building.truth["doors"]}
    types = {r["name"]: r["type"] for r in small_building.truth["rooms"]}
    assert rooms and set(rooms) <= doors and all(types[r] not in ("hallway", "WC", "storage") for r in rooms)
    assert glass_rooms(small_building, 0.0) == [] and glass_rooms(small_building, 1.0, seed=1) == rooms
    glass = simulate(small_building, "vlp16", seed=1, glass=1.0)
    solid_on, glass_on = _on_panes(vlp.xyz, small_building, rooms), _on_panes(glass.xyz, small_building, rooms)
    assert solid_on.sum() > 200
    assert 0 < glass_on.sum() < 0.25 * solid_on.sum()  # a few dashes where a wall was
    clear = simulate(small_building, "vlp16", seed=1, glass=1.0, glass_return=0.0)
    assert _on_panes(clear.xyz, small_building, rooms).sum() < 0.5 * glass_on.sum()  # perfectly clear: next to nothing
    np.testing.assert_array_equal(simulate(small_building, "vlp16", seed=1, glass=1.0).xyz, glass.xyz)  # seeded
    with pytest.raises(InputError, match="glass"):
        simulate(small_building, "vlp16", glass=-0.1)


def test_a_screen_is_held_as_returns_scattered_at_every_height_it_is_seen_and_is_open_above(vlp, small_building):
    """A translucent partition beside a room's door (open above it) returns a few of the rays at any angle: the
    map holds fewer points than the solid wall there, low and high, and the rays meet nothing above its top."""
    from panav.errors import InputError
    from panav.synth._lidar_kernels import SCREEN
    from panav.synth.conditions import _glass_span
    from panav.synth.lidar import _walk, glass_rooms, screen_height_m, screen_seed_salt, voxel_m

    rooms = glass_rooms(small_building, 1.0, seed=1 + screen_seed_salt)
    screened = simulate(small_building, "vlp16", seed=1, screens=1.0)
    fz = float(small_building.truth["floor_z"])

    def on(xyz, low, high):
        m = np.zeros(len(xyz), bool)
        for room in rooms:
            m |= _glass_span(xyz.astype(np.float64), small_building.truth, room, 0.3, low_m=low, high_m=high)[0]
        return m

    wall, screen = on(vlp.xyz, 0.05, screen_height_m), on(screened.xyz, 0.05, screen_height_m)
    assert wall.sum() > 200 and 0.15 * wall.sum() < screen.sum() < 0.7 * wall.sum()
    h = screened.xyz[screen, 2] - fz
    assert np.histogram(h, bins=[0.05, 0.55, 1.3])[0].min() >= 10  # at its foot and at a desk's height
    # the voxels the rays are cast through: the screen up to its top, nothing of the wall above it
    dense, _, occ, lo = _walk(small_building, 0.45, screens=rooms)
    ijk = np.floor((dense - lo) / voxel_m).astype(np.int64)
    top = small_building.truth["ceiling_height_m"] - 0.4  # under the beams
    for low, high, kind in ((0.1, screen_height_m - 0.1, SCREEN), (screen_height_m + 0.15, top, 0)):
        cells = ijk[on(dense, low, high)]
        assert cells.size and (occ[cells[:, 0], cells[:, 1], cells[:, 2]] == kind).mean() > 0.99  # bar a jamb
    with pytest.raises(InputError, match="screen_return"):
        simulate(small_building, "vlp16", screens=0.5, screen_return=2.0)


def test_a_lidar_map_and_its_trajectory_are_written_as_fast_lio_users_have_them(vlp, tmp_path):
    from panav.ingest.pcd import read_pcd

    c = read_pcd(vlp.write_pcd(tmp_path / "map.pcd"))
    np.testing.assert_allclose(c.xyz, vlp.xyz, atol=1e-6)
    assert c.rgb is None and c.intensity is not None
    rows = [ln.split() for ln in (vlp.write_tum(tmp_path / "traj.tum")).read_text().splitlines()
            if not ln.startswith("#")]
    arr = np.asarray(rows, np.float64)
    assert arr.shape == (len(vlp.poses), 8)
    assert np.all(np.diff(arr[:, 0]) > 0)  # time increases
    np.testing.assert_allclose(np.linalg.norm(arr[:, 4:], axis=1), 1.0, atol=1e-5)
    np.testing.assert_allclose(arr[:, 1:4], vlp.poses, atol=1e-3)


def test_a_planar_laser_map_s_range_noise_scatters_its_walls_hits_across_them_seeded(small_building, tmp_path):
    """3 cm of range noise: the walls' hits spread across them (more occupied cells), all but a few within 5 sigma of
    the noise-free walls, on the same grid; the same seed gives the same map."""
    from scipy import ndimage

    from panav.ingest.gridmap import load_map
    from panav.synth.lidar import robot_grid_map

    clean = load_map(robot_grid_map(small_building, tmp_path / "c", seed=3))
    noisy = load_map(robot_grid_map(small_building, tmp_path / "n", seed=3, range_noise_m=0.03))
    again = load_map(robot_grid_map(small_building, tmp_path / "a", seed=3, range_noise_m=0.03))
    assert np.array_equal(noisy.values, again.values)  # seeded
    assert noisy.occupied.sum() > 1.5 * clean.occupied.sum()  # a wall's hits spread across it ...
    assert np.allclose(clean.origin[:2], noisy.origin[:2]) and clean.values.shape == noisy.values.shape
    near = ndimage.distance_transform_edt(~clean.occupied) * clean.resolution <= 0.15  # [m] 5 sigma
    assert near[noisy.occupied].mean() > 0.99  # ... not off it
