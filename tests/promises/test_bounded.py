"""Promise: bounded work. A small input never takes more than a few seconds or a gigabyte beyond what its
declared content needs; a declared content past the memory the machine, the process's limit (``ulimit -v``) or
its control group leaves is refused before it is read, with exit 2 and one line (issue 29, items 7-12).

Each case runs the real command in a child process under an address-space limit and a time limit, so a reader
that allocates what a header merely claims fails the test instead of the machine."""
from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
import zlib
import struct

import numpy as np
import pytest

limit_bytes = 3 * 1024 ** 3  # [bytes] the child's address space: panav and numba's code map about 1.5 GB
limit_s = 60  # [s] a whole command on a small input


def run_limited(*args, mem_bytes: int = limit_bytes, timeout_s: float = limit_s, cwd=None):
    """``panav ARGS`` in a child process under RLIMIT_AS = ``mem_bytes``: (exit code, stderr, seconds)."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (mem_bytes, mem_bytes))

    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "panav", "-q", *map(str, args)], capture_output=True, text=True,
                       timeout=timeout_s, preexec_fn=limit, cwd=cwd, env=env)
    return r.returncode, r.stderr, time.monotonic() - t0


def one_line_exit_2(code, err):
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning:")]
    assert code == 2, err
    assert lines and lines[0].startswith("error:") and len(lines) <= 2, err
    assert "internal error" not in err and "Traceback" not in err and "ran out of memory" not in err, err


def test_a_pcd_header_claiming_two_million_numbers_a_point_is_refused(tmp_path):
    p = tmp_path / "c.pcd"
    p.write_bytes(b"VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 2000000\nWIDTH 1\nHEIGHT 1\n"
                  b"POINTS 1\nDATA ascii\n1 2 3\n")
    code, err, s = run_limited("build", p, "--rooms", "auto", "-o", tmp_path / "m")
    one_line_exit_2(code, err)
    assert "COUNT" in err and s < 20


def test_a_compressed_pcd_claiming_more_than_lzf_can_unpack_is_refused(tmp_path):
    p = tmp_path / "z.pcd"
    n = 200_000_000  # 2.4 GB of x y z claimed by a file of a few hundred bytes
    head = (f"VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\nPOINTS {n}\n"
            "DATA binary_compressed\n").encode()
    p.write_bytes(head + struct.pack("<II", 100, n * 12) + b"\0" * 100)
    code, err, s = run_limited("build", p, "--rooms", "auto", "-o", tmp_path / "m")
    one_line_exit_2(code, err)
    assert "LZF" in err and s < 20


def _png(path, w: int, h: int) -> None:
    """A valid grey PNG of w x h, all white, a few hundred KB (its rows compress to nothing; run-length deflate
    makes it 3x faster than the default strategy)."""
    z = zlib.compressobj(6, zlib.DEFLATED, 15, 9, zlib.Z_RLE)
    row = b"\0" + b"\xff" * w
    raw = b"".join(z.compress(row) for _ in range(h)) + z.flush()

    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
                     + chunk(b"IDAT", raw) + chunk(b"IEND", b""))


@pytest.mark.parametrize("side", [10_000, 19_999])
def test_a_small_png_of_a_huge_map_is_refused_before_it_is_decoded(small_mapdir, tmp_path, side):
    import shutil

    _png(tmp_path / "map.png", side, side)
    assert (tmp_path / "map.png").stat().st_size < 2_000_000
    (tmp_path / "map.yaml").write_text("image: map.png\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                                       "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    code, err, s = run_limited("build", tmp_path / "map.yaml", "-o", tmp_path / "m")
    one_line_exit_2(code, err)
    assert f"{side:,} x {side:,}" in err and ("GB" in err or "building's floor" in err) and s < 30
    m = tmp_path / "bundle"
    shutil.copytree(small_mapdir, m)
    code, err, _ = run_limited("align", m, "--to", tmp_path / "map.yaml")  # align's loader: by the memory left
    one_line_exit_2(code, err)
    assert f"{side:,} x {side:,}" in err and "GB" in err


def test_yaml_files_are_bounded_by_what_they_may_hold(tmp_path):
    big = tmp_path / "map.yaml"
    big.write_text("image: map.png\nresolution: 0.05\n" + "# " + "x" * 10_000_000 + "\n")
    code, err, s = run_limited("build", big, "-o", tmp_path / "m")
    one_line_exit_2(code, err)
    assert "at most" in err and s < 20
    rooms = tmp_path / "rooms.yaml"
    rooms.write_text("rooms:\n" + "".join(f"- name: r{i}\n  polygon: [[0, 0], [1, 0], [1, 1]]\n"
                                          for i in range(120_000)))
    assert rooms.stat().st_size > 4 * 1024 ** 2
    cloud = tmp_path / "c.ply"
    cloud.write_text("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                     "property float z\nend_header\n0 0 0\n")
    code, err, s = run_limited("build", cloud, "--rooms", rooms, "-o", tmp_path / "m2")
    one_line_exit_2(code, err)
    assert "MB" in err and s < 20


def test_a_huge_room_id_is_a_label_not_a_count(tmp_path):
    """A per-point room field is a set of labels: one value of 3e9 is one room (named by it), not 3e9 rooms."""
    import warnings

    from panav.ingest.scan import load_scan

    rng = np.random.default_rng(0)
    xyz = rng.uniform(0, 5, (2000, 3)).astype(np.float32)
    label = np.where(xyz[:, 0] < 2.5, 3_000_000_000, 7).astype(np.uint32)
    rec = np.empty(len(xyz), [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("room_id", "<u4")])
    rec["x"], rec["y"], rec["z"], rec["room_id"] = xyz[:, 0], xyz[:, 1], xyz[:, 2], label
    p = tmp_path / "l.pcd"
    p.write_bytes(f"VERSION .7\nFIELDS x y z room_id\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH {len(rec)}\n"
                  f"HEIGHT 1\nPOINTS {len(rec)}\nDATA binary\n".encode() + rec.tobytes())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scan(p)
    assert sorted(r.name for r in scene.rooms) == ["room_3000000001", "room_8"]
    assert sum(len(r.points) for r in scene.rooms) == 2000


def test_a_tiny_mesh_with_far_coordinates_is_refused_at_once(tmp_path):
    p = tmp_path / "far.obj"
    p.write_text("v 0 0 0\nv 1e15 0 0\nv 0 1e15 0\nv 1e15 1e15 0\nf 1 2 3\nf 2 4 3\n")
    code, err, s = run_limited("build", p, "--rooms", "auto", "-o", tmp_path / "m")
    one_line_exit_2(code, err)
    assert "no face" in err and s < 20


def test_a_grid_past_the_process_limit_is_refused_naming_it(small_dataset, tmp_path):
    code, err, s = run_limited("build", small_dataset["s3dis"], "--resolution", "0.002", "-o", tmp_path / "m")
    one_line_exit_2(code, err)
    assert "ulimit" in err and "--resolution" in err
    code, err, s = run_limited("synth", tmp_path / "d", "--spacing", "0.0001")
    one_line_exit_2(code, err)
    assert "--spacing" in err and s < 20


def test_a_map_larger_than_any_floor_is_refused_from_its_header(tmp_path, cli):
    """Without any memory limit: a 120 KB PNG of 10,000 x 10,000 cells (500 x 500 m) is refused before it is
    decoded (it took 588 s and 11.9 GB to build as one room)."""
    _png(tmp_path / "map.png", 10_000, 10_000)
    (tmp_path / "map.yaml").write_text("image: map.png\nresolution: 0.05\norigin: [0, 0, 0]\n")
    t0 = time.monotonic()
    code, _, err = cli("-q", "build", tmp_path / "map.yaml", "-o", tmp_path / "m")
    assert code == 2 and "crop the map" in err and time.monotonic() - t0 < 10, err


def test_under_an_address_space_limit_pyarrow_allocates_so_that_a_failure_raises():
    """jemalloc's and mimalloc's reservations failed inside pyarrow under ulimit -v and aborted the process (the
    fuzzer's worker died on a PCD one run in two); under a limit panav's readers switch it to the system allocator."""
    import subprocess
    import sys

    probe = ("import resource, pyarrow as pa\n"
             "from panav._limits import fit_arrow_to_limits\n"
             "before = pa.default_memory_pool().backend_name\n"
             "fit_arrow_to_limits(); free = pa.default_memory_pool().backend_name\n"
             "resource.setrlimit(resource.RLIMIT_AS, (1 << 40, resource.RLIM_INFINITY))\n"
             "fit_arrow_to_limits(); print(before, free, pa.default_memory_pool().backend_name)\n")
    before, free, limited = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                                           check=True).stdout.split()
    assert free == before  # no limit: pyarrow's own pool is left as it is
    assert limited == "system"
