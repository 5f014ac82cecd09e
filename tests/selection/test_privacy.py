"""The offline privacy selectors: rule weights, the exposure layer they share, privacy-path."""
from __future__ import annotations

from dataclasses import replace

import ast
import pathlib

import numpy as np
import pytest

import panav.selection as selection_pkg
from panav.maps import load_bundle
from panav.pipeline import PlanOptions, apply_selector, plan_candidates, selection_input
from panav.planning import exposure_layer, path_exposure
from panav.selection import REGISTRY, WEIGHTS, object_kind, room_weights, run_selector


@pytest.mark.parametrize("text,kind", [
    ("send a classified file from the office to the HR office", "confidential"),
    ("send fragile equipment from the office to the meeting room", "fragile"),
    ("send medicine from the office to the bathroom", "medicine"),
    ("bring the mail", "default"),
    ("", "default"),
])
def test_object_kind_table(text, kind):
    assert object_kind(text) == kind


def test_room_weights_come_from_the_table_and_hallways_weigh_nothing():
    kind, w = room_weights(["office", "hallway", "WC", "spaceship"], "send a classified file")
    assert kind == "confidential"
    assert w.tolist() == [WEIGHTS["confidential"]["office"], 0.0, WEIGHTS["confidential"]["WC"], 0.0]


@pytest.fixture(scope="module")
def episode(small_mapdir):
    b = load_bundle(small_mapdir)
    opts = PlanOptions()
    plan, pics = plan_candidates(b, "office_1", "WC_1", "send a classified file", opts)
    return b, opts, plan, pics.payload, pics.mime


def test_privacy_scores_are_the_exposure_integrated_along_each_route(episode):
    b, opts, plan, images, mime = episode
    inp = selection_input(plan, b, images, mime, opts)
    sel = run_selector("privacy", inp)
    rec = sel.record["privacy"]
    assert rec["object"] == "confidential" and rec["weights"] == WEIGHTS["confidential"]
    _, w = room_weights([r.type for r in b.rooms], plan.instruction)
    ids = {r.name: r.id for r in b.rooms}
    E = exposure_layer(b.maps.room_id, inp.costmap.free, w, resolution=b.grid.resolution,
                       exclude=(ids["office_1"], ids["WC_1"]))
    for s in rec["scores"]:
        c = plan.candidate(s["id"])
        assert s["score"] == pytest.approx(path_exposure(E, c.path.cells, b.grid.resolution), abs=1e-3)
    best = min(rec["scores"], key=lambda s: (s["score"], plan.candidate(s["id"]).path.length_m))
    assert sel.selected == best["id"] and sel.selector == "privacy"


def test_selectors_never_change_the_plan(episode):
    b, opts, plan, images, mime = episode
    before = plan.to_dict()
    for name in ("shortest", "privacy", "privacy-path"):
        new = apply_selector(plan, name, b, images, mime, opts)
        assert new is not plan and new.selector == name
    assert plan.to_dict() == before


def test_privacy_path_is_a_candidate_of_its_own_through_transit_rooms_only(episode):
    b, opts, plan, images, mime = episode
    new = apply_selector(plan, "privacy-path", b, images, mime, opts)
    c = new.candidate(new.selected)
    assert c.kind == "privacy-path" and c.id == max(x.id for x in plan.candidates) + 1
    types = {r.name: r.type for r in b.rooms}
    assert c.rooms[0] == "office_1" and c.rooms[-1] == "WC_1"
    assert all(types[n] == "hallway" for n in c.rooms[1:-1])
    rid = b.maps.room_id[c.path.cells[:, 0], c.path.cells[:, 1]]
    assert set(rid.tolist()) <= {r.id for r in b.rooms if r.name in c.rooms}
    steps = np.abs(np.diff(c.path.cells.astype(int), axis=0)).max(axis=1)
    assert steps.max() == 1  # 8-connected
    rec = new.to_dict()["selection"]["privacy_path"]
    assert rec["weights_source"] == "rule"
    # by default within the detour budget: the lambda found, the length within R x the shortest
    from panav.planning import max_detour_default

    assert opts.privacy_weight is None and rec["max_detour"] == max_detour_default
    assert rec["length_ratio"] <= max_detour_default and 1 <= rec["searches"] <= rec["max_searches"]
    assert new.to_dict()["candidates"][-1]["kind"] == "privacy-path"
    fixed = apply_selector(plan, "privacy-path", b, images, mime, replace(opts, privacy_weight=4.0))
    rec = fixed.to_dict()["selection"]["privacy_path"]
    assert rec["privacy_weight"] == 4.0 and "max_detour" not in rec  # a fixed lambda: no search


def test_privacy_weight_trades_distance_for_exposure(episode):
    b, opts, plan, images, mime = episode
    from dataclasses import replace

    out = []
    for lam in (0.0, 2.0, 20.0):
        inp = selection_input(plan, b, images, mime, replace(opts, privacy_weight=lam))
        sel = run_selector("privacy-path", inp)
        out.append((sel.candidate.path.length_m, sel.record["privacy_path"]["exposure"]))
    lengths, exposures = zip(*out)
    assert exposures[0] >= exposures[1] >= exposures[2]  # more weight, never more exposure
    assert lengths[0] <= lengths[1] + 1e-6 <= lengths[2] + 2e-6  # and never a shorter path


def test_selector_names_live_in_the_registry_only():
    assert set(REGISTRY) == {"shortest", "privacy", "vlm", "privacy-path", "privacy-path-vlm"}
    src = pathlib.Path(selection_pkg.__file__).parent.parent
    files = [*src.glob("cli/*.py"), *src.glob("pipeline/*.py"), *src.glob("evaluation/*.py"), src / "demo.py"]
    assert len(files) > 10
    for f in files:
        text = f.read_text()
        assert '"privacy-path-vlm"' not in text and "shortest | privacy" not in text, f


def test_planning_and_selection_never_read_the_metric():
    root = pathlib.Path(selection_pkg.__file__).parent.parent
    for pkg in ("planning", "selection"):
        for f in (root / pkg).glob("*.py"):
            tree = ast.parse(f.read_text())
            mods = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
            mods += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
            assert not any("evaluation" in m for m in mods), f


def test_unknown_selector_says_which_exist():
    from panav.errors import InputError

    with pytest.raises(InputError, match="unknown selector") as e:
        PlanOptions(selector="privacy_path").validate()
    assert "privacy-path" in e.value.hint
