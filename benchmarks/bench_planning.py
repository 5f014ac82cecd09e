"""Issue 3: topology speed, candidate-route speed, compiled A* vs pyastar2d and a heapq A*."""
from __future__ import annotations

import heapq
import math
import time

import numpy as np
from scipy.spatial import cKDTree

from common import Result, best_of, scene

from panav import data_path


def _paper_topology_seconds(sc, sample_pairs: int = 6) -> float:
    """The paper's approach: every pair (one a hallway) of full clouds, KD-tree min distance; scaled."""
    rooms = sc.rooms
    pairs = [(i, j) for i in range(len(rooms)) for j in range(i + 1, len(rooms))
             if rooms[i].type == "hallway" or rooms[j].type == "hallway"]
    rng = np.random.default_rng(0)
    pick = rng.choice(len(pairs), min(sample_pairs, len(pairs)), replace=False)
    t0 = time.perf_counter()
    for p in pick:
        i, j = pairs[p]
        cKDTree(rooms[i].points).query(rooms[j].points, k=1)
    return (time.perf_counter() - t0) * len(pairs) / len(pick)


def bench_topology() -> list[Result]:
    from panav.topology import build_topology

    out = []
    for preset, spacing, target, label in (("area3", 0.042, 0.5, "23 rooms"), ("area5a", 0.019, 3.0, "65 rooms")):
        sc = scene(preset, spacing)
        build_topology(sc)  # warm-up (compiled kernel load)
        t = best_of(lambda: build_topology(sc), repeat=3)
        t_paper = _paper_topology_seconds(sc)
        out.append(Result(3, f"topology, {label} {sc.n_points / 1e6:.1f} M pts", round(t, 3), "s", f"< {target} s",
                          t < target, baseline="paper: all pairs of full clouds (sampled, scaled)",
                          ratio=round(t_paper / t, 1),
                          details={"points": sc.n_points, "rooms": len(sc.rooms), "paper_seconds_scaled": round(t_paper, 1)}))
    return out


def _paper_routes(g, s, t, k=5, limit_s=10.0):
    """The paper's path generation: DFS over all simple paths, filter, subset rule, k shortest."""
    import networkx as nx

    t0 = time.perf_counter()
    paths = []
    for p in nx.all_simple_paths(g, s, t):
        if all(g.nodes[x]["type"] == "hallway" for x in p[1:-1]):
            paths.append(p)
        if time.perf_counter() - t0 > limit_s:
            return paths, True
    keep = [p for p in paths if not any(set(q) < set(p) for q in paths)]
    keep.sort(key=len)
    return keep[:k], False


def bench_routes() -> list[Result]:
    from panav.planning import candidate_routes
    from panav.topology import load_topology

    out = []
    for area in ("4", "5a"):
        topo = load_topology(data_path(f"s3dis_topology/area_{area}.json"))
        g = topo.graph()
        offices = [n.name for n in topo.nodes if n.type == "office" and g.degree(n.name)]
        goals = [n.name for n in topo.nodes if n.type in ("office", "WC", "conferenceRoom") and g.degree(n.name)]
        rng = np.random.default_rng(1)
        queries = []
        while len(queries) < 30:
            s, t = str(rng.choice(offices)), str(rng.choice(goals))
            if s != t:
                queries.append((s, t))
        times = []
        for s, t in queries:
            t0 = time.perf_counter()
            candidate_routes(g, s, t, k=5)
            times.append(time.perf_counter() - t0)
        worst = max(times)
        paper_t, capped = [], 0
        for s, t in queries[:5]:
            t0 = time.perf_counter()
            _, hit = _paper_routes(g, s, t, limit_s=10.0)
            paper_t.append(time.perf_counter() - t0)
            capped += hit
        out.append(Result(3, f"routes per query, S3DIS Area_{area}", round(worst * 1000, 2), "ms (worst of 30)",
                          "< 50 ms", worst < 0.05, baseline="paper: DFS over all simple paths (5 queries)",
                          ratio=round(float(np.mean(paper_t)) / float(np.mean(times)), 1),
                          details={"mean_ms": round(float(np.mean(times)) * 1000, 2),
                                   "paper_mean_s": round(float(np.mean(paper_t)), 2),
                                   "paper_queries_capped_at_10s": int(capped)}))
    return out


def _heapq_astar(cost, start, goal):
    """A plain A* in Python with heapq (the paper's kind of implementation; benchmark only)."""
    H, W = cost.shape
    sq2 = math.sqrt(2)

    def h(r, c):
        dr, dc = abs(r - goal[0]), abs(c - goal[1])
        return max(dr, dc) - min(dr, dc) + sq2 * min(dr, dc)

    g = {start: 0.0}
    parent = {start: None}
    openl = [(h(*start), start)]
    closed = set()
    while openl:
        _, u = heapq.heappop(openl)
        if u in closed:
            continue
        closed.add(u)
        if u == goal:
            break
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if not (dr or dc):
                    continue
                v = (u[0] + dr, u[1] + dc)
                if not (0 <= v[0] < H and 0 <= v[1] < W) or v in closed:
                    continue
                cv = cost[v]
                if cv == np.inf:
                    continue
                ng = g[u] + (sq2 if dr and dc else 1.0) * cv
                if ng < g.get(v, np.inf):
                    g[v] = ng
                    parent[v] = u
                    heapq.heappush(openl, (ng + h(*v), v))
    return g.get(goal, np.inf)


