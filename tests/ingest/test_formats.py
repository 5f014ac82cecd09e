"""The files real users hold: PCD (lidar SLAM), E57 (scanners) and meshes, written by other libraries."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from panav.errors import DataFormatError, InputError, MalformedRowsWarning

pypcd4 = pytest.importorskip("pypcd4")  # the test extra installs them: independent writers of each format
pye57 = pytest.importorskip("pye57")
trimesh = pytest.importorskip("trimesh")


@pytest.fixture(scope="module")
def floor(small_dataset):
    """The small building's unlabelled PLY as arrays: xyz float64 (N, 3) [m], rgb uint8 (N, 3)."""
    from panav.synth.conditions import read_cloud

    return read_cloud(small_dataset["ply"])


def _rooms(built):
    """(type, area m2 rounded to 1 m2) of every room found, sorted: what two copies of a floor must share."""
    return sorted((r.type, round(r.n_cells * built.bundle.grid.resolution ** 2)) for r in built.bundle.rooms)


def _same_rooms(a, b, *, area_tol=0.05):
    ra, rb = _rooms(a), _rooms(b)
    assert [t for t, _ in ra] == [t for t, _ in rb]
    for (_, x), (_, y) in zip(ra, rb):
        assert abs(x - y) <= max(1.0, area_tol * x)


def test_a_fast_lio_pcd_builds_the_same_rooms_as_the_ply(floor, small_auto_built, tmp_path):
    from panav.pipeline import BuildOptions, build_bundle

    xyz, rgb = floor
    intensity = (rgb.astype(np.float32).mean(axis=1) * 0.4 + 3.0).astype(np.float32)
    pc = pypcd4.PointCloud.from_xyzi_points(np.column_stack([xyz.astype(np.float32), intensity]))
    path = tmp_path / "scans.pcd"
    pc.save(str(path), encoding=pypcd4.Encoding.BINARY)
    built = build_bundle(path, BuildOptions(rooms="auto"))
    assert built.bundle.source.startswith("pcd:")
    assert built.n_points == len(xyz)
    _same_rooms(built, small_auto_built)
    assert built.bundle.scan["colour"] == "intensity"


@pytest.mark.parametrize("encoding", ["binary", "binary_compressed"])
def test_pcd_encodings_read_every_field(encoding, tmp_path):
    from panav.ingest.pcd import read_pcd

    rng = np.random.default_rng(3)
    xyz = rng.uniform(-5, 5, (500, 3)).astype(np.float32)
    rgb = rng.integers(0, 256, (500, 3))
    packed = pypcd4.PointCloud.encode_rgb(rgb)
    label = rng.integers(0, 4, 500).astype(np.uint32)
    pc = pypcd4.PointCloud.from_points([xyz[:, 0], xyz[:, 1], xyz[:, 2], packed, label],
                                       ("x", "y", "z", "rgb", "label"),
                                       (np.float32, np.float32, np.float32, np.float32, np.uint32))
    path = tmp_path / f"c_{encoding}.pcd"
    pc.save(str(path), encoding=pypcd4.Encoding(encoding))
    c = read_pcd(path)
    np.testing.assert_allclose(c.xyz, xyz, atol=1e-5)
    np.testing.assert_array_equal(c.rgb, rgb)
    np.testing.assert_array_equal(c.fields["label"], label)


def _pcd(path, header: str, body: bytes) -> None:
    path.write_bytes(header.encode() + body)


def test_an_ascii_pcd_as_pcl_writes_it(tmp_path):
    """PCL writes a packed float rgb in ascii as its uint32; x y z may come in any order."""
    from panav.ingest.pcd import read_pcd

    hdr = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS rgb z y x label\nSIZE 4 4 4 4 4\n"
           "TYPE F F F F U\nCOUNT 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n")
    rgb = (200 << 16) | (100 << 8) | 50
    _pcd(tmp_path / "p.pcd", hdr, f"{rgb} 3 2 1 7\n{0x0000ff} -1 -2 -3 0\n".encode())
    c = read_pcd(tmp_path / "p.pcd")
    np.testing.assert_allclose(c.xyz, [[1, 2, 3], [-3, -2, -1]])
    np.testing.assert_array_equal(c.rgb, [[200, 100, 50], [0, 0, 255]])
    np.testing.assert_array_equal(c.fields["label"], [7, 0])


def test_an_organised_pcd_skips_its_nan_pixels_and_applies_the_viewpoint(tmp_path):
    from panav.ingest.pcd import read_pcd

    pts = np.array([[1, 0, 0], [np.nan, np.nan, np.nan], [0, 2, 0], [0, 0, 3]], np.float32)
    hdr = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 2\n"
           "VIEWPOINT 10 20 0 0.7071068 0 0 0.7071068\nPOINTS 4\nDATA binary\n")
    _pcd(tmp_path / "o.pcd", hdr, pts.tobytes())
    c = read_pcd(tmp_path / "o.pcd")
    assert c.no_return == 1 and len(c.xyz) == 3
    np.testing.assert_allclose(c.xyz, [[10, 21, 0], [8, 20, 0], [10, 20, 3]], atol=1e-5)  # 90 deg about z, shifted
    assert any("VIEWPOINT" in n for n in c.notes) and any("no return" in n for n in c.notes)


