"""`panav rooms`, `panav routes`, `panav plan` and `panav build --topology` through the CLI."""
from __future__ import annotations

import json

import pytest
from PIL import Image

from panav.cli import main
from panav.errors import ExitStatus


def run(capsys, *args):
    code = main([str(a) for a in args])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_rooms_lists_neighbours(small_mapdir, capsys):
    code, out, _ = run(capsys, "rooms", small_mapdir, "--json")
    assert code == 0
    rooms = {r["name"]: r for r in json.loads(out)["rooms"]}
    assert all(r["neighbours"] for r in rooms.values())
    assert any(n.startswith("hallway") for n in rooms["office_1"]["neighbours"])


def test_routes_on_a_topology_file(capsys):
    from panav import data_path

    f = data_path("s3dis_topology/area_4.json")
    code, out, _ = run(capsys, "routes", f, "--start", "office_14", "--goal", "office_9", "--json")
    assert code == 0
    res = json.loads(out)
    assert len(res["routes"]) == 5 and all(r["length_m"] is None for r in res["routes"])
    assert res["routes"][0]["hops"] == min(r["hops"] for r in res["routes"])
    code, out, _ = run(capsys, "routes", f, "--start", "office_14", "--goal", "office_9")
    assert code == 0 and "office_14" in out


def test_routes_on_a_mapdir_are_metric(small_mapdir, capsys):
    code, out, err = run(capsys, "routes", small_mapdir, "--start", "office_1", "--goal", "WC_1", "--json")
    assert code == 0, err
    res = json.loads(out)
    lengths = [r["length_m"] for r in res["routes"]]
    assert all(v > 0 for v in lengths) and lengths == sorted(lengths)


def test_plan_writes_plan_json_and_pictures(small_mapdir, tmp_path, capsys):
    outdir = tmp_path / "plan"
    code, out, err = run(capsys, "plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "--instruction",
                         "send medicine from the office to the bathroom", "-o", outdir, "--room-labels")
    assert code == 0, err
    plan = json.loads((outdir / "plan.json").read_text())
    assert {"start", "goal", "instruction", "selector", "selected", "candidates", "baseline_astar", "grid",
            "timings"} <= set(plan)
    assert plan["selector"] == "shortest" and plan["selected"] == 0
    c0 = plan["candidates"][0]
    assert {"id", "rooms", "cells", "waypoints_m", "length_m", "length_cells"} <= set(c0)
    assert c0["length_cells"] == len(c0["cells"]) and len(c0["waypoints_m"]) >= 2
    assert plan["baseline_astar"]["length_cells"] == len(plan["baseline_astar"]["cells"])
    for c in plan["candidates"]:
        with Image.open(outdir / f"candidate_{c['id']}.png") as im:
            assert max(im.size) <= 2048
    with Image.open(outdir / "overview.png") as im:
        im.load()
    assert "selected" in out
    # a smaller plan into the same folder removes the stale pictures
    code, _, _ = run(capsys, "plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "-o", outdir, "--k", "1",
                     "--max-image-px", "600")
    assert code == 0 and sorted(p.name for p in outdir.glob("candidate_*.png")) == ["candidate_0.png"]
    with Image.open(outdir / "candidate_0.png") as im:
        assert max(im.size) <= 600


@pytest.mark.parametrize("args,code,needle", [
    (["--start", "ofice_1", "--goal", "WC_1"], ExitStatus.BAD_INPUT, "did you mean office_1"),
    (["--start", "office_1", "--goal", "office_1"], ExitStatus.BAD_INPUT, "same room"),
    (["--start", "office_1", "--goal", "WC_1", "--k", "0"], ExitStatus.BAD_INPUT, "k must be"),
    (["--start", "office_1", "--goal", "WC_1", "--detour-rule", "x"], ExitStatus.BAD_INPUT, "detour rule"),
    (["--start", "office_1", "--goal", "WC_1", "--robot-radius", "1.5"], ExitStatus.NO_ROUTE, "realised on the map"),
    (["--start", "office_1", "--goal", "WC_1", "--transit", "lobby"], ExitStatus.NO_ROUTE, "no route"),
])
def test_plan_errors(small_mapdir, tmp_path, capsys, args, code, needle):
    outdir = tmp_path / "p"
    got, _, err = run(capsys, "plan", small_mapdir, *args, "-o", outdir)
    assert got == code and needle in err and "Traceback" not in err
    assert not (outdir / "plan.json").exists()


def test_build_with_a_given_topology(small_dataset, tmp_path, capsys):
    truth = small_dataset["truth_data"]
    topo = {"nodes": [{"name": r["name"], "type": r["type"]} for r in truth["rooms"]], "edges": truth["edges"]}
    f = tmp_path / "topo.json"
    f.write_text(json.dumps(topo))
    code, _, err = run(capsys, "build", small_dataset["s3dis"], "-o", tmp_path / "m", "--topology", f)
    assert code == 0, err
    scene = json.loads((tmp_path / "m" / "scene.json").read_text())
    assert sorted([e["a"], e["b"]] for e in scene["edges"]) == sorted(sorted(e) for e in truth["edges"])
    assert all(e["kind"] == "given" for e in scene["edges"])
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"nodes": [{"name": "office_99"}], "edges": []}))
    code, _, err = run(capsys, "build", small_dataset["s3dis"], "-o", tmp_path / "m2", "--topology", bad)
    assert code == 2 and "not in the scan" in err
