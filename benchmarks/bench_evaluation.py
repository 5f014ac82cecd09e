"""Issue 5: the risk field on a 2000 x 3000 grid; nine episodes end to end (no VLM)."""
from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np

from common import Result, best_of


def _rooms_grid(H=2000, W=3000, seed=0):
    """A 2000 x 3000 room map: a lattice of 4 m rooms (offices, meeting rooms, WCs) and corridors."""
    rng = np.random.default_rng(seed)
    room_id = np.full((H, W), -1, np.int32)
    types = []
    for r0 in range(0, H - 200, 250):
        room_id[r0 + 200:r0 + 250, :] = len(types)  # a corridor row
        types.append("hallway")
        for c0 in range(0, W - 200, 210):
            room_id[r0:r0 + 195, c0:c0 + 200] = len(types)
            types.append(str(rng.choice(["office", "office", "conferenceRoom", "WC", "storage"])))
    return room_id, types


def bench_risk_field() -> list[Result]:
    from panav.evaluation import risk_field

    room_id, types = _rooms_grid()
    s = types.index("office")
    g = len(types) - 1 - types[::-1].index("office")
    risk_field(room_id[:100, :100], types, s, g)
    t = best_of(lambda: risk_field(room_id, types, s, g), repeat=3)
    # baseline in the same run: the Fast Marching call alone (the floor any implementation pays)
    import skfmm

    dom = room_id >= 0
    phi = np.ma.MaskedArray(np.where(dom & np.isin(room_id, [i for i, x in enumerate(types) if x == "office"]), 0.0, 1.0),
                            mask=~dom)
    t_fmm = best_of(lambda: skfmm.distance(phi, dx=1.0), repeat=3)
    return [Result(5, "risk field, 2000 x 3000 grid", round(t, 3), "s", "< 2 s", t < 2.0,
                   baseline="skfmm.distance alone", ratio=round(t / t_fmm, 2), details={"fmm_s": round(t_fmm, 3)})]


def bench_nine_episodes() -> list[Result]:
    from panav.evaluation import EvaluationOptions, evaluate, load_episodes
    from panav.pipeline import build_bundle, write_bundle
    from panav.synth import synthesize

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        eps = []
        for preset, seed, area in (("area3", 3, "Area_3"), ("area4", 4, "Area_4"), ("area5a", 5, "Area_5a")):
            w = synthesize(tmp / preset, preset=preset, seed=seed, area=area)
            write_bundle(build_bundle(w["s3dis"]), tmp / preset / "maps" / area)
            eps += load_episodes(w["episodes"])[0]
        t0 = time.perf_counter()
        evaluate(eps, tmp / "ev", EvaluationOptions(selectors=("shortest", "privacy"), resume=False))
        t = time.perf_counter() - t0
        # baseline in the same run: planning the same nine episodes without evaluation
        from panav.maps import load_bundle
        from panav.pipeline import PlanOptions, plan_candidates

        t0 = time.perf_counter()
        for e in eps:
            plan_candidates(load_bundle(e.area), e.start, e.goal, e.instruction, PlanOptions())
        t_plan = time.perf_counter() - t0
    return [Result(5, "evaluate 9 episodes (no VLM)", round(t, 2), "s", "< 30 s", t < 30.0,
                   baseline="planning the 9 episodes alone", ratio=round(t / t_plan, 2),
                   details={"plan_only_s": round(t_plan, 2)})]




def bench_vlm_pictures() -> list[Result]:
    """Issue 11: bytes of one candidate picture as sent to the VLM (JPEG) vs the PNG written to disk."""
    from panav.pipeline import PlanOptions, build_bundle, plan_candidates
    from panav.synth import synthesize

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for preset, seed in (("area3", 3), ("area5a", 5)):
            w = synthesize(Path(tmp) / preset, preset=preset, seed=seed)
            b = build_bundle(w["s3dis"]).bundle
            eps = json.loads(Path(w["episodes"]).read_text())["episodes"]
            t0 = time.perf_counter()
            _, pics = plan_candidates(b, eps[0]["start"], eps[0]["goal"], eps[0]["instruction"], PlanOptions())
            t = time.perf_counter() - t0
            jpeg = max(len(x) for x in pics.payload)
            png = max(len(x) for x in pics.png)
            out.append(Result(11, f"VLM picture bytes, {preset} ({len(pics.payload)} candidates)", round(jpeg / 1e6, 3),
                              "MB", "< 0.5 MB per image", jpeg < 500_000, baseline="the PNG of the same picture",
                              ratio=round(jpeg / png, 3),
                              details={"png_MB": round(png / 1e6, 3), "plan_and_pictures_s": round(t, 2)}))
    return out


BENCHES = [bench_risk_field, bench_nine_episodes, bench_vlm_pictures]
