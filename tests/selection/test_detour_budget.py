"""privacy-path within a detour budget (--max-detour R): lambda searched, the budget a hard constraint."""
from __future__ import annotations

import itertools
import json

import pytest

from panav.cli import main
from panav.maps import load_bundle
from panav.planning import PathPlanner, budgeted_privacy_path, build_costmap, exposure_layer, max_detour_searches, \
    path_exposure
from panav.selection import room_weights


@pytest.fixture(scope="module")
def floor(small_mapdir):
    b = load_bundle(small_mapdir)
    m = b.maps
    cm = build_costmap(m.traversable, m.grid.resolution)
    return m, cm, PathPlanner(m, cm)


def test_the_budget_is_never_exceeded_and_more_budget_never_exposes_more(floor):
    m, cm, planner = floor
    _, w = room_weights([r.type for r in m.rooms], "send a classified file")
    ids = {r.name: r.id for r in m.rooms}
    rooms = [r.name for r in m.rooms if r.type != "hallway"]
    for a, b in itertools.islice(itertools.permutations(rooms, 2), 0, None, 4):  # every 4th pair: 5 of 20
        E = exposure_layer(m.room_id, cm.free, w, resolution=m.grid.resolution, exclude=(ids[a], ids[b]))
        last = float("inf")
        for R in (1.0, 1.3, 2.0):
            found = budgeted_privacy_path(planner, a, b, E, max_detour=R)
            assert found.path.length_m <= R * found.shortest_m + 1e-6, (a, b, R)
            assert found.searches <= max_detour_searches
            exposure = path_exposure(E, found.path.cells, m.grid.resolution)
            assert exposure <= last + 1e-6, (a, b, R)  # the least exposed of what was met within a wider budget
            last = exposure


def test_plan_records_the_budget_the_lambda_and_the_searches(small_mapdir, tmp_path, capsys):
    out = tmp_path / "p"
    assert main(["-q", "plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "--selector",
                 "privacy-path", "--max-detour", "1.5", "-o", str(out)]) == 0
    rec = json.loads((out / "plan.json").read_text())["selection"]["privacy_path"]
    assert rec["max_detour"] == 1.5 and rec["length_ratio"] <= 1.5 and 2 <= rec["searches"] <= 8
    assert rec["privacy_weight"] in rec["lambdas_tried"] and rec["shortest_length_m"] > 0
    capsys.readouterr()


def test_privacy_path_is_within_the_default_budget_unless_lambda_is_fixed(small_mapdir, tmp_path, capsys):
    from panav.planning import max_detour_default

    common = ["-q", "plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "--selector", "privacy-path"]
    assert main([*common, "-o", str(tmp_path / "d")]) == 0
    rec = json.loads((tmp_path / "d" / "plan.json").read_text())["selection"]["privacy_path"]
    assert rec["max_detour"] == max_detour_default == 3.0 and rec["length_ratio"] <= max_detour_default
    assert main([*common, "--privacy-weight", "4", "-o", str(tmp_path / "f")]) == 0
    rec = json.loads((tmp_path / "f" / "plan.json").read_text())["selection"]["privacy_path"]
    assert rec["privacy_weight"] == 4.0 and "max_detour" not in rec and "searches" not in rec
    capsys.readouterr()
    assert main(["plan", "--help"]) == 0
    assert f"(default {max_detour_default})" in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("extra,needle", [(["--max-detour", "1.5", "--privacy-weight", "8"], "not both"),
                                          (["--max-detour", "0.5"], "--max-detour"),
                                          (["--max-detour", "nan"], "--max-detour")])
def test_bad_budgets_exit_2(small_mapdir, tmp_path, capsys, extra, needle):
    code = main(["plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "--selector", "privacy-path",
                 "-o", str(tmp_path / "p"), *extra])
    assert code == 2 and needle in capsys.readouterr().err and not (tmp_path / "p").exists()


def test_evaluate_takes_the_budget_for_every_selector(small_mapdir, tmp_path, capsys):
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    assert main(["-q", "evaluate", "--episodes", str(eps), "-o", str(tmp_path / "ev"), "--selectors",
                 "shortest,privacy,privacy-path", "--max-detour", "1.2", "--privacy-weights", "0,8"]) == 0
    capsys.readouterr()
    res = json.loads((tmp_path / "ev" / "results.json").read_text())
    plan = json.loads((tmp_path / "ev" / res["episodes"][0]["plan"]).read_text())
    rec = plan["evaluation"]["selections"]["privacy-path"]["record"]["privacy_path"]
    assert rec["max_detour"] == 1.2 and rec["length_ratio"] <= 1.2
    assert [p["privacy_weight"] for p in plan["evaluation"]["privacy_sweep"]] == [0.0, 8.0]  # the sweep: fixed lambdas
