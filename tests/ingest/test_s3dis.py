"""S3DIS folder loader: areas, rooms, room file vs Annotations, cache, bad input."""
from __future__ import annotations

import os
import shutil
import stat
import warnings

import numpy as np
import pytest

from panav.errors import EmptyDataError, InputError, MalformedRowsWarning
from panav.ingest import S3DIS_CLASSES, load_room, load_s3dis, load_scene


def _sorted_points(room):
    p = room.points
    return p[np.lexsort(p.T[::-1])]


def test_area_loads_every_room_with_classes(small_dataset):
    scene = load_s3dis(small_dataset["s3dis"])
    truth = small_dataset["truth_data"]
    assert scene.name == "Area_1"
    assert [r.name for r in scene.rooms] == sorted(r["name"] for r in truth["rooms"])
    assert {r.type for r in scene.rooms} == {r["type"] for r in truth["rooms"]}
    assert scene.n_points == small_dataset["points"]
    for r in scene.rooms:
        assert r.points.dtype == np.float32 and r.colors.dtype == np.uint8
        assert r.labels is not None and set(np.unique(r.labels)) <= set(range(len(S3DIS_CLASSES)))


def test_room_file_and_annotations_give_the_same_points(small_dataset):
    room_dir = os.path.join(small_dataset["s3dis"], "office_1")
    a, _ = load_room(room_dir, source="annotations", cache=False)
    b, _ = load_room(room_dir, source="room", cache=False)
    assert b.labels is None
    np.testing.assert_array_equal(_sorted_points(a), _sorted_points(b))


def test_single_room_folder_is_a_scene_of_one_room(small_dataset):
    scene = load_scene(os.path.join(small_dataset["s3dis"], "WC_1"))
    assert [r.name for r in scene.rooms] == ["WC_1"]


def test_cache_is_outside_the_dataset_and_invalidated_by_mtime(small_dataset, tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("PANAV_CACHE_DIR", str(cache))
    area = tmp_path / "Area_9"
    shutil.copytree(small_dataset["s3dis"], area)
    for root, dirs, files in os.walk(area):  # the dataset is read-only
        for f in files:
            os.chmod(os.path.join(root, f), stat.S_IRUSR)
    first = load_s3dis(area)
    entries = list((cache / "s3dis").glob("*.npz"))
    assert len(entries) == len(first.rooms)
    assert not any(p.name.endswith(".npz") for _, _, fs in os.walk(area) for p in map(lambda f: __import__("pathlib").Path(f), fs))
    again = load_s3dis(area)
    np.testing.assert_array_equal(again.rooms[0].points, first.rooms[0].points)
    # change one file: its room is parsed again and the change is seen
    f = area / "office_1" / "Annotations" / "floor_1.txt"
    os.chmod(f, stat.S_IRUSR | stat.S_IWUSR)
    f.write_text("1 2 3 4 5 6\n")
    changed = load_s3dis(area)
    assert len(list((cache / "s3dis").glob("*.npz"))) == len(first.rooms) + 1
    office = next(r for r in changed.rooms if r.name == "office_1")
    assert office.n_points < next(r for r in first.rooms if r.name == "office_1").n_points


def test_corrupt_cache_entry_is_ignored_and_rewritten(small_dataset, tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("PANAV_CACHE_DIR", str(cache))
    room = os.path.join(small_dataset["s3dis"], "WC_1")
    a, _ = load_room(room)
    (entry,) = list((cache / "s3dis").glob("*.npz"))
    entry.write_bytes(b"not an npz")
    b, _ = load_room(room)
    np.testing.assert_array_equal(a.points, b.points)
    assert entry.stat().st_size > 100


def test_malformed_rows_warn_with_file_and_line_even_from_cache(small_dataset, tmp_path):
    area = tmp_path / "Area_2"
    shutil.copytree(small_dataset["s3dis"], area)
    f = area / "WC_1" / "Annotations" / "floor_1.txt"
    lines = f.read_text().splitlines()
    lines[4] = "1.0 2.0 three 1 2 3"
    f.write_text("\n".join(lines) + "\n")
    for attempt in range(2):  # second time from the cache
        with pytest.warns(MalformedRowsWarning, match=r"floor_1\.txt: skipped 1 malformed row \(line 5\)"):
            scene = load_s3dis(area)
        assert scene.malformed_rows == 1


def test_non_room_entries_are_ignored(small_dataset, tmp_path):
    area = tmp_path / "Area_3"
    shutil.copytree(small_dataset["s3dis"], area)
    (area / ".DS_Store").write_bytes(b"\0\0")
    (area / "Icon\r").write_bytes(b"")
    (area / "notes").mkdir()
    assert len(load_s3dis(area).rooms) == len(small_dataset["truth_data"]["rooms"])


def test_bad_paths(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_scene(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(EmptyDataError, match="no S3DIS rooms"):
        load_s3dis(tmp_path / "empty")
    root = tmp_path / "Stanford3dDataset_v1.2_Aligned_Version"
    (root / "Area_1").mkdir(parents=True)
    with pytest.raises(EmptyDataError) as e:
        load_s3dis(root)
    assert "Area_1" in str(e.value)


def test_room_with_no_valid_rows_is_an_error(tmp_path):
    room = tmp_path / "Area_1" / "office_1"
    (room / "Annotations").mkdir(parents=True)
    (room / "Annotations" / "floor_1.txt").write_text("bad\nrows\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(EmptyDataError, match="office_1 has no valid rows"):
            load_s3dis(tmp_path / "Area_1")
