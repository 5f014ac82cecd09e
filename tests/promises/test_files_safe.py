"""Promise: your files are safe. Nothing of the user's is deleted or overwritten: only folders and files that
panav's own marker says it wrote are replaced or cleaned (the adversarial run of issue 21, items 1-6, 22, 23)."""
from __future__ import annotations

import json

import pytest

from panav.cli import main


def plan(capsys, mapdir, out, *extra):
    code = main(["-q", "plan", str(mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(out), *extra])
    return code, capsys.readouterr().err


def test_a_users_dot_old_or_tmp_folder_beside_the_target_is_never_touched(small_mapdir, tmp_path, capsys):
    old = tmp_path / ".results.old"
    old.mkdir()
    (old / "important.txt").write_text("x")
    tmp = tmp_path / ".results.draft.tmp"
    tmp.mkdir()
    (tmp / "notes.txt").write_text("y")
    code, err = plan(capsys, small_mapdir, tmp_path / "results")
    assert code == 0, err
    assert (old / "important.txt").read_text() == "x" and (tmp / "notes.txt").read_text() == "y"
    assert json.loads((tmp_path / "results" / "plan.json").read_text())["version"] == 2  # not the user's .old
    code, err = plan(capsys, small_mapdir, tmp_path / "results")  # and again, with the target there
    assert code == 0 and (old / "important.txt").exists() and (tmp / "notes.txt").exists()


def test_a_hand_made_marker_does_not_make_a_folder_panavs(small_mapdir, tmp_path, capsys):
    fh = tmp_path / "fh"
    (fh / "Documents").mkdir(parents=True)
    (fh / "Documents" / "thesis.txt").write_text("years of work")
    (fh / ".panav-output").touch()
    code, err = plan(capsys, small_mapdir, fh)
    assert code == 2 and "did not write" in err and (fh / "Documents" / "thesis.txt").read_text() == "years of work"
    (fh / ".panav-output").write_text('{"tool": "panav", "kind": "plan"}')  # a 0.1-style marker, forged
    code, err = plan(capsys, small_mapdir, fh)
    assert code == 2 and "Documents/thesis.txt" in err and (fh / "Documents" / "thesis.txt").exists()


def test_a_users_note_in_a_plan_folder_and_another_kind_are_refused(small_mapdir, tmp_path, capsys):
    out = tmp_path / "p"
    assert plan(capsys, small_mapdir, out)[0] == 0
    (out / "notes.txt").write_text("my notes")
    code, err = plan(capsys, small_mapdir, out)
    assert code == 2 and "notes.txt" in err and (out / "notes.txt").read_text() == "my notes"
    m2 = tmp_path / "m2"  # plan -o onto another kind of panav output (a Nav2 export): refused
    assert main(["-q", "export", "nav2", str(small_mapdir), "-o", str(m2)]) == 0
    capsys.readouterr()
    code, err = plan(capsys, small_mapdir, m2)
    assert code == 2 and "Nav2 export" in err and (m2 / "map.yaml").is_file()


def test_evaluate_force_keeps_the_users_files_and_a_later_run_refuses(small_mapdir, tmp_path, capsys):
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "mine.txt").write_text("mine")
    assert main(["-q", "evaluate", "--episodes", str(eps), "-o", str(mine), "--selectors", "shortest"]) == 2
    assert main(["-q", "evaluate", "--episodes", str(eps), "-o", str(mine), "--selectors", "shortest", "--force"]) == 0
    err = capsys.readouterr().err
    assert "stay yours" in err and (mine / "mine.txt").read_text() == "mine" and (mine / "results.json").is_file()
    code, err = plan(capsys, small_mapdir, mine)
    assert code == 2 and "mine.txt" in err and (mine / "mine.txt").read_text() == "mine"
    clash = tmp_path / "clash"
    clash.mkdir()
    (clash / "results.json").write_text("my results")  # a name the evaluation writes: refused even with --force
    assert main(["-q", "evaluate", "--episodes", str(eps), "-o", str(clash), "--selectors", "shortest", "--force"]) == 2
    assert (clash / "results.json").read_text() == "my results"


def test_rerunning_synth_keeps_the_maps_built_inside_its_folder(tmp_path, capsys):
    data = tmp_path / "data"
    assert main(["-q", "synth", str(data), "--seed", "1"]) == 0
    (data / "maps").mkdir()
    (data / "maps" / "mine.txt").write_text("a map folder of the README's layout")
    assert main(["-q", "synth", str(data), "--seed", "2"]) == 2
    assert "maps/mine.txt" in capsys.readouterr().err and (data / "maps" / "mine.txt").exists()


def test_every_file_a_command_reads_is_an_input(small_mapdir, tmp_path, capsys):
    out = tmp_path / "d"
    assert plan(capsys, small_mapdir, out)[0] == 0
    cfg = out / "panav.toml"
    cfg.write_text("[vlm]\nvotes = 3\n")
    code, err = plan(capsys, small_mapdir, out, "--config", str(cfg))
    assert code == 2 and "input" in err and cfg.read_text() == "[vlm]\nvotes = 3\n"
    prompt = out / "prompt.txt"
    prompt.write_text("be discreet")
    code, _ = plan(capsys, small_mapdir, out, "--prompt", str(prompt), "--force")
    assert code == 2 and prompt.read_text() == "be discreet"


