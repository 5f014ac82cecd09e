"""The privacy frontier: least-cost paths at several prices of privacy, added to the candidates."""
from __future__ import annotations

import json

import numpy as np
import pytest


def _episode(small_built):
    rooms = [r for r in small_built.bundle.rooms if r.type == "office"]
    return rooms[0].name, rooms[-1].name


def test_the_frontier_is_pareto_optimal_distinct_and_shortest_first(small_built):
    from panav.pipeline import PlanOptions
    from panav.pipeline.plan import costmap_for
    from panav.planning import privacy_frontier
    from panav.planning.paths import PathPlanner
    from panav.planning.routes import path_overlap
    from panav.selection.privacy import rule_exposure

    b = small_built.bundle
    s, g = _episode(small_built)
    E = rule_exposure(b.maps, "carry a file", exclude=(s, g))
    planner = PathPlanner(b.maps, costmap_for(b, PlanOptions()))
    got = list(privacy_frontier(planner, s, g, E, max_paths=8))
    assert got
    lengths = [p.length_m for _, p, _ in got]
    assert lengths == sorted(lengths)
    for i, (_, p, e) in enumerate(got):  # none dominated by another, none the same path as another
        for j, (_, q, f) in enumerate(got):
            if i != j:
                assert not (q.length_m <= p.length_m and f <= e and (q.length_m < p.length_m or f < e))
                assert min(path_overlap(p.cells, q.cells, resolution=b.grid.resolution),
                           path_overlap(q.cells, p.cells, resolution=b.grid.resolution)) < 0.8
    exposures = [e for _, _, e in got]
    assert exposures == sorted(exposures, reverse=True)  # the longer, the less exposed
    assert len(list(privacy_frontier(planner, s, g, E, max_paths=1))) == 1
    first = got[0][1]
    rest = list(privacy_frontier(planner, s, g, E, max_paths=8, against=(first.cells,)))
    assert all(path_overlap(p.cells, first.cells, resolution=b.grid.resolution) < 0.8
               or path_overlap(first.cells, p.cells, resolution=b.grid.resolution) < 0.8 for _, p, _ in rest)


def test_frontier_candidates_are_shown_ranked_and_chosen_among(small_built, tmp_path):
    from panav.pipeline import PlanOptions, make_plan, write_plan
    from panav.planning import load_plan
    from panav.selection.privacy import rule_exposure
    from panav.planning.exposure import path_exposure

    b = small_built.bundle
    s, g = _episode(small_built)
    plan, pics = make_plan(b, s, g, "carry a classified file", PlanOptions(frontier=3, selector="privacy"))
    kinds = [c.kind for c in plan.candidates]
    assert "frontier" in kinds and kinds.count("frontier") <= 3
    assert [c.id for c in plan.candidates] == list(range(len(plan.candidates)))
    lengths = [c.path.length_m for c in plan.candidates]
    assert lengths == sorted(lengths)
    assert len(pics.payload) == len(plan.routes) == len(plan.candidates)  # every one drawn for the VLM
    rec = plan.params["frontier"]
    assert {p["id"] for p in rec["paths"]} == {c.id for c in plan.candidates if c.kind == "frontier"}
    E = rule_exposure(b.maps, plan.instruction, exclude=(s, g))
    scores = {c.id: path_exposure(E, c.path.cells, b.grid.resolution) for c in plan.routes}
    assert plan.selected == min(scores, key=lambda i: (round(scores[i], 9), plan.candidate(i).path.length_m, i))
    path = write_plan(plan, b, pics, tmp_path / "PLAN", PlanOptions(frontier=3))
    back = load_plan(path)
    assert [c.kind for c in back.candidates] == kinds
    assert len(list((tmp_path / "PLAN").glob("candidate_*.png"))) == len(kinds)
    plain, _ = make_plan(b, s, g, "carry a classified file", PlanOptions(selector="privacy"))
    assert all(c.kind == "route" for c in plain.candidates)  # off by default: the paper's candidates


def test_the_cli_takes_frontier(small_mapdir, small_built, tmp_path, capsys):
    from panav.cli import main

    s, g = _episode(small_built)
    code = main(["plan", str(small_mapdir), "--start", s, "--goal", g, "--frontier", "2", "--selector", "privacy",
                 "-o", str(tmp_path / "P")])
    assert code == 0, capsys.readouterr().err
    kinds = [c["kind"] for c in json.loads((tmp_path / "P" / "plan.json").read_text())["candidates"]]
    assert "frontier" in kinds
    assert main(["plan", str(small_mapdir), "--start", s, "--goal", g, "--frontier", "9", "-o",
                 str(tmp_path / "Q")]) == 2
    assert "--frontier" in capsys.readouterr().err
