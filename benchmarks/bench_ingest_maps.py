"""Issue 2: TXT ingest speed, map building speed (vs a per-point Python loop) and memory."""
from __future__ import annotations

import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from common import SPEED_ARCHETYPE, Result, best_of, scene

BIG = ("area5a", 0.027)  # about 10 million points


def bench_ingest() -> list[Result]:
    from panav.ingest import load_s3dis
    from panav.synth import generate_building, write_s3dis

    b = generate_building("area4", archetype=SPEED_ARCHETYPE, seed=3, spacing_m=0.025)
    with tempfile.TemporaryDirectory() as tmp:
        area = write_s3dis(b, tmp, annotations=False)
        n = b.n_points
        nbytes = sum(p.stat().st_size for p in Path(area).rglob("*.txt"))
        t = best_of(lambda: load_s3dis(area, source="room", cache=False), repeat=3)
        # baseline in the same run: numpy's own text reader on the same files
        files = sorted(Path(area).glob("*/*.txt"))
        sub = files[: max(1, len(files) // 8)]
        sub_n = 0
        t0 = time.perf_counter()
        for f in sub:
            sub_n += len(np.loadtxt(f, dtype=np.float32))
        t_np = (time.perf_counter() - t0) * n / sub_n
        t_cache = best_of(lambda: load_s3dis(area, source="room"), repeat=2)  # first call fills the cache
        t_cache = best_of(lambda: load_s3dis(area, source="room"), repeat=3)
    rate = n / t / 1e6
    return [
        Result(2, "ingest S3DIS txt", round(rate, 2), "Mpts/s", ">= 5 Mpts/s", rate >= 5.0,
               baseline="numpy.loadtxt on the same files", ratio=round(t_np / t, 1),
               details={"points": n, "MB": round(nbytes / 1e6, 1), "seconds": round(t, 3),
                        "cached_seconds": round(t_cache, 3), "loadtxt_seconds_scaled": round(t_np, 2)}),
    ]


def _python_loop_top_view(points, colors, grid, floor_z, cut):
    """The naive baseline: one Python iteration per point over the loaded arrays (benchmark only)."""
    H, W = grid.shape
    ox, oy = grid.origin_m
    res = grid.resolution
    zmax = np.full((H, W), -np.inf, np.float32)
    top = np.zeros((H, W, 3), np.uint8)
    for p, c in zip(points, colors):
        h = p[2] - floor_z
        if h >= cut:
            continue
        col = int((p[0] - ox) / res)
        row = H - 1 - int((p[1] - oy) / res)
        if h > zmax[row, col]:
            zmax[row, col] = h
            top[row, col] = c
    return top


def _python_list_loop_top_view(cell, h, rgb, n_cells, cut):
    """A tighter loop over plain lists, cells precomputed (reported for reference)."""
    best = [-1e9] * n_cells
    top = [None] * n_cells
    for c, z, col in zip(cell, h, rgb):
        if z < cut and z > best[c]:
            best[c] = z
            top[c] = col
    return top


def bench_maps() -> list[Result]:
    from panav.maps import build_maps

    sc = scene(*BIG)
    n = sc.n_points
    build_maps(sc)  # warm-up
    t = best_of(lambda: build_maps(sc), repeat=3)
    m = build_maps(sc)
    # baseline: a plain per-point Python loop doing only the top view, on a subsample, scaled
    pts = np.concatenate([r.points for r in sc.rooms])
    rgb = np.concatenate([r.colors for r in sc.rooms])
    rng = np.random.default_rng(0)
    idx = np.sort(rng.choice(n, 200_000, replace=False))
    g = m.grid
    t0 = time.perf_counter()
    _python_loop_top_view(pts[idx], rgb[idx], g, m.floor_z, 1.5)
    t_loop = (time.perf_counter() - t0) * n / len(idx)
    r, c = g.world_to_cell(pts[idx, 0], pts[idx, 1])
    cell, h, cols = (r * g.width + c).tolist(), (pts[idx, 2] - m.floor_z).tolist(), [tuple(v) for v in rgb[idx].tolist()]
    t0 = time.perf_counter()
    _python_list_loop_top_view(cell, h, cols, g.width * g.height, 1.5)
    t_list = (time.perf_counter() - t0) * n / len(idx)
    # memory: the input arrays plus the peak of what build_maps allocates
    ref = n * 6 * 4  # float32 xyz + rgb
    held = sum(r.points.nbytes + r.colors.nbytes + (r.labels.nbytes if r.labels is not None else 0) for r in sc.rooms)
    tracemalloc.start()
    build_maps(sc)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    mem_ratio = (held + peak) / ref
    return [
        Result(2, "maps, 10 M points", round(t, 3), "s", "< 3 s", t < 3.0,
               details={"points": n, "grid": list(g.shape), "resolution_m": g.resolution}),
        Result(2, "maps vs Python loop", round(t_loop / t, 1), "x", ">= 50x", t_loop / t >= 50,
               baseline="per-point Python loop over the arrays (top view only, 200k subsample, scaled)",
               ratio=round(t_loop / t, 1),
               details={"loop_seconds_scaled": round(t_loop, 2), "loop_us_per_point": round(t_loop / n * 1e6, 3),
                        "list_loop_seconds_scaled": round(t_list, 2), "ratio_vs_list_loop": round(t_list / t, 1)}),
        Result(2, "maps peak memory", round(mem_ratio, 2), "x input", "< 2.5x float32 xyz+rgb", mem_ratio < 2.5,
               baseline="size of float32 xyz+rgb", ratio=round(mem_ratio, 2),
               details={"reference_MB": round(ref / 1e6), "input_held_MB": round(held / 1e6),
                        "build_peak_MB": round(peak / 1e6)}),
    ]




def _bare_parse_seconds(files: list[Path]) -> float:
    """The floor: pyarrow's CSV reader on the same files, nothing else (6 float columns, space separated)."""
    import pyarrow as pa
    from pyarrow import csv

    opts = csv.ReadOptions(autogenerate_column_names=True, use_threads=True, block_size=1 << 24)
    parse = csv.ParseOptions(delimiter=" ")
    conv = csv.ConvertOptions(column_types={f"f{i}": pa.float32() for i in range(6)})
    t0 = time.perf_counter()
    for f in files:
        csv.read_csv(f, read_options=opts, parse_options=parse, convert_options=conv)
    return time.perf_counter() - t0


def bench_build() -> list[Result]:
    """The whole `panav build` (cold cache: parse, cache writes, maps, topology, bundle) vs a bare pyarrow parse."""
    import os

    from panav.cli import main
    from panav.synth import generate_building, write_s3dis

    b = generate_building("area4", archetype=SPEED_ARCHETYPE, seed=3, spacing_m=0.025)
    with tempfile.TemporaryDirectory() as tmp:
        area = write_s3dis(b, Path(tmp) / "data")
        files = sorted(Path(area).glob("*/Annotations/*.txt"))
        _bare_parse_seconds(files[:3])
        t_parse = min(_bare_parse_seconds(files) for _ in range(2))
        times = []
        for k in range(2):
            os.environ["PANAV_CACHE_DIR"] = str(Path(tmp) / f"cache{k}")  # cold: nothing parsed yet
            t0 = time.perf_counter()
            assert main(["-q", "build", str(area), "-o", str(Path(tmp) / f"m{k}")]) == 0
            times.append(time.perf_counter() - t0)
        t_build = min(times)
    ratio = t_build / t_parse
    return [Result(14, f"panav build, {b.n_points / 1e6:.1f} M points, cold cache", round(t_build, 2), "s",
                   "<= 3x a bare pyarrow parse", ratio <= 3.0, baseline="pyarrow.csv.read_csv of the same files",
                   ratio=round(ratio, 2), details={"parse_s": round(t_parse, 2), "points": b.n_points})]


BENCHES = [bench_ingest, bench_maps, bench_build]
