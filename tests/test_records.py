"""File formats: the records of plan.json, results.json and the bundle read files written by panav 0.1.

``tests/data/v0.1`` holds files that panav 0.1.0 wrote (a small building at 0.1 m: its map
folder, a plan with privacy-path, an evaluation of one episode); their absolute paths are
rewritten to the copy each test makes.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from panav.cli import main
from panav.errors import DataFormatError, InputError
from panav.records import (PLAN_VERSION, RESULTS_VERSION, PlanFile, Results, plan_dict_v2, read_plan_file,
                           read_results)

V01 = Path(__file__).parent / "data" / "v0.1"


@pytest.fixture
def old(tmp_path) -> Path:
    """A copy of the 0.1 files with their recorded paths pointing at the copy."""
    root = tmp_path / "v0.1"
    shutil.copytree(V01, root)
    plan = json.loads((root / "plan" / "plan.json").read_text())
    plan["map_dir"] = str(root / "map")
    (root / "plan" / "plan.json").write_text(json.dumps(plan))
    res = json.loads((root / "ev" / "results.json").read_text())
    for a in res["areas"].values():
        a["path"] = str(root / "map")
    (root / "ev" / "results.json").write_text(json.dumps(res))
    return root


def test_a_0_1_plan_is_read_with_its_selection_nested():
    raw = json.loads((V01 / "plan" / "plan.json").read_text())
    assert raw["version"] == 1 and "privacy_path" in raw  # 0.1: the selector's record at the top level
    p = read_plan_file(V01 / "plan")
    assert p.version == 1 and p.selector == "privacy-path" and p.evaluation is None
    assert "privacy_path" in p.selection and p.candidate(p.selected).kind == "privacy-path"
    v2 = plan_dict_v2(raw)
    assert v2["version"] == PLAN_VERSION and v2["selection"]["privacy_path"] == raw["privacy_path"]
    assert "privacy_path" not in v2 and PlanFile.from_dict(v2).selection == p.selection


def test_a_0_1_evaluated_plan_and_results_are_read():
    ep = read_plan_file(V01 / "ev" / "episodes" / "00_map_office_1_WC_1" / "plan.json")
    assert ep.evaluation is not None and set(ep.evaluation.selections) == {"shortest", "privacy", "privacy-path"}
    assert all(c.p_risk is not None for c in ep.candidates) and ep.baseline_p_risk is not None
    res = read_results(V01 / "ev")
    assert res.version == 1 and res.methods == ("astar", "shortest", "privacy", "privacy-path", "oracle")
    area = next(iter(res.summary.areas))
    assert res.summary.areas[area]["astar"].p_risk == pytest.approx(res.episodes[0].methods["astar"].p_risk, abs=1e-3)
    assert "choice" in res.summary.choice_line(area)
    again = Results.from_dict(res.to_dict())
    assert again.version == RESULTS_VERSION and again.summary == res.summary and again.episodes == res.episodes


def test_0_1_folders_still_work_with_every_command(old, tmp_path, capsys):
    from panav.maps import load_bundle
    from panav.planning import load_plan

    b = load_bundle(old / "map")
    assert b.edges and all(hasattr(e, "portal_m") for e in b.edges) and b.topology_rule in (None, "clouds")
    plan = load_plan(old / "plan")
    assert plan.selection["privacy_path"] and plan.candidate(plan.selected).kind == "privacy-path"
    assert main(["report", str(old / "plan")]) == 0
    assert main(["report", str(old / "ev")]) == 0
    assert main(["export", "nav2", str(old / "map"), "--plan", str(old / "plan"), "-o", str(tmp_path / "n")]) == 0
    assert main(["info", str(old / "map")]) == 0
    capsys.readouterr()


def test_a_newer_or_damaged_file_is_refused_in_one_line(old, capsys):
    p = old / "plan" / "plan.json"
    d = json.loads(p.read_text())
    d["version"] = PLAN_VERSION + 1
    p.write_text(json.dumps(d))
    with pytest.raises(DataFormatError, match="newer"):
        read_plan_file(p)
    assert main(["report", str(old / "plan")]) == 2
    assert "upgrade panav" in capsys.readouterr().err
    p.write_text('{"start": "a"')  # truncated
    with pytest.raises(DataFormatError, match="not a panav plan.json"):
        read_plan_file(p)
    with pytest.raises(InputError, match="no such file"):
        read_results(old / "nothing")


def test_what_panav_writes_now_is_version_2(small_mapdir, tmp_path, capsys):
    assert main(["-q", "plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "--selector", "privacy",
                 "-o", str(tmp_path / "p")]) == 0
    capsys.readouterr()
    d = json.loads((tmp_path / "p" / "plan.json").read_text())
    assert d["version"] == 2 and "privacy" in d["selection"] and "privacy" not in d
    assert read_plan_file(tmp_path / "p").selection == d["selection"]
