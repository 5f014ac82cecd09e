"""The evaluation harness: outputs, Table II layout, the oracle, resumption."""
from __future__ import annotations

import csv
import json

import pytest

from panav.cli import main
from panav.evaluation import EvaluationOptions, evaluate, load_episodes, table_markdown


@pytest.fixture(scope="module")
def episodes_file(small_mapdir, tmp_path_factory):
    d = tmp_path_factory.mktemp("eps")
    data = {"episodes": [
        {"area": str(small_mapdir), "start": "office_1", "goal": "WC_1", "instruction": "send medicine from the office to the bathroom"},
        {"area": str(small_mapdir), "start": "office_1", "goal": "conferenceRoom_1", "instruction": "send fragile equipment"},
    ]}
    f = d / "episodes.json"
    f.write_text(json.dumps(data))
    return f


def test_evaluate_writes_everything(episodes_file, tmp_path, capsys):
    out = tmp_path / "ev"
    code = main(["evaluate", "--episodes", str(episodes_file), "-o", str(out), "--save-field"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    res = json.loads((out / "results.json").read_text())
    assert res["methods"] == ["astar", "shortest", "privacy", "oracle"]
    ep = res["episodes"][0]
    assert {"area", "start", "goal", "instruction", "plan", "methods"} <= set(ep)
    assert set(ep["methods"]) == {"astar", "shortest", "privacy", "oracle"}
    plan = json.loads((out / ep["plan"]).read_text())
    risks = {c["id"]: c["p_risk"] for c in plan["candidates"]}
    assert all("cells" in c for c in plan["candidates"]) and "p_risk" in plan["baseline_astar"]
    assert ep["methods"]["oracle"]["p_risk"] == pytest.approx(min(risks.values()), abs=1e-6)
    for m in ("shortest", "privacy"):
        assert ep["methods"][m]["p_risk"] == pytest.approx(risks[ep["methods"][m]["path_id"]], abs=1e-6)
        assert ep["methods"]["oracle"]["p_risk"] <= ep["methods"][m]["p_risk"] + 1e-9
    folder = (out / ep["plan"]).parent
    assert (folder / "risk_field.png").is_file() and (folder / "risk_field.npy").is_file()
    assert (folder / "pareto.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(plan["evaluation"]["pareto_front"]) <= set(risks) and ep["pareto_front"] == plan["evaluation"]["pareto_front"]
    assert plan["version"] == 2 and set(plan["evaluation"]["selections"]) == {"shortest", "privacy"}
    astar, oracle = ep["methods"]["astar"]["p_risk"], ep["methods"]["oracle"]["p_risk"]
    assert ep["choice"] == (pytest.approx(1 - oracle / astar, abs=1e-4) if astar else None)
    area = res["summary"]["areas"][ep["area"]]
    a_r, o_r = area["astar"]["p_risk"], area["oracle"]["p_risk"]
    assert res["summary"]["choice"][ep["area"]] == (pytest.approx(1 - o_r / a_r, abs=1e-4) if a_r else None)
    assert isinstance(res["summary"]["discreet_alternative"][ep["area"]], bool)
    assert "Choice (1 - oracle / A* P_risk" in (out / "results.md").read_text()
    assert "choice" in cap.out
    # the console's table gives metres first, the paper's cells in brackets
    a_m, a_c = res["summary"]["areas"][ep["area"]]["astar"]["length_m"], res["summary"]["areas"][ep["area"]]["astar"]["length_cells"]
    assert "distance [m]" in cap.out and f"{a_m:.1f} ({a_c})" in cap.out
    assert (out / "results_bars.png").is_file()
    md = (out / "results.md").read_text()
    assert "| Method |" in md and "| astar |" in md and "| oracle |" in md
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert {r["method"] for r in rows} == {"astar", "shortest", "privacy", "oracle"}
    a = res["summary"]["areas"][ep["area"]]
    assert a["astar"]["p_risk"] == pytest.approx(sum(e["methods"]["astar"]["p_risk"] for e in res["episodes"]), abs=1e-3)
    assert a["astar"]["length_cells"] == sum(e["methods"]["astar"]["length_cells"] for e in res["episodes"])
    assert "astar" in cap.out and "oracle" in cap.out


def test_finished_episodes_are_not_recomputed(episodes_file, tmp_path, monkeypatch):
    import panav.evaluation.harness as h

    eps, _ = load_episodes(episodes_file)
    first = evaluate(eps, tmp_path / "ev")
    calls = []
    real = h.run_episode
    monkeypatch.setattr(h, "run_episode", lambda *a, **k: calls.append(1) or real(*a, **k))
    again = evaluate(eps, tmp_path / "ev")
    assert calls == [] and again.summary == first.summary
    evaluate(eps, tmp_path / "ev", EvaluationOptions(selectors=("shortest",)))  # other settings: recomputed
    assert len(calls) == 2
    evaluate(eps, tmp_path / "ev", EvaluationOptions(selectors=("shortest",), resume=False))
    assert len(calls) == 4


def test_table_layout():
    from panav.records import MethodTotals, Summary

    summary = Summary({"Area_3": {m: MethodTotals(v, n, 0.0, 3, v / 100, None, 1.0)
                                  for m, v, n in (("astar", 100.0, 10), ("vlm", 50.0, 20), ("oracle", 40.0, 30))}},
                      {}, oracle_agreement={"vlm": 0.67})
    md = table_markdown(summary, ["astar", "vlm", "oracle"])
    lines = [l for l in md.splitlines() if l.startswith("|")]
    assert lines[0] == "| Method | Area_3 P_risk | Area_3 Distance [m] (cells) |"
    assert lines[2] == "| astar | 100.000 | 0.0 (10) |" and lines[3] == "| vlm | 50.000 (50%) | 0.0 (20) |"
    assert "vlm 0.67" in md


def test_bad_episodes(tmp_path, capsys):
    f = tmp_path / "e.yaml"
    f.write_text("episodes: []\n")
    assert main(["evaluate", "--episodes", str(f), "-o", str(tmp_path / "o")]) == 2
    f.write_text("episodes:\n  - {area: nowhere, start: a, goal: b}\n")
    assert main(["evaluate", "--episodes", str(f), "-o", str(tmp_path / "o")]) == 2
    assert "not a map folder" in capsys.readouterr().err


def test_an_episode_that_fails_is_named_and_the_finished_ones_are_kept(small_mapdir, tmp_path, capsys):
    """One episode of a file whose goal is no room of the map: the error says which episode it is, and once it is
    dropped the episode that finished is not computed again."""
    good = {"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}
    f = tmp_path / "e.json"
    bad = {"area": str(small_mapdir), "start": "office_1", "goal": "office_99"}
    f.write_text(json.dumps({"episodes": [good, bad]}))
    args = ["evaluate", "--episodes", str(f), "-o", str(tmp_path / "o"), "--selectors", "shortest"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "episode 2 of 2 (office_1 -> office_99 on " in err and "office_99" in err and "fix or drop" in err
    done = next((tmp_path / "o" / "episodes").glob("00_*/episode.json"))
    stamp = done.stat().st_mtime_ns
    f.write_text(json.dumps({"episodes": [good]}))
    assert main(args) == 0
    assert done.stat().st_mtime_ns == stamp  # resumed, not recomputed


def test_synth_writes_the_papers_episodes(small_dataset):
    eps = json.loads(open(small_dataset["episodes"]).read())["episodes"]
    assert [e["instruction"].split(" from")[0] for e in eps] == ["send a classified file", "send fragile equipment",
                                                                  "send medicine"]
    types = {r["name"]: r["type"] for r in small_dataset["truth_data"]["rooms"]}
    assert all(types[e["start"]] == "office" for e in eps)
    assert [types[e["goal"]] for e in eps] == ["office", "conferenceRoom", "WC"]


def test_real_s3dis_episodes_file_names_real_rooms(s3dis_graphs):
    from pathlib import Path

    f = Path(__file__).resolve().parents[2] / "docs" / "s3dis_episodes.yaml"
    eps, _ = load_episodes(f)
    assert len(eps) == 9
    key = {"Area_3": "3", "Area_4": "4", "Area_5a": "5a"}
    for e in eps:
        g = s3dis_graphs[key[Path(e.area).name]].graph()
        assert e.start in g and e.goal in g and g.nodes[e.start]["type"] == "office"


from hypothesis import given, strategies as st  # noqa: E402


@given(st.lists(st.tuples(st.floats(1, 100), st.floats(0, 1000)), min_size=1, max_size=12))
def test_pareto_front_is_exactly_the_undominated_candidates(pts):
    from panav.evaluation import pareto_front

    points = [(i, d, r) for i, (d, r) in enumerate(pts)]
    front = set(pareto_front(points))

    def dominated(p):
        return any(q[1] <= p[1] and q[2] <= p[2] and (q[1] < p[1] or q[2] < p[2]) for q in points)

    for p in points:
        if p[0] in front:
            assert not dominated(p)
        elif not dominated(p):  # an exact tie with a front point of lower id
            assert any(q[0] in front and q[1] == p[1] and q[2] == p[2] and q[0] < p[0] for q in points)


def test_choice_says_whether_a_discreet_alternative_exists():
    from panav.evaluation import choice_of
    from panav.records import MethodTotals, Summary

    assert choice_of(200.0, 50.0) == 0.75 and choice_of(0.0, 0.0) is None
    summary = Summary({"A": {"oracle": MethodTotals(1.0, 15, 1.5, 1, distance_vs_astar=1.5)},
                       "B": {"oracle": MethodTotals(1.0, 10, 1.0, 1, distance_vs_astar=1.0)}}, {"A": 0.75, "B": 0.02})
    assert "discreet alternative exists" in summary.choice_line("A") and "1.50x" in summary.choice_line("A")
    assert "no discreet alternative" in summary.choice_line("B")


def test_privacy_path_rows_and_the_lambda_sweep(episodes_file, tmp_path, capsys):
    out = tmp_path / "ev"
    code = main(["evaluate", "--episodes", str(episodes_file), "-o", str(out), "--selectors",
                 "shortest,privacy,privacy-path", "--privacy-weights", "0,2,8"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    res = json.loads((out / "results.json").read_text())
    assert res["methods"] == ["astar", "shortest", "privacy", "privacy-path", "oracle"]
    for ep in res["episodes"]:
        m = ep["methods"]["privacy-path"]
        assert m["kind"] == "privacy-path"
        plan = json.loads((out / ep["plan"]).read_text())
        cand = next(c for c in plan["candidates"] if c["id"] == m["path_id"])
        assert cand["kind"] == "privacy-path" and cand["p_risk"] == pytest.approx(m["p_risk"], abs=1e-6)
        routes = [c for c in plan["candidates"] if c["kind"] == "route"]
        assert ep["methods"]["oracle"]["p_risk"] == pytest.approx(min(c["p_risk"] for c in routes), abs=1e-6)
        assert [p["privacy_weight"] for p in ep["privacy_sweep"]] == [0.0, 2.0, 8.0]
    assert "privacy-path" not in res["summary"].get("oracle_agreement", {})
    area = next(iter(res["summary"]["areas"].values()))
    assert area["privacy-path"]["p_risk_vs_oracle"] is not None or area["oracle"]["p_risk"] == 0
    sweep = next(iter(res["summary"]["privacy_sweep"].values()))
    assert [p["privacy_weight"] for p in sweep] == [0.0, 2.0, 8.0]
    assert "lambda sweep" in (out / "results.md").read_text()


def test_the_metric_settings_change_no_chosen_path(episodes_file, tmp_path, capsys):
    """Planning and selection never see the evaluation's risk field: --sigma-d and --sensitive move no path."""
    chosen = []
    for extra in ([], ["--sigma-d", "3", "--sensitive", "WC,storage"]):
        out = tmp_path / f"ev{len(chosen)}"
        assert main(["evaluate", "--episodes", str(episodes_file), "-o", str(out), "--selectors",
                     "shortest,privacy,privacy-path", *extra]) == 0
        res = json.loads((out / "results.json").read_text())
        chosen.append([{m: (v["path_id"], v["length_cells"]) for m, v in e["methods"].items() if m != "oracle"}
                       for e in res["episodes"]])
        risks = [e["methods"]["astar"]["p_risk"] for e in res["episodes"]]
        chosen[-1].append(risks)
    capsys.readouterr()
    assert chosen[0][:-1] == chosen[1][:-1]  # same choices, same paths
    assert chosen[0][-1] != chosen[1][-1]  # while the metric itself did change


def test_bad_sweep_and_selector_values_exit_2(episodes_file, tmp_path, capsys):
    for extra in (["--privacy-weights", "1,x"], ["--privacy-weights", "-1"], ["--selectors", "privacy_path"],
                  ["--selectors", "shortest,shortest"], ["--privacy-weight", "nan"]):
        code = main(["evaluate", "--episodes", str(episodes_file), "-o", str(tmp_path / "x"), *extra])
        assert code == 2, extra
        assert capsys.readouterr().err.count("\n") <= 2


def test_a_rebuilt_map_is_not_resumed_from_the_old_results(small_dataset, tmp_path, capsys):
    """Rebuild the map at another resolution: the episodes are recomputed, not replayed."""
    m = tmp_path / "maps" / "Area_1"
    assert main(["build", small_dataset["s3dis"], "-o", str(m)]) == 0
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(m), "start": "office_1", "goal": "WC_1"}]}))
    out = tmp_path / "ev"
    assert main(["evaluate", "--episodes", str(eps), "-o", str(out)]) == 0
    first = json.loads((out / "results.json").read_text())
    assert main(["build", small_dataset["s3dis"], "-o", str(m), "--resolution", "0.04"]) == 0
    assert main(["evaluate", "--episodes", str(eps), "-o", str(out)]) == 0
    second = json.loads((out / "results.json").read_text())
    capsys.readouterr()
    a1 = first["episodes"][0]["methods"]["astar"]["length_cells"]
    a2 = second["episodes"][0]["methods"]["astar"]["length_cells"]
    assert a2 < 0.7 * a1  # cells twice as large: about half as many
    assert first["run_key"] != second["run_key"]
    assert second["areas"]["Area_1"]["maps_sha256"] != first["areas"]["Area_1"]["maps_sha256"]


def test_map_folders_sharing_a_name_are_separate_rows(small_mapdir, tmp_path, capsys):
    import shutil

    a, b = tmp_path / "one" / "Area_1", tmp_path / "two" / "Area_1"
    shutil.copytree(small_mapdir, a)
    shutil.copytree(small_mapdir, b)
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(p), "start": "office_1", "goal": "WC_1"} for p in (a, b)]}))
    assert main(["evaluate", "--episodes", str(eps), "-o", str(tmp_path / "ev")]) == 0
    capsys.readouterr()
    res = json.loads((tmp_path / "ev" / "results.json").read_text())
    assert set(res["summary"]["areas"]) == {"one/Area_1", "two/Area_1"}
    assert {r["area"] for r in res["episodes"]} == {"one/Area_1", "two/Area_1"}


def test_stale_results_never_stand_beside_new_episodes(episodes_file, tmp_path, capsys, monkeypatch):
    out = tmp_path / "ev"
    assert main(["evaluate", "--episodes", str(episodes_file), "-o", str(out)]) == 0
    assert (out / "results.json").is_file()
    import panav.evaluation.harness as h

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(h, "run_episode", boom)  # a rerun with new settings, interrupted in its first episode
    assert main(["evaluate", "--episodes", str(episodes_file), "-o", str(out), "--sigma-d", "7"]) == 130
    capsys.readouterr()
    assert not (out / "results.json").exists() and not (out / "results.md").exists()
