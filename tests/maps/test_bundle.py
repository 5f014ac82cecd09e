"""The map bundle: round trip, scene.json, damaged folders, atomic writes."""
from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from panav import render
from panav.errors import DataFormatError, InputError
from panav.maps import MapBundle, load_bundle, save_bundle


def test_round_trip_gives_the_same_arrays(small_coarse_built, small_mapdir):
    small_maps = small_coarse_built.bundle.maps
    b = load_bundle(small_mapdir)
    m = b.maps
    for k in ("top_view", "traversable", "room_id"):
        np.testing.assert_array_equal(getattr(m, k), getattr(small_maps, k))
    np.testing.assert_array_equal(np.isnan(m.height), np.isnan(small_maps.height))
    np.testing.assert_array_equal(m.height[~np.isnan(m.height)], small_maps.height[~np.isnan(small_maps.height)])
    assert m.grid == small_maps.grid and m.floor_z == pytest.approx(small_maps.floor_z, abs=1e-5)
    assert [r.name for r in m.rooms] == [r.name for r in small_maps.rooms]
    assert [r.center_cell for r in m.rooms] == [r.center_cell for r in small_maps.rooms]


def test_scene_json_and_pictures(small_mapdir, small_coarse_built):
    small_maps = small_coarse_built.bundle.maps
    d = json.loads((small_mapdir / "scene.json").read_text())
    assert {"version", "source", "floor_z", "grid", "rooms", "edges"} <= set(d)
    assert d["grid"]["shape"] == list(small_maps.grid.shape) and len(d["grid"]["origin_m"]) == 2
    assert {"name", "type", "id", "center_m", "center_cell", "bbox_m"} <= set(d["rooms"][0])
    for name in ("top_view.png", "traversable.png", "rooms.png"):
        with Image.open(small_mapdir / name) as im:
            assert im.mode == "RGB" and max(im.size) <= 2048
    with np.load(small_mapdir / "maps.npz") as z:
        assert z["top_view"].shape == small_maps.grid.shape + (3,) and z["traversable"].dtype == bool


def test_a_layer_deflate_would_not_shrink_is_stored_and_reads_back_the_same(tmp_path, small_built):
    import dataclasses
    import zipfile

    m = small_built.bundle.maps
    noisy = np.random.default_rng(0).integers(0, 256, m.top_view.shape, dtype=np.uint8)  # a photograph's speckle
    bundle = dataclasses.replace(small_built.bundle, maps=dataclasses.replace(m, top_view=noisy))
    save_bundle(bundle, tmp_path / "b", pictures=False)
    with zipfile.ZipFile(tmp_path / "b" / "maps.npz") as zf:
        kind = {i.filename: i.compress_type for i in zf.infolist()}
    assert kind["top_view.npy"] == zipfile.ZIP_STORED
    assert kind["traversable.npy"] == kind["room_id.npy"] == kind["height.npy"] == zipfile.ZIP_DEFLATED
    np.testing.assert_array_equal(load_bundle(tmp_path / "b").maps.top_view, noisy)
    save_bundle(small_built.bundle, tmp_path / "c", pictures=False)  # the drawn building's flat colours deflate
    with zipfile.ZipFile(tmp_path / "c" / "maps.npz") as zf:
        assert zf.getinfo("top_view.npy").compress_type == zipfile.ZIP_DEFLATED


def test_not_a_bundle_and_damaged_bundle(tmp_path, small_mapdir):
    with pytest.raises(InputError, match="not a panav map folder"):
        load_bundle(tmp_path)
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(small_mapdir, bad)
    d = json.loads((bad / "scene.json").read_text())
    d["grid"]["shape"] = [5, 5]
    (bad / "scene.json").write_text(json.dumps(d))
    with pytest.raises(DataFormatError, match="damaged"):
        load_bundle(bad)


def test_failed_save_leaves_the_old_bundle_and_no_temporaries(tmp_path, small_maps, monkeypatch):
    target = tmp_path / "m"
    save_bundle(MapBundle(small_maps, source="first"), target)

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(render, "save_png", boom)
    with pytest.raises(RuntimeError):
        save_bundle(MapBundle(small_maps, source="second"), target)
    assert load_bundle(target).source == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m"]
