"""Issue 18: start-up. ``panav --help`` and ``panav info`` as whole processes, and the whole ``panav build``
process on a 9 M-point building against a bare pyarrow parse of the same files (warm compile cache)."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import SPEED_ARCHETYPE, Result

START_TARGET_S = 0.3  # [s] panav --help, panav info
BUILD_TARGET_X = 3.0  # the whole build process, in bare pyarrow parses of the same files


def _panav() -> list[str]:
    exe = Path(sys.executable).with_name("panav")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "panav"]


def _process_s(cmd: list[str], *, repeat: int = 5, env=None) -> float:
    """Best wall time [s] of ``repeat`` runs of a whole process (start-up, imports, work, exit)."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        best = min(best, time.perf_counter() - t)
    return best


def bench_startup() -> list[Result]:
    from panav.pipeline import build_bundle, write_bundle
    from panav.synth import synthesize

    bare = _process_s([sys.executable, "-c", "pass"])
    t_help = _process_s([*_panav(), "--help"])
    with tempfile.TemporaryDirectory() as tmp:
        w = synthesize(Path(tmp) / "d", preset="area3", seed=3)
        write_bundle(build_bundle(w["s3dis"]), Path(tmp) / "m")
        t_info = _process_s([*_panav(), "info", str(Path(tmp) / "m")])
    return [Result(18, "panav --help, whole process", round(t_help, 3), "s", f"<= {START_TARGET_S} s",
                   t_help <= START_TARGET_S, baseline="python -c pass", ratio=round(t_help / bare, 2),
                   details={"python_s": round(bare, 3)}),
            Result(18, "panav info, whole process (Area_3-sized map)", round(t_info, 3), "s",
                   f"<= {START_TARGET_S} s", t_info <= START_TARGET_S, baseline="python -c pass",
                   ratio=round(t_info / bare, 2), details={"python_s": round(bare, 3)})]


def bench_build_process() -> list[Result]:
    from bench_ingest_maps import _bare_parse_seconds

    from panav.synth import generate_building, write_s3dis

    import gc

    b = generate_building("area4", archetype=SPEED_ARCHETYPE, seed=3, spacing_m=0.022)
    n_points = b.n_points
    with tempfile.TemporaryDirectory() as tmp:
        area = write_s3dis(b, Path(tmp) / "data")
        del b  # the processes measured get the machine's memory to themselves
        gc.collect()
        files = sorted(Path(area).glob("*/Annotations/*.txt"))
        _bare_parse_seconds(files[:3])
        t_parse = min(_bare_parse_seconds(files) for _ in range(2))
        cold = []
        for k in range(2):  # panav's parse cache empty: a new cache folder each time
            env = dict(os.environ, PANAV_CACHE_DIR=str(Path(tmp) / f"cache{k}"))
            cold.append(_process_s([*_panav(), "-q", "build", str(area), "-o", str(Path(tmp) / f"m{k}")], repeat=1,
                                   env=env))
        warm = _process_s([*_panav(), "-q", "build", str(area), "-o", str(Path(tmp) / "m0"), "--force"], repeat=2,
                          env=env)  # the cache now holds this building
        runs = {"cold": min(cold), "warm": warm}
    ratio = runs["cold"] / t_parse
    return [Result(18, f"panav build process, {n_points / 1e6:.1f} M points, cold parse cache",
                   round(runs["cold"], 2), "s", f"<= {BUILD_TARGET_X:g}x a bare pyarrow parse", ratio <= BUILD_TARGET_X,
                   baseline="pyarrow.csv.read_csv of the same files (in process)", ratio=round(ratio, 2),
                   details={"parse_s": round(t_parse, 2), "warm_cache_s": round(runs["warm"], 2),
                            "warm_ratio": round(runs["warm"] / t_parse, 2), "points": n_points})]


BENCHES = [bench_startup, bench_build_process]
