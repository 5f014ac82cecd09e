"""The cache (LRU cap, content-checked keys, info/clear), the first-run notice, and the README's command summary."""
from __future__ import annotations

import os
import time
from pathlib import Path


from panav.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_cache_is_pruned_least_recently_used_first(tmp_path, monkeypatch):
    from panav._io import cache_dir, cache_entries, prune_cache

    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "c"))
    folder = cache_dir("s3dis")
    for i in range(5):
        f = folder / f"{i}.npz"
        f.write_bytes(b"x" * 1000)
        os.utime(f, (time.time() - 100 + i, time.time() - 100 + i))  # 0 is the oldest
    monkeypatch.setenv("PANAV_CACHE_MAX", "2.5K")
    removed, freed = prune_cache()
    assert removed == 3 and freed == 3000
    assert sorted(p.name for p, _, _ in cache_entries()) == ["3.npz", "4.npz"]


def test_a_cached_room_is_reparsed_when_its_content_changes(small_dataset, tmp_path, monkeypatch):
    import shutil

    from panav.ingest import load_scene

    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "c"))
    area = tmp_path / "Area_1"
    shutil.copytree(small_dataset["s3dis"], area)
    load_scene(area)
    room = sorted(p for p in area.iterdir() if p.is_dir())[0]
    f = sorted((room / "Annotations").iterdir())[0]  # what is read when annotations exist
    st = f.stat()
    data = bytearray(f.read_bytes())
    first = data.index(b" ")
    data[first - 1:first] = b"9" if data[first - 1:first] != b"9" else b"8"  # same size, other content
    f.write_bytes(bytes(data))
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))  # and the same mtime
    r = next(r for r in load_scene(area).rooms if r.name == room.name)
    assert r.n_points > 0
    key_files = list((tmp_path / "c" / "s3dis").iterdir())
    assert len(key_files) > len([p for p in area.iterdir() if p.is_dir()])  # a new entry for the changed room


def test_cache_info_and_clear(small_dataset, tmp_path, monkeypatch, capsys):
    import json

    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "c"))
    assert main(["build", small_dataset["s3dis"], "-o", str(tmp_path / "m")]) == 0
    capsys.readouterr()
    assert main(["cache", "info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["kinds"]["s3dis"]["files"] > 0 and info["max_bytes"] == 2 * 1024 ** 3
    assert main(["cache", "clear"]) == 0
    assert "removed" in capsys.readouterr().out
    assert main(["cache", "info", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["bytes"] == 0
    assert main(["cache", "clear", "--kind", "everything"]) == 2


def test_the_first_run_says_it_is_compiling(small_mapdir, tmp_path, capsys, monkeypatch):
    import panav._warm as warm

    monkeypatch.setattr(warm, "needs_compile", lambda: True)
    assert main(["plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(tmp_path / "p")]) == 0
    assert "compiling panav's kernels (first run only" in capsys.readouterr().err
    monkeypatch.setattr(warm, "needs_compile", lambda: False)
    assert main(["plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(tmp_path / "p")]) == 0
    assert "compiling" not in capsys.readouterr().err