def test_an_old_pcd_header_and_malformed_ascii_rows(tmp_path):
    from panav.ingest.pcd import read_pcd

    hdr = "# .PCD v.5 - Point Cloud Data file format\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n" \
          "WIDTH 4\nHEIGHT 1\nPOINTS 4\nDATA ascii\n"
    _pcd(tmp_path / "a.pcd", hdr, b"1 2 3 4\n1 2 oops 4\n5 6 7\n7 8 9 10\n")
    with pytest.warns(MalformedRowsWarning, match=r"skipped 2 malformed row\(s\) \(lines 10, 11\)"):
        c = read_pcd(tmp_path / "a.pcd")
    np.testing.assert_allclose(c.xyz, [[1, 2, 3], [7, 8, 9]])
    np.testing.assert_allclose(c.intensity, [4, 10])


@pytest.mark.parametrize("header, message", [
    ("VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA binary\n", "no x, y, z"),
    ("VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA binary\n", "SIZE lists 2"),
    ("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA zip\n", "DATA 'zip'"),
    ("ply\nformat ascii 1.0\n", "not a PCD"),
])
def test_a_broken_pcd_header_is_one_clear_error(header, message, tmp_path):
    from panav.ingest.pcd import read_pcd

    _pcd(tmp_path / "b.pcd", header, b"\0" * 12)
    with pytest.raises(DataFormatError, match=message):
        read_pcd(tmp_path / "b.pcd")


def test_a_corrupt_compressed_pcd_is_refused(tmp_path):
    from panav.ingest.pcd import read_pcd

    hdr = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 2\nDATA binary_compressed\n"
    _pcd(tmp_path / "c.pcd", hdr, np.array([5, 24], np.uint32).tobytes() + b"\xff\xff\xff\xff\xff")
    with pytest.raises(DataFormatError, match="does not decompress"):
        read_pcd(tmp_path / "c.pcd")


def _quat(yaw):
    return np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])


def test_an_e57_of_two_posed_scans_builds_the_same_rooms_as_the_ply(floor, small_auto_built, tmp_path):
    """Each scan stored in its own sensor frame with a pose: the reader puts both back in the file's frame."""
    from panav.pipeline import BuildOptions, build_bundle

    xyz, rgb = floor
    half = xyz[:, 0] < np.median(xyz[:, 0])
    path = tmp_path / "site.e57"
    e = pye57.E57(str(path), mode="w")
    for k, (sel, yaw, t) in enumerate(((half, 0.7, np.array([3.0, -2.0, 1.0])),
                                       (~half, -1.2, np.array([-4.0, 5.0, 0.5])))):
        c, s = np.cos(yaw), np.sin(yaw)
        R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        local = (xyz[sel] - t) @ R  # file = R @ local + t
        data = {"cartesianX": local[:, 0], "cartesianY": local[:, 1], "cartesianZ": local[:, 2],
                "colorRed": rgb[sel, 0], "colorGreen": rgb[sel, 1], "colorBlue": rgb[sel, 2],
                "intensity": rgb[sel].mean(axis=1) / 255.0}
        e.write_scan_raw(data, rotation=_quat(yaw), translation=t, name=f"scan {k}")
    e.close()
    with pytest.warns(Warning, match="2 scans merged"):
        built = build_bundle(path, BuildOptions(rooms="auto"))
    assert built.n_points == len(xyz)
    _same_rooms(built, small_auto_built)
    assert built.bundle.scan["colour"] == "rgb"


def test_e57_invalid_points_are_skipped_and_counted(tmp_path):
    from panav.ingest.e57 import read_e57

    path = tmp_path / "s.e57"
    e = pye57.E57(str(path), mode="w")
    x = np.arange(6, dtype=np.float64)
    e.write_scan_raw({"cartesianX": x, "cartesianY": x, "cartesianZ": x,
                      "cartesianInvalidState": np.array([0, 2, 0, 1, 0, 0], np.int8)})
    e.close()
    c = read_e57(path)
    assert len(c.xyz) == 4 and c.no_return == 2
    np.testing.assert_allclose(c.xyz[:, 0], [0, 2, 4, 5])


