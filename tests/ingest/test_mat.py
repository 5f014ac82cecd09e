"""2D-3D-S pointcloud.mat (MATLAB v7.3): our writer's layout read by panav and by mat73."""
from __future__ import annotations

import h5py
import mat73
import numpy as np
import pytest

from panav.errors import DataFormatError, InputError
from panav.ingest import load_mat, load_s3dis, load_scene
from panav.synth import generate_building, write_mat


def _key(p):
    return p[np.lexsort(p.T[::-1])]


def test_mat_layout_is_matlab_v73(small_dataset):
    path = small_dataset["mat"]
    with open(path, "rb") as fh:
        head = fh.read(128)
    assert head.startswith(b"MATLAB 7.3 MAT-file") and head[126:128] == b"IM"
    with h5py.File(path, "r") as f:
        ds = f["Area_1"]["Disjoint_Space"]
        assert ds.attrs["MATLAB_class"] == b"struct"
        assert ds["name"].dtype == h5py.ref_dtype and ds["name"].shape == (10, 1)
        obj = f[ds["object"][0, 0]]
        pts = f[obj["points"][0, 0]]
        assert pts.shape[0] == 3 and pts.attrs["MATLAB_class"] == b"double"  # MATLAB N x 3, transposed
        assert f[ds["name"][0, 0]].dtype == np.uint16


def test_mat_loads_like_the_s3dis_folder(small_dataset):
    a = load_scene(small_dataset["mat"])
    b = load_s3dis(small_dataset["s3dis"])
    assert [r.name for r in a.rooms] == [r.name for r in b.rooms]  # sorted although stored shuffled
    for ra, rb in zip(a.rooms, b.rooms):  # the text files hold 3 decimals, the .mat full precision
        np.testing.assert_allclose(_key(np.round(ra.points.astype(np.float64), 3)),
                                   _key(rb.points.astype(np.float64)), atol=2e-6)
        assert np.bincount(ra.labels, minlength=13).tolist() == np.bincount(rb.labels, minlength=13).tolist()


def test_mat_reads_the_same_through_mat73(small_dataset):
    ours = {r.name: r for r in load_mat(small_dataset["mat"]).rooms}
    d = mat73.loadmat(small_dataset["mat"], verbose=False)
    rooms = d["Area_1"]["Disjoint_Space"]
    assert len(rooms) == len(ours)
    for room in rooms:
        objs = room["object"]
        pts = np.concatenate([np.asarray(p).reshape(-1, 3) for p in objs["points"]]).astype(np.float32)
        np.testing.assert_array_equal(_key(pts), _key(ours[room["name"]].points))


def test_one_room_and_one_object_stored_as_plain_structs(tmp_path):
    b = generate_building("small", seed=3, spacing_m=0.2, furniture=False)
    b.rooms = [b.rooms[0]]
    b.rooms[0].objects = b.rooms[0].objects[:1]
    path = write_mat(b, tmp_path / "one.mat", area="Area_5a")
    with h5py.File(path, "r") as f:
        ds = f["Area_5a"]["Disjoint_Space"]
        assert isinstance(ds["object"], h5py.Group) and isinstance(ds["object"]["points"], h5py.Dataset)
    scene = load_mat(path)
    assert len(scene.rooms) == 1 and scene.rooms[0].n_points == len(b.rooms[0].objects[0].points)
    d = mat73.loadmat(str(path), verbose=False)
    assert d["Area_5a"]["Disjoint_Space"]["name"] == b.rooms[0].name


def test_bad_mat_files(tmp_path):
    p = tmp_path / "x.mat"
    p.write_bytes(b"MATLAB 5.0 MAT-file, not HDF5")
    with pytest.raises(DataFormatError, match="v7.3"):
        load_mat(p)
    with h5py.File(tmp_path / "y.mat", "w") as f:
        f.create_group("Area_1")
    with pytest.raises(DataFormatError, match="Disjoint_Space"):
        load_mat(tmp_path / "y.mat")
    with pytest.raises(InputError):
        load_mat(tmp_path / "missing.mat")


@pytest.mark.parametrize("damage", ["drop_names", "wrong_shape", "truncate", "superblock"])
def test_a_damaged_mat_exits_2(small_dataset, tmp_path, capsys, damage):
    import shutil

    from panav.cli import main

    path = tmp_path / "pointcloud.mat"
    shutil.copy(small_dataset["mat"], path)
    if damage == "truncate":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 3])
    elif damage == "superblock":  # the HDF5 superblock follows MATLAB's 512-byte header
        data = bytearray(path.read_bytes())
        data[512:560] = bytes(48)
        path.write_bytes(bytes(data))
    else:
        with h5py.File(path, "r+") as f:
            area = next(k for k in f if not k.startswith("#"))
            ds = f[area]["Disjoint_Space"]
            if damage == "drop_names":
                del ds["name"]
            else:
                obj = f[ds["object"][0, 0]]
                name = f[obj["points"][0, 0]].name
                del f[name]
                f.create_dataset(name, data=np.zeros((2, 2, 2)))
                obj["points"][0, 0] = f[name].ref
    code = main(["build", str(path), "-o", str(tmp_path / "m")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "internal error" not in err and not (tmp_path / "m").exists()


def test_nan_and_inf_points_are_skipped_and_counted(small_building, tmp_path):
    import warnings

    from plyfile import PlyData, PlyElement

    from panav.errors import MalformedRowsWarning
    from panav.ingest import load_scene
    from panav.synth import write_ply_scan

    ply, rooms = write_ply_scan(small_building, tmp_path / "s")
    v = PlyData.read(str(ply))["vertex"].data.copy()
    v["x"][5], v["y"][7], v["z"][9] = np.nan, np.inf, -np.inf
    PlyData([PlyElement.describe(v, "vertex")]).write(str(ply))
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        sc = load_scene(ply, rooms=rooms)
    msgs = [str(w.message) for w in got if issubclass(w.category, MalformedRowsWarning)]
    assert msgs and "3 point(s)" in msgs[0] and "6, 8, 10" in msgs[0]
    assert sum(len(r.points) for r in sc.rooms) + sc.unassigned_points == len(v) - 3
    assert all(np.isfinite(r.points).all() for r in sc.rooms)