def test_report_never_overwrites_a_users_report(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "results.json").write_text(json.dumps({"episodes": [], "summary": {"areas": {}}, "methods": []}))
    (mine / "report.html").write_text("<p>my report</p>")
    assert main(["report", str(mine)]) == 2
    assert (mine / "report.html").read_text() == "<p>my report</p>" and "did not write" in capsys.readouterr().err


def test_two_evaluations_into_one_folder_take_turns(small_mapdir, tmp_path, capsys):
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"},
                                            {"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    import subprocess
    import sys

    out = tmp_path / "ev"
    runs = [subprocess.Popen([sys.executable, "-m", "panav", "-q", "evaluate", "--episodes", str(eps), "-o", str(out),
                              "--selectors", s], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            for s in ("shortest", "shortest,privacy")]
    errs = [p.communicate(timeout=240)[1] for p in runs]
    assert [p.returncode for p in runs] == [0, 0], errs
    res = json.loads((out / "results.json").read_text())
    for e in res["episodes"]:  # whichever ran last, its results and its episodes agree
        ep_plan = json.loads((out / e["plan"]).read_text())
        assert set(ep_plan["evaluation"]["selections"]) == set(res["methods"]) - {"astar", "oracle"}


def test_a_damaged_episode_is_computed_again(small_mapdir, tmp_path, capsys):
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    out = tmp_path / "ev"
    args = ["-q", "evaluate", "--episodes", str(eps), "-o", str(out), "--selectors", "shortest"]
    assert main(args) == 0
    plan_json = next((out / "episodes").glob("*/plan.json"))
    plan_json.write_text(plan_json.read_text()[:100])  # truncated
    assert main(args) == 0, capsys.readouterr().err
    assert json.loads(plan_json.read_text())["version"] == 2
    assert main(["report", str(out)]) == 0


@pytest.mark.parametrize("bad", ["loop", "mount"])
def test_a_symlink_loop_or_a_mount_point_is_refused_before_any_work(small_mapdir, tmp_path, capsys, bad):
    if bad == "loop":
        target = tmp_path / "loop"
        target.symlink_to(target)
    else:
        target = "/proc" if __import__("os").path.ismount("/proc") else pytest.skip("no mount point to try")
    code, err = plan(capsys, small_mapdir, target)
    assert code == 2 and "internal error" not in err


def test_the_cache_stays_under_its_cap_after_a_build_and_after_vlm_answers(small_dataset, small_mapdir, tmp_path,
                                                                           capsys, monkeypatch, vlm_server):
    from panav._io import cache_stats

    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("PANAV_CACHE_MAX", "1")
    assert main(["-q", "build", small_dataset["s3dis"], "-o", str(tmp_path / "m")]) == 0
    assert cache_stats()["bytes"] <= 1
    assert main(["-q", "plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(tmp_path / "p"),
                 "--selector", "vlm", "--vlm-model", "m", "--vlm-base-url", vlm_server.url]) == 0
    capsys.readouterr()
    assert len(vlm_server.requests) == 5 and cache_stats()["bytes"] <= 1


def test_a_labelled_map_is_still_panavs_and_the_demo_reruns(tmp_path, capsys):
    """What panav writes into its own folders later (labels.json) joins the manifest; the demo's second run
    removes only the map bundles its first run built (their markers say so)."""
    from panav._io import add_to_manifest, foreign_files, remove_panav_output, write_marker

    m = tmp_path / "m"
    m.mkdir()
    (m / "scene.json").write_text("{}")
    write_marker(m, "map bundle")
    (m / "labels.json").write_text("{}")
    assert foreign_files(m) == ["labels.json"]
    add_to_manifest(m, ["labels.json"])
    assert foreign_files(m) == []
    (m / "mine.txt").write_text("mine")
    assert remove_panav_output(m, "map bundle") is False and (m / "mine.txt").exists()
    (m / "mine.txt").unlink()
    assert remove_panav_output(m, "plan") is False and remove_panav_output(m, "map bundle") is True
    assert not m.exists()


def test_the_output_check_waits_for_a_panav_run_writing_into_the_folder(tmp_path):
    """A second run's check of -o sees the first run's folder whole: while the first holds the folder's lock (its
    marker half-written: a temporary file, no marker yet), the check waits instead of calling the folder the user's."""
    import threading

    from panav._io import check_output_dir, folder_lock, write_marker

    out = tmp_path / "ev"
    out.mkdir()
    half = out / ".marker.tmp"
    half.write_text("")
    seen = []
    with folder_lock(out):
        check = threading.Thread(target=lambda: seen.append(check_output_dir(out, kind="evaluation", replaces=False)))
        check.start()
        check.join(0.5)
        assert check.is_alive() and not seen  # it waits for the writer
        half.unlink()
        write_marker(out, "evaluation")
    check.join(10)
    assert seen == [True]
