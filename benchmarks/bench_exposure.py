"""Issue 10: the exposure layer on a 2000 x 3000 grid; privacy-path search against plain A* on the same grid."""
from __future__ import annotations

import time

import numpy as np

from common import Result, best_of


def _grid_with_doors(H=2000, W=3000, seed=0):
    """The risk-field benchmark's 2000 x 3000 room lattice (4 m rooms at 2 cm), each room opened by a 1 m door
    onto the corridor below it."""
    from bench_evaluation import _rooms_grid

    room_id, types = _rooms_grid(H, W, seed)
    free = room_id >= 0
    for r0 in range(0, H - 200, 250):
        for c0 in range(0, W - 200, 210):
            free[r0 + 195:r0 + 200, c0 + 90:c0 + 140] = True
            room_id[r0 + 195:r0 + 200, c0 + 90:c0 + 140] = room_id[r0 + 100, c0 + 100]
    return room_id, free, types


def bench_exposure_layer() -> list[Result]:
    import skfmm

    from panav.planning import exposure_layer
    from panav.selection import room_weights

    room_id, free, types = _grid_with_doors()
    _, w = room_weights(types, "send a classified file")
    exposure_layer(room_id[:300, :300], free[:300, :300], w, resolution=0.02)  # compiled kernel load
    t = best_of(lambda: exposure_layer(room_id, free, w, resolution=0.02), repeat=3)
    # baseline in the same run: one Fast Marching distance over the same free space (the risk field's core)
    phi = np.ma.MaskedArray(np.where(room_id == 0, 0.0, 1.0), mask=~free)
    t_fmm = best_of(lambda: skfmm.distance(phi, dx=1.0), repeat=3)
    n_rooms = int((w > 0).sum())
    return [Result(10, "exposure layer, 2000 x 3000 grid", round(t, 3), "s", "< 1 s", t < 1.0,
                   baseline="one skfmm.distance on the grid", ratio=round(t / t_fmm, 2),
                   details={"fmm_s": round(t_fmm, 3), "weighted_rooms": n_rooms})]


def bench_privacy_path_search() -> list[Result]:
    """privacy-path's A* (cost + lambda x exposure) vs plain A* (cost) between the same cells of a real map."""
    import tempfile
    from pathlib import Path

    from panav.ingest import load_scene
    from panav.maps import build_maps
    from panav.planning import astar, build_costmap, exposure_layer, privacy_weight_default
    from panav.selection import room_weights
    from panav.synth import synthesize

    with tempfile.TemporaryDirectory() as tmp:
        w = synthesize(Path(tmp) / "b", preset="area5a", seed=5, spacing_m=0.05)
        maps = build_maps(load_scene(w["s3dis"]))
    cm = build_costmap(maps.traversable, maps.grid.resolution)
    _, wts = room_weights([r.type for r in maps.rooms], "send a classified file")
    offices = [r for r in maps.rooms if r.type == "office"]
    a, b = max(((p, q) for p in offices for q in offices),
               key=lambda pq: np.hypot(*np.subtract(pq[0].center_m, pq[1].center_m)))
    E = exposure_layer(maps.room_id, cm.free, wts, resolution=maps.grid.resolution, exclude=(a.id, b.id))
    cost_plain = cm.cost
    cost_priv = (cm.cost + np.float32(privacy_weight_default) * E).astype(np.float32)
    s, g = a.center_cell, b.center_cell
    astar(cost_plain[:50, :50], (1, 1), (2, 2))
    t_plain = best_of(lambda: astar(cost_plain, s, g), repeat=3)
    t_priv = best_of(lambda: astar(cost_priv, s, g), repeat=3)
    ratio = t_priv / t_plain
    H, W = maps.grid.shape
    t0 = time.perf_counter()
    exposure_layer(maps.room_id, cm.free, wts, resolution=maps.grid.resolution, exclude=(a.id, b.id))
    t_layer = time.perf_counter() - t0
    # issue 20: the detour budget's lambda search, at most 8 A* runs on the rooms' crop
    from panav.planning import PathPlanner, budgeted_privacy_path, max_detour_searches

    planner = PathPlanner(maps, cm)
    found = {}

    def search():
        found["r"] = budgeted_privacy_path(planner, a.name, b.name, E, max_detour=1.5)

    t_budget = best_of(search, repeat=2)
    r = found["r"]
    budget_ratio = t_budget / t_plain
    return [Result(10, f"privacy-path search, {H} x {W} grid ({a.name} -> {b.name})", round(t_priv, 3), "s",
                   "<= 1.5x plain A*", ratio <= 1.5, baseline="plain A* on the same grid and cells",
                   ratio=round(ratio, 2), details={"astar_s": round(t_plain, 3), "exposure_layer_s": round(t_layer, 3)}),
            Result(20, f"privacy-path within --max-detour 1.5, {H} x {W} grid", round(t_budget, 3), "s",
                   f"<= {max_detour_searches}x one plain A*", budget_ratio <= max_detour_searches,
                   baseline="one plain A* on the whole grid", ratio=round(budget_ratio, 2),
                   details={"searches": r.searches, "lambda": round(r.privacy_weight, 3),
                            "length_ratio": round(r.length_ratio, 3)})]


BENCHES = [bench_exposure_layer, bench_privacy_path_search]

if __name__ == "__main__":
    for b in BENCHES:
        for r in b():
            print(r)