def bench_astar() -> list[Result]:
    import pyastar2d

    from panav.maps import build_maps
    from panav.planning import astar, build_costmap

    sc = scene("area3", 0.042)
    m = build_maps(sc)
    cm = build_costmap(m.traversable, m.grid.resolution)
    offices = sorted((r for r in m.rooms if r.type == "office"), key=lambda r: r.center_m[0])
    a, b = offices[0], offices[-1]  # across the building
    start, goal = tuple(a.center_cell), tuple(b.center_cell)
    free = np.isfinite(cm.cost)
    if not (free[start] and free[goal]):
        fr = np.argwhere(free)
        start = tuple(fr[np.argmin(((fr - start) ** 2).sum(1))])
        goal = tuple(fr[np.argmin(((fr - goal) ** 2).sum(1))])
    astar(cm.cost, start, goal)
    t_ours = best_of(lambda: astar(cm.cost, start, goal), repeat=5)
    cells, total = astar(cm.cost, start, goal)
    w = cm.cost.astype(np.float32)
    t_py2d = best_of(lambda: pyastar2d.astar_path(w, start, goal, allow_diagonal=True), repeat=5)
    t0 = time.perf_counter()
    total_py = _heapq_astar(cm.cost, start, goal)
    t_heap = time.perf_counter() - t0
    assert abs(total_py - total) < 1e-3 * total, (total_py, total)
    ratio = t_ours / t_py2d
    return [
        Result(3, "A* vs pyastar2d (2 cm grid)", round(ratio, 2), "x its time", "<= 2x", ratio <= 2.0,
               baseline="pyastar2d.astar_path, same grid and endpoints", ratio=round(ratio, 2),
               details={"grid": list(m.grid.shape), "path_cells": len(cells), "ours_s": round(t_ours, 4),
                        "pyastar2d_s": round(t_py2d, 4), "path_m": round(len(cells) * m.grid.resolution, 1)}),
        Result(3, "A* vs heapq A* in Python", round(t_heap / t_ours, 1), "x faster", ">= 50x", t_heap / t_ours >= 50,
               baseline="plain heapq A* in Python, same grid and endpoints", ratio=round(t_heap / t_ours, 1),
               details={"heapq_s": round(t_heap, 2), "ours_s": round(t_ours, 4)}),
    ]


def _listed_on(archetype: str, auto: bool) -> dict:
    """One benchmark floor (area3 counts, seed 0): every pair of rooms planned; what became of every route."""
    import itertools
    import tempfile
    import warnings
    from pathlib import Path

    from panav.errors import NoRouteError
    from panav.pipeline import BuildOptions, build_bundle
    from panav.planning import PathPlanner, build_costmap, plan_routes
    from panav.synth import synthesize
    from panav.topology import topomap_from_bundle

    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as tmp:
        w = synthesize(Path(tmp) / "d", preset="area3", archetype=archetype, seed=0, spacing_m=0.05,
                       formats=("ply",) if auto else ("s3dis",))
        b = build_bundle(w["ply"], BuildOptions(rooms="auto")).bundle if auto else build_bundle(w["s3dis"]).bundle
    g = topomap_from_bundle(b.rooms, b.edges).graph()
    rooms = [r.name for r in b.maps.rooms if r.type != "hallway" and g.degree(r.name) > 0]
    planner = PathPlanner(b.maps, build_costmap(b.maps.traversable, b.maps.grid.resolution))
    out = {"pairs": 0, "examined": 0, "listed": 0, "not_realised": 0, "walkable_lost": 0, "no_route": 0}
    for a, c in itertools.islice(itertools.combinations(rooms, 2), 60):  # loop over room pairs (60 at most)
        try:
            p = plan_routes(b.maps, g, a, c, k=5)
        except NoRouteError:
            out["no_route"] += 1
            continue
        out["pairs"] += 1
        out["examined"] += p.search.examined
        out["listed"] += len(p.examined_routes())
        out["not_realised"] += len(p.search.unrealised)
        # the rooms A* walks (a corner clipped is no visit): when they are a route through hallways, it must be
        # a candidate, a listed detour, or one that cannot be realised for a reason other than "it can be walked"
        walk = planner.rooms_along(p.baseline.cells)
        if len(set(walk)) == len(walk) and all(g.nodes[n]["type"] == "hallway" for n in walk[1:-1]):
            try:
                planner.realise(walk)
            except NoRouteError:
                out["walkable_lost"] += 1
    return out


def bench_routes_listed() -> list[Result]:
    """Issue 32: no candidate lost in silence on any benchmark floor (the four archetypes, their S3DIS-style
    clouds and their scans with --rooms auto): every route examined is listed in plan.json (a candidate, a detour
    of which, or not realised and why), and the rooms the A* baseline walks are never a route left out."""
    rows = {f"{a}{' (rooms auto)' if auto else ''}": _listed_on(a, auto)
            for a in ("double-loaded", "core", "wings", "ring") for auto in (False, True)}
    lost = sum(r["examined"] - r["listed"] for r in rows.values())
    walk_lost = sum(r["walkable_lost"] for r in rows.values())
    lines = ["| floor | room pairs | routes examined | listed | not realised (with their reason) | A*'s own route "
             "left out |", "|---|---:|---:|---:|---:|---:|"]
    lines += [f"| {k} | {r['pairs']} | {r['examined']} | {r['listed']} | {r['not_realised']} | {r['walkable_lost']} |"
              for k, r in rows.items()]
    return [Result(32, "routes lost without a listed reason (benchmark floors)", float(lost + walk_lost), "routes",
                   "0", lost + walk_lost == 0, details={"floors": rows, "table_md": "\n".join(lines)})]


BENCHES = [bench_topology, bench_routes, bench_astar, bench_routes_listed]