def _office_mesh():
    """Two 6 x 5 m rooms either side of a 2 m corridor, each with a 0.9 m door under a lintel, walls
    2.6 m high under a ceiling."""
    boxes = [trimesh.creation.box((12.0, 12.0, 0.02), trimesh.transformations.translation_matrix((6, 6, -0.01)))]

    boxes.append(trimesh.creation.box((12.0, 12.0, 0.02), trimesh.transformations.translation_matrix((6, 6, 2.61))))

    def wall(x0, y0, x1, y1, z0=0.0):
        c = ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + 2.6) / 2)
        boxes.append(trimesh.creation.box((max(x1 - x0, 0.1), max(y1 - y0, 0.1), 2.6 - z0),
                                          trimesh.transformations.translation_matrix(c)))

    for y in (0.0, 12.0):  # outer walls
        wall(0, y, 12, y)
    for x in (0.0, 12.0):
        wall(x, 0, x, 12)
    for y in (5.0, 7.0):  # corridor walls with a door into each room
        wall(0, y, 2.0, y)
        wall(2.9, y, 8.0, y)
        wall(8.9, y, 12, y)
        wall(2.0, y, 2.9, y, z0=2.05)  # lintels over the doors
        wall(8.0, y, 8.9, y, z0=2.05)
    for x in (6.0,):  # a wall between the rooms on each side
        wall(x, 0, x, 5)
        wall(x, 7, x, 12)
    mesh = trimesh.util.concatenate(boxes)
    mesh.visual.vertex_colors = np.tile([180, 160, 140, 255], (len(mesh.vertices), 1))
    return mesh


def test_an_obj_mesh_is_sampled_by_area_not_read_as_vertices(tmp_path):
    from panav.ingest.scan import scan_format
    from panav.pipeline import BuildOptions, build_bundle

    mesh = _office_mesh()
    obj = tmp_path / "office.obj"
    mesh.export(obj)
    ply = tmp_path / "office_mesh.ply"
    mesh.export(ply)
    assert scan_format(ply) == "mesh" and scan_format(obj) == "mesh"
    # the reference: the same surfaces sampled by trimesh's own sampler, saved as a plain cloud; 4 cm cells (the
    # mesh is sampled at half the cell: 2 cm apart, as a scanner's cloud)
    from panav.maps.metric import MapParams

    opts = BuildOptions(rooms="auto", maps=MapParams(resolution=0.04))
    pts, _ = trimesh.sample.sample_surface(mesh, 300_000, seed=1)
    cloud = tmp_path / "office_cloud.ply"
    trimesh.PointCloud(pts).export(cloud)
    ref = build_bundle(cloud, opts)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        built = build_bundle(obj, opts)
    assert any("sampled into" in str(w.message) for w in seen)
    assert built.n_points > 100 * len(mesh.vertices)  # surfaces, not vertices
    _same_rooms(built, ref, area_tol=0.08)
    assert sum(r.type != "hallway" for r in built.bundle.rooms) == 4
    # the PLY with faces is the same mesh: sampled the same way (the draw is seeded), point for point
    from panav.ingest.mesh import read_mesh

    a, b = read_mesh(obj, spacing_m=0.05), read_mesh(ply, spacing_m=0.05)  # coarser than the build: the same draw
    assert len(a.xyz) == len(b.xyz) and np.allclose(np.sort(a.xyz[:, 2]), np.sort(b.xyz[:, 2]), atol=1e-4)


def test_a_y_up_gltf_is_turned_z_up(tmp_path):
    from panav.ingest.mesh import read_mesh

    mesh = _office_mesh()
    mesh.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0)))  # z-up -> y-up
    path = tmp_path / "office.glb"
    mesh.export(path)
    c = read_mesh(path, spacing_m=0.05)
    assert any("Y-up" in n for n in c.notes)
    lo, hi = c.xyz.min(axis=0), c.xyz.max(axis=0)
    np.testing.assert_allclose(hi - lo, [12.1, 12.1, 2.64], atol=0.06)


def test_the_unknown_format_error_names_every_format(tmp_path):
    from panav.ingest import detect_format

    (tmp_path / "scan.xyz").write_text("1 2 3\n")
    with pytest.raises(InputError) as err:
        detect_format(tmp_path / "scan.xyz")
    text = f"{err.value.message} {err.value.hint}"
    for word in (".ply", ".las", ".laz", ".pcd", ".e57", ".obj", ".glb", ".mat", ".yaml", "S3DIS"):
        assert word in text


def test_a_pcd_goes_build_plan_export_on_the_command_line(floor, tmp_path, capsys):
    import json

    from panav.cli import main

    xyz, rgb = floor
    intensity = rgb.astype(np.float32).mean(axis=1)
    pc = pypcd4.PointCloud.from_xyzi_points(np.column_stack([xyz.astype(np.float32), intensity]))
    pc.save(str(tmp_path / "lio.pcd"), encoding=pypcd4.Encoding.BINARY_COMPRESSED)
    assert main(["build", str(tmp_path / "lio.pcd"), "--rooms", "auto", "-o", str(tmp_path / "MAP")]) == 0
    scene = json.loads((tmp_path / "MAP" / "scene.json").read_text())
    rooms = [r["name"] for r in scene["rooms"] if r["type"] != "hallway"]
    assert main(["plan", str(tmp_path / "MAP"), "--start", rooms[0], "--goal", rooms[-1], "--selector",
                 "privacy-path", "-o", str(tmp_path / "PLAN")]) == 0
    assert main(["export", "nav2", str(tmp_path / "MAP"), "--plan", str(tmp_path / "PLAN" / "plan.json"),
                 "-o", str(tmp_path / "NAV2")]) == 0
    assert json.loads((tmp_path / "NAV2" / "waypoints.json").read_text())["poses"]
    capsys.readouterr()
