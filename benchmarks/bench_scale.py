"""Issue 13: episodes per minute with the local and the Ray executor, without a VLM and with a local test server
that answers after a fixed delay, and how the wall time grows from 10 to 1000 episodes.

The episodes are the small synthetic building's room pairs (cheap ones: 256 px pictures), so the figures measure
the executors, not the planner.
"""
from __future__ import annotations

import itertools
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from common import Result

SIZES = (10, 100, 1000)
RAY_SIZES = (10, 100)
VLM_DELAY_S = 0.5  # [s] the test server's answer time
VLM_EPISODES = 20


def _setup(tmp: Path) -> tuple[Path, list[dict]]:
    from panav.pipeline import build_bundle, write_bundle
    from panav.synth import synthesize

    w = synthesize(tmp / "b", preset="small", seed=7)
    built = build_bundle(w["s3dis"])
    mapdir = tmp / "b" / "maps" / "Area_1"
    write_bundle(built, mapdir)
    rooms = [r.name for r in built.bundle.rooms if r.type != "hallway"]
    pairs = [(a, b) for a, b in itertools.permutations(rooms, 2)]
    return mapdir, pairs


def _episodes_file(tmp: Path, mapdir: Path, pairs, n: int, name: str) -> Path:
    eps = [{"area": str(mapdir), "start": a, "goal": b, "instruction": "send a file"}
           for a, b in itertools.islice(itertools.cycle(pairs), n)]
    f = tmp / f"{name}.json"
    f.write_text(json.dumps({"episodes": eps}))
    return f


def _run(args: list[str]) -> float:
    from panav.cli import main

    t0 = time.perf_counter()
    assert main(["-q", "evaluate", *args, "--max-image-px", "256", "--no-resume"]) == 0
    return time.perf_counter() - t0


def bench_scale() -> list[Result]:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    out = []
    try:
        import ray  # noqa: F401
        have_ray = True
    except ImportError:
        have_ray = False
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ["PANAV_CACHE_DIR"] = str(tmp / "cache")
        mapdir, pairs = _setup(tmp)
        walls = {}
        for n in SIZES:
            f = _episodes_file(tmp, mapdir, pairs, n, f"e{n}")
            walls[("local", n)] = _run(["--episodes", str(f), "-o", str(tmp / f"l{n}"), "--selectors", "shortest"])
        if have_ray:
            for n in RAY_SIZES:
                f = _episodes_file(tmp, mapdir, pairs, n, f"e{n}")
                walls[("ray", n)] = _run(["--episodes", str(f), "-o", str(tmp / f"r{n}"), "--selectors", "shortest",
                                          "--executor", "ray"])
        # with a VLM test server that answers after a fixed delay (5 votes per episode, 4 in flight at once)
        from tests.selection.conftest import FakeVLM, Reply, answer

        server = FakeVLM()
        server.script = lambda i, body: Reply(answer(0).text, delay_s=VLM_DELAY_S)
        cfg = tmp / "c.toml"
        cfg.write_text(f'[vlm.test]\nmodel = "m"\nbase_url = "{server.url}"\nmax_concurrency = 4\n')
        f = _episodes_file(tmp, mapdir, pairs, VLM_EPISODES, "ev")
        try:
            for ex in ("local", "ray") if have_ray else ("local",):
                walls[(f"{ex}+vlm", VLM_EPISODES)] = _run(
                    ["--episodes", str(f), "-o", str(tmp / f"v{ex}"), "--selectors", "vlm:test", "--config", str(cfg),
                     "--no-cache", "--executor", ex])
        finally:
            server.close()
    floor = VLM_EPISODES * 5 * VLM_DELAY_S / 4  # requests / allowed concurrency x answer time
    for (ex, n), t in walls.items():
        rate = n / t * 60
        details = {"episodes": n, "wall_s": round(t, 2)}
        target, ok, base, ratio = "report", True, "", None
        if ex.endswith("+vlm"):
            details["request_floor_s"] = round(floor, 2)
            target, ok, base, ratio = "wall <= 2x requests / allowed rate", t <= 2 * floor + 5, \
                "requests x delay / max_concurrency", round(t / floor, 2)
        elif n == max(SIZES) and ex == "local":
            ratio = round((t / n) / (walls[("local", min(SIZES))] / min(SIZES)), 2)
            base, target = "seconds per episode at 10 episodes", "roughly linear growth"
            ok = ratio < 1.5
        out.append(Result(13, f"evaluate, {ex} executor, {n} episodes", round(rate, 1), "episodes/min", target, ok,
                          baseline=base, ratio=ratio, details=details))
    return out


BENCHES = [bench_scale]

if __name__ == "__main__":
    for r in bench_scale():
        print(r.name, r.value, r.unit, r.ratio, r.details)
